//! Every pressure solver on a resting column (`scenes/validation/hydrostatic_tank.ron`, 1500
//! particles, 0.6 m of water, density-map walls) and on every bundled scene.
//!
//! Bounds, and why:
//! - stability: no blow-up in 2 s (the solver's own detector: non-finite values, speed over the
//!   limit, escapes);
//! - rest: at the end the fastest particle is slower than 0.1 √(g H) = 0.24 m/s, every method
//!   (PBF had 0.15 √(g H) until its closing signed pass, session 11: its 4 compression-only
//!   iterations left the bulk jittering at 4.6–6.1 % of √(g H) once settled, 1.1–1.4 % with the
//!   pass, docs/validation.md) — a column that sloshes or leaks energy fails this by an order of
//!   magnitude;
//! - density: the mean compression over the run stays below the method's tolerance (PCISPH,
//!   DFSPH: 0.1 %), below 0.5 % for PBF (4 iterations) and below 1 % for WCSPH (c ≈ 10 × the
//!   free-fall speed gives ~1 % by the usual Mach² estimate);
//! - time step: WCSPH is stable at 1 ms and blows up at 4 ms; PCISPH and DFSPH hold the column
//!   at 4 ms, DFSPH and PBF also at 8 ms (measured; WCSPH's acoustic limit 0.4 h / c ≈ 0.9 ms).

mod common;

use common::*;
use sph::solver::{BlowUp, Method, Simulation, SolverConfig, StepStats};

const TANK: &str = "validation/hydrostatic_tank";
const COLUMN_HEIGHT: f64 = 0.6;

fn tank(method: Method, dt: f32) -> Simulation {
    tank_with(method, dt, |_| {})
}

/// [`tank`] with `configure` applied to the solver configuration last.
fn tank_with(method: Method, dt: f32, configure: impl FnOnce(&mut SolverConfig)) -> Simulation {
    let mut setup = setup_with(TANK, method);
    setup.config.time_step = dt;
    configure(&mut setup.config);
    simulation(setup)
}

fn run_for(sim: &mut Simulation, seconds: f64) -> Result<Vec<StepStats>, BlowUp> {
    let steps = (seconds / sim.config().time_step as f64).round() as usize;
    run(sim, steps)
}

#[test]
fn every_method_holds_a_resting_column() {
    let rest_speed = 0.1 * (9.81 * COLUMN_HEIGHT).sqrt();
    // DFSPH at the tank's step (2 ms) with its default warm start, and at twice that with the
    // warm start bounded (`warm_start_bound: 4`): unbounded at 4 ms the column moves at 0.26
    // m/s, over this bound (SPlisHSPlasH's form; the bound costs iterations on dam breaks).
    for (method, dt, bound, speed_bound, density_bound) in [
        (Method::Wcsph, 0.001, None, rest_speed, 0.01),
        (Method::Pcisph, 0.004, None, rest_speed, 0.001),
        (Method::Dfsph, 0.002, None, rest_speed, 0.001),
        (Method::Dfsph, 0.004, Some(4.0), rest_speed, 0.001),
        (Method::Pbf, 0.004, None, rest_speed, 0.005),
    ] {
        let mut sim = tank_with(method, dt, |config| config.solver.warm_start_bound = bound);
        let stats = run_for(&mut sim, 2.0).unwrap_or_else(|e| panic!("{method:?} at {dt} s: {e}"));
        let last = stats.last().unwrap();
        let mean_error = stats
            .iter()
            .map(|s| s.density_error_mean as f64)
            .sum::<f64>()
            / stats.len() as f64;
        let iterations = stats
            .iter()
            .map(|s| s.solver_iterations as f64)
            .sum::<f64>()
            / stats.len() as f64;
        eprintln!(
            "{method:?} dt = {dt}, warm start bound {bound:?}: final max speed {:.3} m/s, mean density error {:.4} %, {iterations:.1} iterations/step",
            last.max_speed,
            mean_error * 100.0
        );
        assert!(
            (last.max_speed as f64) < speed_bound,
            "{method:?}: still moving at {} m/s",
            last.max_speed
        );
        assert!(
            mean_error < density_bound,
            "{method:?}: mean density error {mean_error}"
        );
        let container = sim.config().container.clone().unwrap();
        assert!(
            sim.particles()
                .positions
                .iter()
                .all(|p| container.contains(*p))
        );
    }
}

#[test]
fn incompressible_methods_take_steps_where_wcsph_blows_up() {
    assert!(
        run_for(&mut tank(Method::Wcsph, 0.001), 1.0).is_ok(),
        "WCSPH is stable at 1 ms"
    );
    let error = run_for(&mut tank(Method::Wcsph, 0.004), 1.0)
        .expect_err("WCSPH at 4 ms is past its acoustic limit");
    eprintln!("WCSPH at 4 ms: {error}");
    for (method, dt) in [
        (Method::Pcisph, 0.004),
        (Method::Dfsph, 0.004),
        (Method::Dfsph, 0.008),
        (Method::Pbf, 0.008),
    ] {
        let stats = run_for(&mut tank(method, dt), 1.0)
            .unwrap_or_else(|e| panic!("{method:?} at {dt} s: {e}"));
        assert!(
            stats.iter().all(|s| s.max_speed < 2.0),
            "{method:?} at {dt} s stays calm"
        );
    }
}

#[test]
fn iterative_solvers_report_iterations_and_converge() {
    for method in [Method::Pcisph, Method::Dfsph] {
        let mut sim = tank(method, 0.004);
        let stats = run_for(&mut sim, 0.5).unwrap();
        let settings = sim.config().solver;
        let unconverged: Vec<&StepStats> = stats
            .iter()
            .filter(|s| s.density_error_mean > settings.tolerance)
            .collect();
        eprintln!(
            "{method:?}: {} of {} steps ended above the tolerance",
            unconverged.len(),
            stats.len()
        );
        // A solve stops early only when converged; one that is not converged used every iteration.
        let max_for_method = if method == Method::Dfsph {
            2 * settings.max_iterations
        } else {
            settings.max_iterations
        };
        assert!(
            unconverged
                .iter()
                .all(|s| s.solver_iterations >= settings.max_iterations.min(max_for_method))
        );
        assert!(
            unconverged.len() * 100 <= stats.len(),
            "{method:?}: {} unconverged steps",
            unconverged.len()
        );
        assert!(
            stats.iter().all(|s| s.solver_iterations >= 2),
            "{method:?} iterates at least twice"
        );
        assert!(stats.iter().all(|s| s.solver_iterations <= max_for_method));
    }
}

#[test]
fn every_method_runs_every_bundled_scene() {
    for scene in [
        "dam_break",
        "dam_break_obstacle",
        "paper/case1_block",
        "paper/case2_front_collision",
        "paper/case3_side_collision",
        "validation/hydrostatic_tank",
    ] {
        for method in Method::ALL {
            // Every method with the energy check on: PBF too, since its artificial pressure is
            // off by default (at the dam break's 0.25 ms it stopped the run on step 6, +12 %).
            let setup = setup_with(scene, method);
            assert!(setup.config.energy_growth_limit.is_some());
            let mut sim = simulation(setup);
            let stats = run(&mut sim, 20).unwrap_or_else(|e| panic!("{method:?} on {scene}: {e}"));
            assert!(stats.iter().all(|s| s.max_speed.is_finite()));
            assert_eq!(sim.method_name(), method.name());
        }
    }
}

#[test]
fn adaptive_steps_follow_the_courant_condition() {
    let mut setup = setup_with("dam_break", Method::Dfsph);
    // cfl 0.1: Δt = 0.01 m / v_max falls below the 5 ms cap once the water moves faster than
    // 2 m/s (with 0.4 the cap held until a corner jet passed 8 m/s, which no longer happens).
    setup.config.time_stepping = sph::solver::TimeStepping::Adaptive {
        cfl: 0.1,
        min: 1e-5,
        max: 0.005,
    };
    let h = setup.config.support_radius;
    let mut sim = simulation(setup);
    let stats = run(&mut sim, 200).expect("stable");
    for pair in stats.windows(2) {
        // Each step is chosen from the previous step's fastest particle.
        let expected = (0.1 * h / pair[0].max_speed).clamp(1e-5, 0.005);
        assert!(
            (pair[1].dt - expected).abs() <= 1e-6 * expected.max(1e-3),
            "dt {} vs {expected}",
            pair[1].dt
        );
    }
    assert!(
        stats.last().unwrap().dt < stats[0].dt,
        "the step shrinks as the column accelerates"
    );
    let total: f64 = stats.iter().map(|s| s.dt as f64).sum();
    assert!((sim.time() - total).abs() < 1e-6 * total);
}

#[test]
fn every_viscosity_model_runs_in_every_method_and_removes_energy() {
    use sph::solver::ViscosityModel;
    for model in [
        ViscosityModel::Laminar,
        ViscosityModel::Artificial { alpha: 0.05 },
    ] {
        for method in [Method::Wcsph, Method::Pcisph, Method::Dfsph, Method::Pbf] {
            let mut setup = setup_with("validation/hydrostatic_tank", method);
            setup.config.viscosity_model = model;
            setup.config.viscosity = 1.0e-3;
            let mut sim = simulation(setup);
            let start = sim.last_stats().kinetic_energy + sim.last_stats().potential_energy;
            let stats = run(&mut sim, 50).unwrap_or_else(|e| panic!("{method:?} {model:?}: {e}"));
            let end = stats.last().unwrap();
            let gain = end.kinetic_energy + end.potential_energy - start;
            assert!(
                gain < 1e-3 * start,
                "{method:?} {model:?}: energy grew by {gain} J of {start} J"
            );
        }
    }
}

/// DFSPH's divergence solve warm-started from 0.9 of its last stiffness (an option since
/// session 13) against SPlisHSPlasH's ½ (the default), on SPlisHSPlasH's DamBreakModel
/// (`benches/scenes/splishsplash_dam_break.ron`) coarsened to 2744 particles, at its tolerances
/// (0.05 % / 0.1 %) for 0.3 s: measured 4.76 against 5.67 iterations a step (59k: 5.87
/// against 9.28), and neither gains energy where the cube lands, which a share of 1 did (+4.4 %
/// at 118k; docs/performance.md, "DFSPH's divergence warm start").
#[test]
fn dfsph_divergence_warm_start_at_0_9_cuts_iterations_without_gaining_energy() {
    let run_with = |share: Option<f32>| {
        let loaded = sph::scenes::load(repo_path("benches/scenes/splishsplash_dam_break.ron"))
            .expect("bench scene parses");
        let mut setup = loaded
            .build(&sph::scenes::Overrides {
                spacing: Some(0.07),
                method: Some(Method::Dfsph),
            })
            .expect("bench scene is valid");
        setup.config.time_step = 0.0056;
        if let Some(share) = share {
            setup.config.solver.dfsph_divergence_warm_start = share;
        }
        let mut sim = simulation(setup);
        let e0 = sim.last_stats().kinetic_energy + sim.last_stats().potential_energy;
        // 0.3 s at the scene's step scaled to this spacing.
        let stats = run(&mut sim, 54).expect("stable");
        let iterations = stats
            .iter()
            .map(|s| s.solver_iterations as f64)
            .sum::<f64>()
            / stats.len() as f64;
        let gain = stats
            .iter()
            .map(|s| s.kinetic_energy + s.potential_energy - e0)
            .fold(f64::MIN, f64::max)
            / e0;
        (iterations, gain)
    };
    let (carried_iterations, carried_gain) = run_with(Some(0.9));
    let (half_iterations, half_gain) = run_with(None);
    eprintln!(
        "iterations a step: 0.9 {carried_iterations:.2}, ½ (default) {half_iterations:.2}; \
         peak energy gain {carried_gain:.5} / {half_gain:.5}"
    );
    assert!(
        carried_iterations < 0.9 * half_iterations,
        "{carried_iterations} against {half_iterations}"
    );
    for gain in [carried_gain, half_gain] {
        assert!(gain < 0.005, "energy grew by {:.2} %", 100.0 * gain);
    }
}
