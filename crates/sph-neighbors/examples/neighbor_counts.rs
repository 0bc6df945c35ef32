//! The neighbour search on its own: a jittered block of points, searched with the grid and the
//! all-pairs reference, with the neighbour-count histogram and the time each took.
//! Run: `cargo run --release -p sph-neighbors --example neighbor_counts -- [N]`
use glam::Vec3;
use sph_neighbors::{BruteForce, NeighborLists, NeighborSearch, UniformGrid};
use std::time::Instant;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    let side = (n as f32).cbrt().ceil() as usize;
    let spacing = 0.5;
    let positions: Vec<Vec3> = (0..n)
        .map(|i| {
            let (x, y, z) = (i % side, (i / side) % side, i / (side * side));
            let jitter = ((i * 2_654_435_761) % 1000) as f32 / 1000.0 - 0.5;
            Vec3::new(x as f32, y as f32, z as f32) * spacing + Vec3::splat(0.1 * jitter)
        })
        .collect();
    let mut lists = NeighborLists::new();
    let start = Instant::now();
    UniformGrid::new().search(&positions, 1.0, &mut lists);
    let grid_time = start.elapsed();
    println!(
        "{n} points, radius 1, spacing {spacing}: {:.1} neighbours on average, at most {}",
        lists.mean_count(),
        lists.max_count()
    );
    let mut histogram = std::collections::BTreeMap::new();
    for i in 0..lists.len() {
        *histogram
            .entry(lists.neighbors(i).len() / 5 * 5)
            .or_insert(0usize) += 1;
    }
    for (bucket, count) in histogram {
        println!(
            "{:>3}-{:<3} {:>7} {}",
            bucket,
            bucket + 4,
            count,
            "#".repeat(count * 60 / n.max(1))
        );
    }
    let start = Instant::now();
    let mut reference = NeighborLists::new();
    BruteForce.search(&positions, 1.0, &mut reference);
    let brute_time = start.elapsed();
    assert_eq!(reference.total(), lists.total());
    println!(
        "grid {grid_time:.2?}, all-pairs {brute_time:.2?} ({:.0}x)",
        brute_time.as_secs_f64() / grid_time.as_secs_f64()
    );
}
