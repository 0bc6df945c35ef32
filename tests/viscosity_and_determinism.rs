//! Viscosity dissipates (the seed's eq. 6 sign would create energy), and runs repeat bit for bit.

mod common;

use common::*;
use glam::Vec3;
use sph::kernels::MuellerKernels;
use sph::neighbors::{NeighborLists, NeighborSearch, UniformGrid};
use sph::solver::passes::{ForceInputs, ForceScratch, compute_densities, wcsph_accelerations};

/// A jittered lattice block with pseudo-random velocities.
fn random_block() -> (Vec<Vec3>, Vec<Vec3>) {
    jittered_block(12345, 12, 0.05, 0.01)
}

/// dE_kin/dt = Σ m v_i · a_i of the viscosity acceleration alone (no pressure, no gravity).
fn viscous_power(viscosity: f32) -> f64 {
    let (positions, velocities) = random_block();
    let h = 0.1;
    let mass = 1000.0 * 0.05f32.powi(3);
    let kernels = MuellerKernels::new(h);
    let mut lists = NeighborLists::new();
    UniformGrid::new().search(&positions, h, &mut lists);
    let mut densities = vec![0.0; positions.len()];
    compute_densities(
        &positions,
        &lists,
        &kernels.density,
        mass,
        None,
        &mut densities,
    );
    let zero_pressure = vec![0.0; positions.len()];
    let mut accelerations = vec![Vec3::ZERO; positions.len()];
    wcsph_accelerations(
        &ForceInputs {
            positions: &positions,
            velocities: &velocities,
            densities: &densities,
            pressure_terms: &zero_pressure,
            neighbors: &lists,
            gradient_kernel: kernels.pressure,
            viscosity_kernel: kernels.viscosity,
            mass,
            viscosity,
            gravity: Vec3::ZERO,
        },
        &mut ForceScratch::default(),
        &mut accelerations,
    );
    velocities
        .iter()
        .zip(&accelerations)
        .map(|(v, a)| (mass * v.dot(*a)) as f64)
        .sum()
}

#[test]
fn viscosity_removes_kinetic_energy_and_the_seeds_sign_would_add_it() {
    let ours = viscous_power(10.0);
    // The seed's eq. 6 is ours with the opposite sign, which is the same as a negative μ.
    let seeds = viscous_power(-10.0);
    eprintln!("viscous power: ours {ours:.4e} W, the seed's sign {seeds:.4e} W");
    assert!(ours < 0.0, "viscosity must dissipate, got dE/dt = {ours}");
    assert!(seeds > 0.0);
    assert_eq!(viscous_power(0.0), 0.0, "no viscosity, no dissipation");
}

#[test]
fn the_same_scene_gives_bit_identical_results_on_any_thread_count() {
    let run_with = |threads: usize| {
        with_threads(threads, || {
            let mut setup = setup("dam_break");
            setup.config.reorder_every = 7; // exercise reordering too
            let mut sim = simulation(setup);
            run(&mut sim, 60).expect("stable");
            (sim.snapshot(), *sim.last_stats())
        })
    };
    let (a, stats_a) = run_with(2);
    let (b, stats_b) = run_with(2);
    let (c, stats_c) = run_with(1);
    assert_eq!(a, b, "same scene, same threads: identical state");
    assert_eq!(stats_a, stats_b);
    assert_eq!(a, c, "one thread gives the same state as two");
    assert_eq!(stats_a, stats_c);
}
