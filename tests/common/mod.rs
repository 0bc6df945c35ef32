//! Helpers shared by the workspace tests: load bundled scenes and run them.
#![allow(dead_code)]

use glam::Vec3;
use sph::scenes::{LoadedScene, Overrides, Setup};
use sph::solver::{BlowUp, Simulation, StepStats};
use std::path::PathBuf;

/// Path of a file under the repository root.
pub fn repo_path(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// Loads `scenes/<name>.ron`.
pub fn scene(name: &str) -> LoadedScene {
    sph::scenes::load(repo_path(&format!("scenes/{name}.ron"))).expect("bundled scene parses")
}

/// Builds `scenes/<name>.ron` with default overrides.
pub fn setup(name: &str) -> Setup {
    scene(name)
        .build(&Overrides::default())
        .expect("bundled scene is valid")
}

/// A simulation of a setup.
pub fn simulation(setup: Setup) -> Simulation {
    Simulation::new(setup.config, setup.positions, setup.velocities).expect("valid initial state")
}

/// Runs `steps` steps, returning every step's statistics, or the blow-up.
pub fn run(sim: &mut Simulation, steps: usize) -> Result<Vec<StepStats>, BlowUp> {
    (0..steps).map(|_| sim.step()).collect()
}

/// Mean position of all particles.
pub fn centroid(sim: &Simulation) -> Vec3 {
    let p = &sim.particles().positions;
    p.iter().fold(Vec3::ZERO, |a, &x| a + x) / p.len() as f32
}

/// Runs `f` on a rayon pool of `threads` threads.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
        .install(f)
}

/// Builds `scenes/<name>.ron` with another pressure solver.
pub fn setup_with(name: &str, method: sph::solver::Method) -> Setup {
    scene(name)
        .build(&Overrides {
            method: Some(method),
            ..Overrides::default()
        })
        .expect("bundled scene is valid")
}

/// A cubic block of `per_axis`³ particles on a lattice of `spacing`, each moved by up to
/// ±`jitter`/2 per axis, with velocities uniform in [−½, ½)³, from a fixed pseudo-random `seed`
/// (the same block every run).
pub fn jittered_block(
    seed: u64,
    per_axis: usize,
    spacing: f32,
    jitter: f32,
) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut state = seed;
    let mut rnd = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 33) as f32 / (1u64 << 31) as f32) - 0.5
    };
    let mut positions = Vec::new();
    let mut velocities = Vec::new();
    for k in 0..per_axis {
        for j in 0..per_axis {
            for i in 0..per_axis {
                let p = Vec3::new(i as f32, j as f32, k as f32) * spacing
                    + Vec3::new(rnd(), rnd(), rnd()) * jitter;
                positions.push(p);
                velocities.push(Vec3::new(rnd(), rnd(), rnd()));
            }
        }
    }
    (positions, velocities)
}
