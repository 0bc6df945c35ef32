//! Prints each kernel's value and radial derivative across its support: the kernels used alone.
use sph_kernels::{CubicSpline, Kernel, Poly6, Spiky, WendlandC2};

fn main() {
    let h = 1.0;
    println!(
        "{:>5} {:>10} {:>10} {:>10} {:>10}",
        "r/h", "poly6", "spiky", "cubic", "wendland"
    );
    for i in 0..=10 {
        let r = h * i as f32 / 10.0;
        println!(
            "{:>5.1} {:>10.4} {:>10.4} {:>10.4} {:>10.4}",
            r / h,
            Poly6::new(h).value(r),
            Spiky::new(h).value(r),
            CubicSpline::new(h).value(r),
            WendlandC2::new(h).value(r)
        );
    }
}
