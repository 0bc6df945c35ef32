//! Evaluation cost of each kernel's value and gradient over a batch of separations.
use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use sph_kernels::{
    CubicSpline, Kernel, KernelLaplacian, Poly6, Spiky, ViscosityKernel, WendlandC2,
};
use std::hint::black_box;

fn separations() -> Vec<Vec3> {
    // A deterministic spread of separations inside and just outside the support of h = 1.
    (0..4096)
        .map(|i| {
            let t = i as f32 * 0.618_034;
            Vec3::new(t.sin(), (1.7 * t).cos(), (2.3 * t).sin()) * 0.7
        })
        .collect()
}

fn bench_kernel<K: Kernel>(c: &mut Criterion, r: &[Vec3]) {
    let kernel = K::new(1.0);
    c.bench_function(&format!("{}/value", K::NAME), |b| {
        b.iter(|| {
            r.iter()
                .map(|v| kernel.value(black_box(v.length())))
                .sum::<f32>()
        })
    });
    c.bench_function(&format!("{}/gradient", K::NAME), |b| {
        b.iter(|| {
            r.iter()
                .fold(Vec3::ZERO, |acc, v| acc + kernel.gradient(black_box(*v)))
        })
    });
}

fn bench_laplacian<K: KernelLaplacian>(c: &mut Criterion, r: &[Vec3]) {
    let kernel = K::new(1.0);
    c.bench_function(&format!("{}/laplacian", K::NAME), |b| {
        b.iter(|| {
            r.iter()
                .map(|v| kernel.laplacian(black_box(v.length())))
                .sum::<f32>()
        })
    });
}

fn kernels(c: &mut Criterion) {
    let r = separations();
    bench_kernel::<Poly6>(c, &r);
    bench_kernel::<Spiky>(c, &r);
    bench_kernel::<ViscosityKernel>(c, &r);
    bench_kernel::<CubicSpline>(c, &r);
    bench_kernel::<WendlandC2>(c, &r);
    bench_laplacian::<ViscosityKernel>(c, &r);
    bench_laplacian::<Poly6>(c, &r);
    c.bench_function("poly6/value_r2", |b| {
        let kernel = Poly6::new(1.0);
        b.iter(|| {
            r.iter()
                .map(|v| kernel.value_r2(black_box(v.length_squared())))
                .sum::<f32>()
        })
    });
}

criterion_group!(benches, kernels);
criterion_main!(benches);
