//! Every kernel through the same checks: normalisation, compact support, symmetry, gradient
//! consistency, and the sign of the Laplacian where the method relies on it.

use glam::Vec3;
use sph_kernels::{
    CubicSpline, Kernel, KernelLaplacian, Poly6, Spiky, ViscosityKernel, WendlandC2,
};

/// ∫ W dV = ∫₀ʰ 4π r² W(r) dr by composite Simpson in f64 over f32 samples.
fn radial_integral<K: Kernel>(kernel: &K) -> f64 {
    let h = kernel.support() as f64;
    let n = 20_000; // even, and a multiple of 4 so that q = 1/2 (cubic spline knot) is a node
    let dr = h / n as f64;
    let f = |r: f64| 4.0 * std::f64::consts::PI * r * r * kernel.value(r as f32) as f64;
    // The r = 0 node contributes 4π r² W = 0 (W is singular there for the viscosity kernel).
    let mut sum = f(h);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * f(i as f64 * dr);
    }
    sum * dr / 3.0
}

/// Σ_j W(x_i − x_j) over a cubic lattice of spacing `s`, at a lattice node (self included).
fn lattice_sum<K: Kernel>(kernel: &K, spacing: f32) -> f32 {
    let n = (kernel.support() / spacing).ceil() as i32 + 1;
    let mut sum = 0.0;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let r = Vec3::new(i as f32, j as f32, k as f32) * spacing;
                sum += kernel.value(r.length());
            }
        }
    }
    sum
}

fn check_common<K: Kernel>(h: f32) {
    let kernel = K::new(h);
    let name = K::NAME;

    let integral = radial_integral(&kernel);
    assert!(
        (integral - 1.0).abs() < 1e-4,
        "{name}: ∫W dV = {integral}, expected 1"
    );

    // Compact support: zero at and beyond h, in value and gradient.
    for r in [h, h * 1.0001, 1.5 * h, 10.0 * h] {
        assert_eq!(kernel.value(r), 0.0, "{name}: W({r}) must vanish for r ≥ h");
        assert_eq!(
            kernel.derivative(r),
            0.0,
            "{name}: W'({r}) must vanish for r ≥ h"
        );
        assert_eq!(
            kernel.gradient(Vec3::new(r, 0.0, 0.0)),
            Vec3::ZERO,
            "{name}: ∇W at {r}"
        );
    }
    // And it is continuous there: W tends to zero as r → h.
    assert!(kernel.value(h * 0.9999).abs() < 1e-6 * kernel.value(0.5 * h).abs().max(1.0));

    // Non-negative on the support (the viscosity kernel is designed positive too).
    for i in 1..100 {
        let r = h * i as f32 / 100.0;
        assert!(kernel.value(r) >= 0.0, "{name}: W({r}) < 0");
    }

    // ∇W matches a central difference of W (relative to the largest gradient magnitude).
    let max_grad = (1..200)
        .map(|i| kernel.derivative(h * i as f32 / 200.0).abs())
        .fold(0.0f32, f32::max);
    let eps = 1e-3 * h;
    for i in 5..95 {
        let r = h * i as f32 / 100.0;
        let numeric = (kernel.value(r + eps) - kernel.value(r - eps)) / (2.0 * eps);
        let analytic = kernel.derivative(r);
        // The viscosity kernel's 1/r singularity makes the difference quotient stiff near 0.
        let scale = max_grad.max(analytic.abs());
        assert!(
            (numeric - analytic).abs() <= 2e-3 * scale,
            "{name}: W'({r}) = {analytic}, central difference {numeric}"
        );
    }

    // W even and ∇W odd in the separation vector; ∇W points along r_ij.
    let dirs = [
        Vec3::new(0.3, -0.2, 0.1),
        Vec3::new(-0.05, 0.4, 0.25),
        Vec3::new(0.6, 0.1, -0.3),
    ];
    for d in dirs {
        let r = d * h;
        assert_eq!(
            kernel.value(r.length()),
            kernel.value((-r).length()),
            "{name}: W even"
        );
        let g = kernel.gradient(r);
        let g_neg = kernel.gradient(-r);
        assert!((g + g_neg).length() <= 1e-6 * g.length(), "{name}: ∇W odd");
        let expected = r / r.length() * kernel.derivative(r.length());
        assert!(
            (g - expected).length() <= 1e-4 * expected.length(),
            "{name}: ∇W = W' r̂"
        );
    }
    assert_eq!(
        kernel.gradient(Vec3::ZERO),
        Vec3::ZERO,
        "{name}: ∇W(0) is zero by symmetry"
    );
}

fn check_laplacian<K: KernelLaplacian>(h: f32) {
    let kernel = K::new(h);
    let name = K::NAME;
    // ∇²W = W'' + 2W'/r, checked against differences of the analytic derivative.
    let max_lap = (0..200)
        .map(|i| kernel.laplacian(h * i as f32 / 200.0).abs())
        .fold(0.0f32, f32::max);
    let eps = 1e-3 * h;
    for i in 5..95 {
        let r = h * i as f32 / 100.0;
        if K::NAME == CubicSpline::NAME && (r / h - 0.5).abs() < 2.0 * eps / h {
            continue; // W'' jumps at the knot q = 1/2
        }
        let second = (kernel.derivative(r + eps) - kernel.derivative(r - eps)) / (2.0 * eps);
        let numeric = second + 2.0 * kernel.derivative(r) / r;
        let analytic = kernel.laplacian(r);
        // W'' and 2W'/r nearly cancel near the viscosity kernel's singular origin, so the f32
        // difference quotient is only as good as the terms it subtracts.
        let scale = max_lap.max(second.abs());
        assert!(
            (numeric - analytic).abs() <= 2e-3 * scale,
            "{name}: ∇²W({r}) = {analytic}, numeric {numeric}"
        );
    }
    assert_eq!(kernel.laplacian(h), 0.0, "{name}: ∇²W vanishes at h");
}

macro_rules! kernel_tests {
    ($($module:ident: $kernel:ty),* $(,)?) => {$(
        mod $module {
            use super::*;
            #[test]
            fn common_properties_unit_support() { check_common::<$kernel>(1.0); }
            #[test]
            fn common_properties_small_support() { check_common::<$kernel>(0.1); }
            #[test]
            fn common_properties_large_support() { check_common::<$kernel>(3.5); }
        }
    )*};
}

kernel_tests! {
    poly6: Poly6,
    spiky: Spiky,
    viscosity: ViscosityKernel,
    cubic_spline: CubicSpline,
    wendland_c2: WendlandC2,
}

#[test]
fn laplacians_match_numerical_second_derivatives() {
    for h in [0.1, 1.0, 2.5] {
        check_laplacian::<Poly6>(h);
        check_laplacian::<ViscosityKernel>(h);
        check_laplacian::<CubicSpline>(h);
        check_laplacian::<WendlandC2>(h);
    }
}

#[test]
fn viscosity_laplacian_is_non_negative_everywhere() {
    // Müller 2003 §3.5: this is what makes the viscosity force dissipative.
    for h in [0.05, 1.0, 4.0] {
        let kernel = ViscosityKernel::new(h);
        for i in 0..=1000 {
            let r = h * i as f32 / 1000.0 * 1.2;
            assert!(kernel.laplacian(r) >= 0.0, "∇²W_visc({r}) < 0 for h = {h}");
        }
        assert!(kernel.laplacian(0.0) > 0.0);
    }
}

/// The SPH density of a particle in the interior of a regular lattice (mass = ρ0 s³) is ρ0:
/// Σ_j W ≈ 1/s³, at the spacings the solvers use (h = 2 s for the compact kernels).
#[test]
fn lattice_sums_match_inverse_particle_volume() {
    let s = 0.05f32;
    // The paper's spacing: h = 1, m = 0.25, ρ0 = 15 gives s = (m/ρ0)^(1/3) ≈ 0.255.
    let paper_s = (0.25f32 / 15.0).cbrt();
    // (kernel, Σ_j W, spacing, tolerance)
    let cases: [(&str, f32, f32, f32); 4] = [
        (Poly6::NAME, lattice_sum(&Poly6::new(2.0 * s), s), s, 0.03),
        (
            CubicSpline::NAME,
            lattice_sum(&CubicSpline::new(2.0 * s), s),
            s,
            0.03,
        ),
        (
            WendlandC2::NAME,
            lattice_sum(&WendlandC2::new(2.0 * s), s),
            s,
            0.05,
        ),
        (
            Poly6::NAME,
            lattice_sum(&Poly6::new(1.0), paper_s),
            paper_s,
            0.01,
        ),
    ];
    for (name, sum, spacing, tolerance) in cases {
        let relative = (sum * spacing.powi(3) - 1.0).abs();
        eprintln!("{name} at s = {spacing}: |Σ W · s³ − 1| = {relative:.4}");
        assert!(
            relative < tolerance,
            "{name}: lattice sum off by {relative}"
        );
    }
}

#[test]
fn spiky_gradient_is_repulsive_at_the_origin() {
    // Unlike poly6, whose gradient vanishes at r = 0 and lets particles clump (Müller 2003 §3.4).
    let spiky = Spiky::new(1.0);
    let poly6 = Poly6::new(1.0);
    let tiny = Vec3::new(1e-4, 0.0, 0.0);
    assert!(spiky.gradient(tiny).x < -1.0);
    assert!(poly6.gradient(tiny).x.abs() < 1e-2);
}

/// The cubic spline's `(W, dW/dr)` at `r` for support `h` from its piecewise definition
/// (Monaghan 1992) with branches, in the kernel's order of operations: the reference the
/// branch-free kernel must match to the bit.
fn branching_cubic_spline(h: f32, r: f32) -> (f32, f32) {
    let coeff = 8.0 / (std::f32::consts::PI * h.powi(3));
    let inv_h = 1.0 / h;
    let q = r * inv_h;
    if q <= 0.5 {
        (
            coeff * (6.0 * q * q * (q - 1.0) + 1.0),
            coeff * inv_h * q * (18.0 * q - 12.0),
        )
    } else if q < 1.0 {
        let d = 1.0 - q;
        (coeff * 2.0 * d * d * d, -6.0 * coeff * inv_h * d * d)
    } else {
        (0.0, 0.0)
    }
}

#[test]
fn cubic_spline_pieces_are_selected_bit_for_bit_at_the_knots() {
    // The property test below samples r uniformly and so never lands on q = ½ or q = 1, where a
    // `<` for `<=` would show; h a power of two makes q exact. Beyond the support, NaN and
    // infinity give 0, as the branching form did.
    for h in [1.0f32, 2.0, 0.25] {
        let kernel = CubicSpline::new(h);
        for q in [
            0.0f32,
            0.5f32.next_down(),
            0.5,
            0.5f32.next_up(),
            1.0f32.next_down(),
            1.0,
            1.25,
            -0.25,
            f32::INFINITY,
            f32::NAN,
        ] {
            let r = q * h;
            let (value, derivative) = branching_cubic_spline(h, r);
            assert_eq!(
                kernel.value(r).to_bits(),
                value.to_bits(),
                "W at q = {q}, h = {h}"
            );
            assert_eq!(
                kernel.derivative(r).to_bits(),
                derivative.to_bits(),
                "W' at q = {q}, h = {h}"
            );
        }
    }
}

proptest::proptest! {
    #[test]
    fn gradient_is_odd_for_any_separation(x in -2.0f32..2.0, y in -2.0f32..2.0, z in -2.0f32..2.0, h in 0.01f32..5.0) {
        let r = Vec3::new(x, y, z) * h;
        for g in [
            Poly6::new(h).gradient(r) + Poly6::new(h).gradient(-r),
            Spiky::new(h).gradient(r) + Spiky::new(h).gradient(-r),
            CubicSpline::new(h).gradient(r) + CubicSpline::new(h).gradient(-r),
            WendlandC2::new(h).gradient(r) + WendlandC2::new(h).gradient(-r),
        ] {
            proptest::prop_assert!(g.length() <= 1e-5 * Spiky::new(h).gradient(r).length().max(1e-30) + 1e-30);
        }
    }

    #[test]
    fn cubic_spline_pieces_are_selected_bit_for_bit(r in 0.0f32..1.5, h in 0.01f32..5.0) {
        // The kernel selects between its two pieces without a branch; the result must be the
        // piecewise definition's, computed with branches, to the bit.
        let kernel = CubicSpline::new(h);
        let r = r * h;
        let (value, derivative) = branching_cubic_spline(h, r);
        proptest::prop_assert_eq!(kernel.value(r).to_bits(), value.to_bits());
        proptest::prop_assert_eq!(kernel.derivative(r).to_bits(), derivative.to_bits());
    }
}
