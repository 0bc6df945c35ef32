//! Viscosity dissipates (the seed's eq. 6 sign would create energy), and runs repeat bit for bit.

mod common;

use common::*;
use glam::Vec3;
use sph::kernels::{Kernel, MuellerKernels};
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

/// The viscosity acceleration of `model` on every particle of `positions` with `velocities`
/// (cubic spline, h = 2 s, water), from the shared pass.
fn viscosity_accelerations(
    model: sph::solver::ViscosityModel,
    positions: &[Vec3],
    velocities: &[Vec3],
    spacing: f32,
    nu: f32,
) -> Vec<Vec3> {
    use sph::solver::{KernelFamily, rest_mass};
    let h = 2.0 * spacing;
    let kernel = sph::kernels::CubicSpline::new(h);
    let mass = rest_mass(KernelFamily::CubicSpline, 1000.0, spacing, h);
    let mut lists = NeighborLists::new();
    UniformGrid::new().search(positions, h, &mut lists);
    let mut densities = vec![0.0; positions.len()];
    compute_densities(positions, &lists, &kernel, mass, None, &mut densities);
    let mut accelerations = vec![Vec3::ZERO; positions.len()];
    // Tait with γ = 7 and B = ρ0 c²/7: the artificial term's c = 20 m/s.
    let config = sph::solver::SolverConfig {
        particle_mass: mass,
        rest_density: 1000.0,
        viscosity: nu * 1000.0,
        viscosity_model: model,
        eos: sph::solver::EquationOfState::Tait {
            stiffness: 1000.0 * 400.0 / 7.0,
            exponent: 7.0,
        },
        ..sph::solver::SolverConfig::paper()
    };
    sph::solver::passes::add_viscosity(
        &config,
        positions,
        velocities,
        &densities,
        &lists,
        &kernel,
        &mut accelerations,
    );
    accelerations
}

/// `n³` cell-centred lattice points of spacing `s`, the first cell's corner `shift` cells from the
/// origin on every axis (a whole number keeps the points exact multiples of s/2).
fn cubic_lattice(n: usize, s: f32, shift: f32) -> Vec<Vec3> {
    let mut positions = Vec::with_capacity(n * n * n);
    for i in 0..n {
        for j in 0..n {
            for l in 0..n {
                positions.push((Vec3::new(i as f32, j as f32, l as f32) + 0.5 + shift) * s);
            }
        }
    }
    positions
}

#[test]
fn the_laminar_term_is_nu_times_the_laplacian_and_the_artificial_one_dissipates() {
    use sph::solver::ViscosityModel;
    // A shear wave v_x = U sin(2π y / L) on a lattice: Morris et al. 1997's term must give
    // ν ∇²v = −ν (2π/L)² v_x in the bulk, with water's ν.
    let s = 0.02f32;
    let n = 24;
    let (length, nu) = (n as f32 * s, 1.0e-6f32);
    let k = 2.0 * std::f32::consts::PI / length;
    let positions = cubic_lattice(n, s, 0.0);
    let velocities: Vec<Vec3> = positions
        .iter()
        .map(|p| Vec3::new((k * p.y).sin(), 0.0, 0.0))
        .collect();
    let a = viscosity_accelerations(ViscosityModel::Laminar, &positions, &velocities, s, nu);
    let centre = (n / 2) as f32 * s;
    let mut worst = 0.0f32;
    for (x, (a, v)) in positions.iter().zip(a.iter().zip(&velocities)) {
        let interior = [x.x, x.z].iter().all(|c| (c - centre).abs() < 3.0 * s)
            && (x.y - centre).abs() < 4.0 * s;
        if interior && v.x.abs() > 0.5 {
            let expected = -nu * k * k * v.x;
            worst = worst.max((a.x / expected - 1.0).abs());
            assert!(a.y.abs() < 1e-3 * expected.abs(), "no cross-flow: {a}");
        }
    }
    eprintln!("laminar: worst relative error against ν∇²v = {worst:.4}");
    assert!(worst < 0.05, "Morris's term vs ν ∇²v: {worst}");

    // Both new models remove kinetic energy and conserve momentum on random motion.
    let (positions, velocities) = random_block();
    for model in [
        ViscosityModel::Laminar,
        ViscosityModel::Artificial { alpha: 0.05 },
    ] {
        let a = viscosity_accelerations(model, &positions, &velocities, 0.05, 1.0e-3);
        let power: f64 = velocities
            .iter()
            .zip(&a)
            .map(|(v, a)| v.dot(*a) as f64)
            .sum();
        let momentum: Vec3 = a.iter().copied().sum();
        let scale: f32 = a.iter().map(|a| a.length()).sum();
        eprintln!(
            "{model:?}: Σ v·a = {power:.4e}, |Σ a| = {:.2e} of Σ|a| = {scale:.2e}",
            momentum.length()
        );
        assert!(power < 0.0, "{model:?} must dissipate, got Σ v·a = {power}");
        assert!(
            momentum.length() < 1e-4 * scale,
            "{model:?} must conserve momentum"
        );
    }
}

#[test]
fn pbf_applies_the_scenes_viscosity_at_full_strength() {
    use sph::solver::{KernelFamily, Method, Simulation, SolverConfig, ViscosityModel, rest_mass};
    // A slow shear wave v_x = U cos(2π y / L) on an unbounded lattice at rest density, no
    // gravity, no XSPH: PBF's projection then has nothing to correct, and one step must change
    // the velocities by the scene's viscosity alone, as the other methods apply it: Müller's
    // Laplacian as `non_pressure_accelerations` computes it, Morris's laminar term as ν ∇²v.
    // PBF's velocity is (x_new − x_old)/Δt: the lattice is centred on the origin and the step is
    // 2 ms so that the rounding of the positions stays under 1 % of the viscous change.
    // Measured: within 1.2 % (Müller) and 1.7 % (laminar) over the 288 interior particles.
    let s = 0.02f32;
    let n = 24;
    let (length, nu, speed, dt) = (n as f32 * s, 0.1f32, 0.01f32, 2.0e-3f32);
    let k = 2.0 * std::f32::consts::PI / length;
    let positions = cubic_lattice(n, s, -((n / 2) as f32));
    let velocities: Vec<Vec3> = positions
        .iter()
        .map(|p| Vec3::new(speed * (k * p.y).cos(), 0.0, 0.0))
        .collect();
    let h = 2.0 * s;
    let mass = rest_mass(KernelFamily::CubicSpline, 1000.0, s, h);
    let interior = |x: &Vec3| [x.x, x.z].iter().all(|c| c.abs() < 3.0 * s) && x.y.abs() < 4.0 * s;

    // Müller's Laplacian from the shared pass, on the start state.
    let mut lists = NeighborLists::new();
    UniformGrid::new().search(&positions, h, &mut lists);
    let kernel = sph::kernels::CubicSpline::new(h);
    let mut densities = vec![0.0; positions.len()];
    compute_densities(&positions, &lists, &kernel, mass, None, &mut densities);
    let mut expected = vec![Vec3::ZERO; positions.len()];
    sph::solver::passes::non_pressure_accelerations(
        &velocities,
        &densities,
        &lists,
        &MuellerKernels::new(h).viscosity,
        mass,
        nu * 1000.0,
        Vec3::ZERO,
        &mut expected,
    );

    for model in [ViscosityModel::MuellerLaplacian, ViscosityModel::Laminar] {
        let mut config = SolverConfig {
            method: Method::Pbf,
            kernel: KernelFamily::CubicSpline,
            support_radius: h,
            particle_mass: mass,
            rest_density: 1000.0,
            viscosity: nu * 1000.0,
            viscosity_model: model,
            gravity: Vec3::ZERO,
            time_step: dt,
            ..SolverConfig::paper()
        };
        config.solver.xsph_viscosity = 0.0;
        let mut sim = Simulation::new(config, positions.clone(), velocities.clone())
            .expect("a valid lattice");
        sim.step().expect("one step");
        let p = sim.particles();
        let mut worst = 0.0f32;
        let mut checked = 0;
        for i in 0..p.len() {
            let start = p.ids[i] as usize;
            let (x, v0) = (positions[start], velocities[start]);
            if !interior(&x) || v0.x.abs() < 0.5 * speed {
                continue;
            }
            let change = (p.velocities[i].x - v0.x) / dt;
            let target = match model {
                ViscosityModel::MuellerLaplacian => expected[start].x,
                _ => -nu * k * k * v0.x,
            };
            worst = worst.max((change / target - 1.0).abs());
            checked += 1;
        }
        eprintln!(
            "PBF {model:?}: worst relative error of the step's Δv/Δt = {worst:.4} over {checked} particles"
        );
        assert!(checked > 50, "{checked} interior particles");
        assert!(worst < 0.05, "PBF {model:?}: Δv/Δt off by {worst}");
    }
}
