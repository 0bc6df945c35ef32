//! Build + query cost of the neighbour search at 10k and 100k particles with about 33 neighbours
//! each (a lattice of spacing h/2, slightly jittered, in Z-order), grid against the all-pairs
//! reference, and the grid at each SIMD width (`grid_lanes_W`, one thread).
//! The all-pairs search is measured at 10k only: at 100k one search takes minutes.
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use sph_neighbors::{BruteForce, NeighborLists, NeighborSearch, UniformGrid, morton_order};

fn block(n: usize, spacing: f32) -> Vec<Vec3> {
    let side = (n as f32).cbrt().ceil() as usize;
    let mut positions = Vec::with_capacity(n);
    'outer: for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                if positions.len() == n {
                    break 'outer;
                }
                let jitter = ((i * 7 + j * 13 + k * 29) % 17) as f32 / 17.0 - 0.5;
                positions.push(
                    Vec3::new(i as f32, j as f32, k as f32) * spacing
                        + Vec3::splat(jitter * 0.05 * spacing),
                );
            }
        }
    }
    positions
}

fn neighbors(c: &mut Criterion) {
    let h = 1.0;
    let spacing = h / 2.0;
    let mut group = c.benchmark_group("neighbor_search");
    group.sample_size(10);
    for n in [10_000usize, 100_000] {
        // In Z-order over the grid's cells, as a simulation keeps its particles (it reorders
        // them every few steps); the all-pairs search does not care.
        let lattice = block(n, spacing);
        let mut order = Vec::new();
        morton_order(&lattice, h, &mut order);
        let positions: Vec<Vec3> = order.iter().map(|&i| lattice[i as usize]).collect();
        group.throughput(Throughput::Elements(n as u64));
        let mut lists = NeighborLists::new();
        let mut grid = UniformGrid::new();
        group.bench_with_input(BenchmarkId::new("grid", n), &positions, |b, p| {
            b.iter(|| grid.search(p, h, &mut lists))
        });
        group.bench_with_input(BenchmarkId::new("grid_1_thread", n), &positions, |b, p| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .expect("thread pool");
            b.iter(|| pool.install(|| grid.search(p, h, &mut lists)))
        });
        for width in [4usize, 8, 16] {
            let mut narrow = UniformGrid::new().with_max_lanes(width);
            let name = format!("grid_1_thread_lanes_{}", narrow.lanes());
            if narrow.lanes() != width {
                continue; // this CPU lacks the width
            }
            group.bench_with_input(BenchmarkId::new(name, n), &positions, |b, p| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .build()
                    .expect("thread pool");
                b.iter(|| pool.install(|| narrow.search(p, h, &mut lists)))
            });
        }
        if n <= 10_000 {
            group.bench_with_input(BenchmarkId::new("all_pairs", n), &positions, |b, p| {
                b.iter(|| BruteForce.search(p, h, &mut lists))
            });
        }
        group.bench_with_input(BenchmarkId::new("morton_order", n), &positions, |b, p| {
            let mut order = Vec::new();
            b.iter(|| morton_order(p, h, &mut order))
        });
    }
    group.finish();
}

criterion_group!(benches, neighbors);
criterion_main!(benches);
