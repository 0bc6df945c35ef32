//! A/B of the grid's SIMD widths (4, 8, 16 lanes, alternated in one run; medians) on one
//! jittered block in Z-order, as a simulation holds its particles; it also checks that every
//! width returns the very same lists.
//! Run: `cargo run --release -p sph-neighbors --example lanes_ab -- [N] [repeats] [width]`,
//! environment `THREADS` (default 1) and `JITTER` (of the spacing, default 0.1).
use glam::Vec3;
use sph_neighbors::{NeighborLists, NeighborSearch, UniformGrid, morton_order};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let repeats: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(15);
    let side = (n as f32).cbrt().ceil() as usize;
    let spacing = 0.5;
    let lattice: Vec<Vec3> = (0..n)
        .map(|i| {
            let (x, y, z) = (i % side, (i / side) % side, i / (side * side));
            let jitter = ((i * 2_654_435_761) % 1000) as f32 / 1000.0 - 0.5;
            Vec3::new(x as f32, y as f32, z as f32) * spacing
                + Vec3::splat(
                    std::env::var("JITTER")
                        .ok()
                        .and_then(|s| s.parse::<f32>().ok())
                        .unwrap_or(0.1)
                        * jitter,
                )
        })
        .collect();
    let mut order = Vec::new();
    morton_order(&lattice, 1.0, &mut order);
    let positions: Vec<Vec3> = order.iter().map(|&i| lattice[i as usize]).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(
            std::env::var("THREADS")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(1),
        )
        .build()
        .unwrap();
    let widths: Vec<usize> = match args.next().and_then(|s| s.parse().ok()) {
        Some(w) => vec![w],
        None => vec![4, 8, 16],
    };
    let mut grids: Vec<UniformGrid> = widths
        .iter()
        .map(|&w| UniformGrid::new().with_max_lanes(w))
        .collect();
    let mut times = vec![Vec::new(); widths.len()];
    let mut lists = NeighborLists::new();
    let mut reference: Option<NeighborLists> = None;
    pool.install(|| {
        for _ in 0..repeats {
            for (g, grid) in grids.iter_mut().enumerate() {
                let start = Instant::now();
                grid.search(&positions, 1.0, &mut lists);
                times[g].push(start.elapsed().as_secs_f64() * 1e3);
                match &reference {
                    None => reference = Some(lists.clone()),
                    Some(r) => assert_eq!(r, &lists, "widths disagree"),
                }
            }
        }
    });
    for (g, grid) in grids.iter_mut().enumerate() {
        times[g].sort_by(f64::total_cmp);
        println!(
            "{n} particles, {:>2} lanes (asked {:>2}): median {:.2} ms, {:.1} neighbours",
            grid.lanes(),
            widths[g],
            times[g][repeats / 2],
            lists.mean_count()
        );
    }
}
