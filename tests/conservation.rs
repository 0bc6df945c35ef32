//! Conservation laws on the paper's case 2 with its box and gravity taken away: nothing external
//! acts, so total momentum must stay at its initial value (to round-off) and kinetic energy,
//! with viscosity on and negative pressure clamped, can only be converted or dissipated.

mod common;

use common::*;
use glam::Vec3;
use sph::solver::{Integrator, Settling};

fn free_collision(integrator: Integrator, dt: f32) -> sph::solver::Simulation {
    free_collision_settling(integrator, dt, None)
}

fn free_collision_settling(
    integrator: Integrator,
    dt: f32,
    settling: Option<Settling>,
) -> sph::solver::Simulation {
    let mut loaded = scene("paper/case2_front_collision");
    loaded.scene.domain = None;
    loaded.scene.gravity = [0.0; 3];
    let mut setup = loaded.build(&Default::default()).unwrap();
    setup.config.integrator = integrator;
    setup.config.time_step = dt;
    setup.config.settling = settling;
    // Give the blocks different speeds and a sideways drift, so the total momentum is not zero
    // by symmetry and its conservation is a real test.
    let n = setup.velocities.len();
    for (i, v) in setup.velocities.iter_mut().enumerate() {
        *v = if i < n / 2 {
            Vec3::new(5.0, 0.5, 0.0)
        } else {
            Vec3::new(-3.0, 0.0, -0.5)
        };
    }
    simulation(setup)
}

#[test]
fn a_damped_start_scales_the_momentum_by_one_minus_dt_over_tau_each_step_then_stops() {
    // The internal forces conserve momentum, so the settling drag −v/τ, applied to every
    // particle alike, must scale the total momentum by exactly 1 − Δt/τ per step while it acts
    // (t < 0.1 s: steps 1–25 at 4 ms) and leave it constant after. A drag applied to some
    // particles only, or one step too many or too few, breaks one of the two.
    // Leap-frog too: it overwrites the particles' velocities every step from its own half-step
    // ones, so a drag that missed those would leave its momentum at p0.
    let (dt, tau) = (0.004f32, 0.04f32);
    let keep = 1.0 - (dt / tau) as f64;
    let settling = Settling {
        duration: 0.1,
        time_constant: tau,
        before_start: false,
    };
    for integrator in [Integrator::SymplecticEuler, Integrator::LeapFrog] {
        let mut sim = free_collision_settling(integrator, dt, Some(settling));
        let p0 = sim.last_stats().momentum;
        let stats = run(&mut sim, 60).expect("stable");
        for s in &stats[..25] {
            let expected = p0 * keep.powi(s.step as i32);
            let error = (s.momentum - expected).length();
            assert!(
                error < 1e-5 * p0.length(),
                "{integrator:?}, step {}: momentum {} where the drag alone gives {expected}",
                s.step,
                s.momentum
            );
        }
        // Step 25 is the last damped one: from step 26 on the momentum stays where it was.
        let settled = stats[24].momentum;
        for s in &stats[25..] {
            assert!(
                (s.momentum - settled).length() < 1e-5 * p0.length(),
                "{integrator:?}, step {}: momentum {} changed after the damping stopped ({settled})",
                s.step,
                s.momentum
            );
        }
    }
}

#[test]
fn a_settling_before_the_start_restarts_the_clock_at_rest_and_runs_once() {
    // `before_start`: the drag acts for `duration` before t = 0, then the velocities are set to
    // zero and the clock, the step count and the energy reference restart. The first `step`
    // runs it when the caller did not; a resumed checkpoint (taken after it) does not again.
    let (dt, tau) = (0.004f32, 0.04f32);
    let settling = Settling {
        duration: 0.1,
        time_constant: tau,
        before_start: true,
    };
    for integrator in [Integrator::SymplecticEuler, Integrator::LeapFrog] {
        let mut explicit = free_collision_settling(integrator, dt, Some(settling));
        let start = explicit.particles().positions.clone();
        let report = explicit
            .settle_before_start()
            .expect("stable")
            .expect("a settling to run");
        assert_eq!(report.steps, 25, "{integrator:?}: 0.1 s at 4 ms");
        assert!((report.duration - 0.1).abs() < 1e-9, "{report:?}");
        assert!(report.max_speed > 0.0);
        assert_ne!(explicit.particles().positions, start, "it moved nothing");
        assert_eq!((explicit.steps(), explicit.time()), (0, 0.0));
        let at_rest = explicit.last_stats();
        assert_eq!(at_rest.kinetic_energy, 0.0, "{integrator:?}: not at rest");
        assert_eq!(at_rest.momentum, glam::DVec3::ZERO);
        assert!(
            (explicit.initial_energy() - (at_rest.kinetic_energy + at_rest.potential_energy)).abs()
                <= 1e-9 * explicit.initial_energy().abs().max(1.0),
            "{integrator:?}: the energy reference is not the settled state's"
        );
        assert!(
            explicit.settle_before_start().expect("stable").is_none(),
            "ran twice"
        );

        // The lazy path gives the same run, bit for bit, and counts from step 1.
        let mut lazy = free_collision_settling(integrator, dt, Some(settling));
        let explicit_steps = run(&mut explicit, 10).expect("stable");
        let lazy_steps = run(&mut lazy, 10).expect("stable");
        assert_eq!(lazy_steps[0].step, 1);
        assert!((lazy_steps[0].time - dt as f64).abs() < 1e-9);
        assert_eq!(explicit_steps, lazy_steps, "{integrator:?}");
        assert_eq!(explicit.particles().positions, lazy.particles().positions);
        // Undamped from t = 0: at rest and free of external forces, the momentum stays zero.
        let drift = lazy_steps
            .iter()
            .map(|s| s.momentum.length())
            .fold(0.0, f64::max);
        let scale: f64 = lazy
            .particles()
            .velocities
            .iter()
            .map(|v| v.length() as f64)
            .sum::<f64>()
            * lazy.config().particle_mass as f64;
        assert!(
            drift <= 1e-5 * scale,
            "{integrator:?}: momentum {drift} after a start at rest (scale {scale})"
        );

        // A checkpoint taken now resumes without settling again.
        let checkpoint =
            sph::solver::Checkpoint::from_bytes(&lazy.checkpoint().to_bytes()).expect("round trip");
        let mut resumed =
            sph::solver::Simulation::resume(lazy.config().clone(), checkpoint).expect("resumes");
        let next = run(&mut lazy, 3).expect("stable");
        let resumed_next = run(&mut resumed, 3).expect("stable");
        assert_eq!(
            next, resumed_next,
            "{integrator:?}: the resumed run settled again"
        );
    }
}

#[test]
fn total_momentum_is_conserved_to_round_off_without_walls_or_gravity() {
    for integrator in [
        Integrator::ForwardEuler,
        Integrator::SymplecticEuler,
        Integrator::LeapFrog,
    ] {
        let mut sim = free_collision(integrator, 0.004);
        let p0 = sim.last_stats().momentum;
        let scale: f64 = sim
            .particles()
            .velocities
            .iter()
            .map(|v| v.length() as f64)
            .sum::<f64>()
            * sim.config().particle_mass as f64;
        let stats = run(&mut sim, 250).expect("stable");
        let worst = stats
            .iter()
            .map(|s| (s.momentum - p0).length())
            .fold(0.0, f64::max);
        eprintln!(
            "{integrator:?}: momentum {p0} -> {}, worst drift {worst:.3e} of {scale:.3e}",
            stats.last().unwrap().momentum
        );
        // f32 particle state: each step rounds every velocity update at ~1e-7 relative.
        assert!(
            worst < 1e-5 * scale,
            "{integrator:?}: momentum drifted by {worst} (scale {scale})"
        );
        assert!(p0.length() > 100.0 * worst);
    }
}

#[test]
fn kinetic_energy_never_grows_in_a_free_collision_with_viscosity() {
    let mut sim = free_collision(Integrator::SymplecticEuler, 0.002);
    let ke0 = sim.last_stats().kinetic_energy;
    let stats = run(&mut sim, 1000).expect("stable");
    let peak = stats.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max);
    let last = stats.last().unwrap().kinetic_energy;
    eprintln!("kinetic energy {ke0:.2} -> {last:.2}, peak {peak:.2}");
    assert!(
        peak <= ke0 * (1.0 + 1e-3),
        "kinetic energy grew from {ke0} to {peak}"
    );
    assert!(
        last < 0.9 * ke0,
        "the collision dissipates: {ke0} -> {last}"
    );
}

/// The dam break with density-map walls: gravity converts potential into kinetic energy, walls
/// and viscosity dissipate it, nothing can add any. (With projection-only walls the pile-up
/// against the far wall used to inject energy: E rose 7 kJ above its start by t = 2 s.)
#[test]
fn dam_break_total_energy_never_grows() {
    for method in [sph::solver::Method::Wcsph, sph::solver::Method::Dfsph] {
        let overrides = sph::scenes::Overrides {
            spacing: Some(0.1),
            method: Some(method),
        };
        let mut setup = scene("dam_break").build(&overrides).unwrap();
        if method == sph::solver::Method::Dfsph {
            setup.config.time_step = 0.002;
        }
        let steps = (1.5 / setup.config.time_step as f64).round() as usize;
        let mut sim = simulation(setup);
        let e0 = sim.last_stats().kinetic_energy + sim.last_stats().potential_energy;
        let stats = run(&mut sim, steps).expect("stable");
        let worst = stats
            .iter()
            .map(|s| s.kinetic_energy + s.potential_energy - e0)
            .fold(f64::MIN, f64::max);
        let peak_kinetic = stats.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max);
        eprintln!(
            "{method:?}: E0 = {e0:.1} J, largest gain {worst:.2} J, peak kinetic {peak_kinetic:.1} J"
        );
        assert!(peak_kinetic > 0.3 * e0, "{method:?}: the column collapses");
        assert!(
            worst < 0.005 * e0,
            "{method:?}: total energy grew by {worst} J"
        );
    }
}

/// Issue 14, item 3: no method gains energy at the largest step its CFL rule allows
/// (`SolverConfig::step_limits`, what `sph check` prints: WCSPH the acoustic 0.4 (h/2)/c, the
/// others the advective 0.4 (h/2)/v), on the bundled resting tank (1 s) and Martin & Moyce at
/// a/10 (0.35 s). The gain is the peak of kinetic + potential energy above its start (after a
/// WCSPH tank's settling), against the 0.5 % of the start.
#[test]
fn no_method_gains_energy_at_the_largest_step_its_cfl_rule_allows() {
    for name in ["validation/hydrostatic_tank", "validation/martin_moyce"] {
        for method in sph::solver::Method::ALL {
            let overrides = sph::scenes::Overrides {
                spacing: None,
                method: Some(method),
            };
            let mut setup = scene(name).build(&overrides).unwrap();
            // As `sph check` takes it: the fastest initial particle or √(2 g H).
            let initial = setup
                .velocities
                .iter()
                .map(|v| v.length())
                .fold(0.0, f32::max);
            let limits = setup
                .config
                .step_limits(setup.config.expected_flow_speed(initial));
            let (dt, binding) = limits.binding(method);
            setup.config.time_step = dt;
            setup.config.energy_growth_limit = None;
            let duration = setup.duration;
            let mut sim = simulation(setup);
            sim.settle_before_start().expect("the settling holds");
            let e0 = sim.last_stats().kinetic_energy + sim.last_stats().potential_energy;
            let steps = (duration / dt as f64).round() as usize;
            let stats = run(&mut sim, steps)
                .unwrap_or_else(|e| panic!("{name}, {method:?} at {dt} s: {e}"));
            let gain = stats
                .iter()
                .map(|s| s.kinetic_energy + s.potential_energy - e0)
                .fold(0.0, f64::max);
            eprintln!(
                "{name}, {method:?} at the {binding} limit {dt:.3e} s: gain {:.4} % of {e0:.2} J",
                100.0 * gain / e0
            );
            assert!(
                gain <= 0.005 * e0,
                "{name}, {method:?} at {dt} s gained {gain} J of {e0} J"
            );
        }
    }
}
