//! Where the time step breaks each method, pinned on the seed paper's case 1
//! (`scenes/paper/case1_block.ron`: 1000 particles fall 2.5 units onto the floor of a box), and
//! the seed's isolated-particle failure on a resting pool. The full maps are
//! `cargo xtask stability` (docs/stability/); every number below is measured there and here.
//!
//! Failure has two faces on case 1, and the tests pin both:
//! - **energy gain**: kinetic + potential energy above its initial value. Nothing in the scene
//!   adds energy (gravity is conservative, the walls keep 30 % of the normal speed, viscosity
//!   dissipates), so a gain is the integrator's doing. Forward Euler drifts smoothly by about
//!   0.1 % per ms of Δt over 2 s; past its edge the drift turns into a runaway (the seed paper's
//!   "abrupt velocity gains above 10 ms");
//! - **blow-up**: the solver's own detector (`Err(BlowUp)`: non-finite values, a speed over 1.5 c,
//!   a particle outside the box, and kinetic + potential energy 10 % above its start), which
//!   names the step, the time and the cause. Before the energy check, the detector fired only
//!   from 32 ms on and forward Euler's runaway between 11 and 24 ms went unreported.
//!
//! All case-1 runs are 2 simulated seconds (the scene's duration): forward Euler at the paper's 8 ms
//! gains energy from about 2.5 s on and blows up at 2.82 s (`tests/paper_cases.rs`).

mod common;

use common::*;
use glam::Vec3;
use sph::solver::{BlowUp, BlowUpCause, Integrator, Method, Simulation, StepStats};

const CASE1: &str = "paper/case1_block";
const DURATION: f64 = 2.0;

fn energy(s: &StepStats) -> f64 {
    s.kinetic_energy + s.potential_energy
}

/// What a run did.
#[derive(Debug)]
struct Outcome {
    /// The solver's blow-up, if it fired.
    blow_up: Option<BlowUp>,
    /// Largest rise of kinetic + potential energy above the initial value, relative to it.
    energy_gain: f64,
    /// Largest speed of any particle over the steps that returned `Ok`.
    max_speed: f32,
}

fn run_for(mut sim: Simulation, seconds: f64) -> Outcome {
    let initial = energy(sim.last_stats());
    let steps = (seconds / sim.config().time_step as f64).round() as usize;
    let mut out = Outcome {
        blow_up: None,
        energy_gain: 0.0,
        max_speed: 0.0,
    };
    for _ in 0..steps {
        match sim.step() {
            Ok(s) => {
                out.energy_gain = out.energy_gain.max((energy(&s) - initial) / initial);
                out.max_speed = out.max_speed.max(s.max_speed);
            }
            Err(e) => {
                if let BlowUpCause::EnergyGrowth { growth, .. } = e.cause {
                    out.energy_gain = out.energy_gain.max(growth);
                }
                out.blow_up = Some(e);
                break;
            }
        }
    }
    out
}

/// The paper's case 1 as it is (WCSPH, k = 2000, h = 3.9 spacings) with `integrator` and `dt`.
fn case1(integrator: Integrator, dt: f32) -> Simulation {
    let mut setup = setup(CASE1);
    setup.config.integrator = integrator;
    setup.config.time_step = dt;
    simulation(setup)
}

/// Case 1 resampled at h = 2 spacings (the iterative solvers' design point and the other
/// scenes' ratio; 27 neighbours instead of 155), with the mass that puts the lattice at rest
/// density for the method's kernel; everything else is the paper's.
fn case1_h2(method: Method, integrator: Integrator, dt: f32) -> Simulation {
    let mut setup = setup_with(CASE1, method);
    let c = &mut setup.config;
    c.support_radius = 2.0 * setup.spacing;
    c.particle_mass =
        sph::solver::rest_mass(c.kernel, c.rest_density, setup.spacing, c.support_radius);
    c.integrator = integrator;
    c.time_step = dt;
    simulation(setup)
}

/// The acoustic CFL bound 0.4 h / c of case 1 (c = √k).
fn acoustic_bound() -> f64 {
    let setup = setup(CASE1);
    let c = setup.config.eos.sound_speed(setup.config.rest_density) as f64;
    0.4 * setup.config.support_radius as f64 / c
}

#[test]
fn paper_wcsph_holds_the_papers_8_ms_for_two_seconds_with_either_integrator() {
    // Measured: forward Euler +0.76 % energy, max speed 20.9; symplectic Euler no gain, 16.8
    // (the splash off the floor; the block lands at 7.0).
    for (integrator, gain_bound) in [
        (Integrator::ForwardEuler, 0.02),
        (Integrator::SymplecticEuler, 0.001),
    ] {
        let out = run_for(case1(integrator, 0.008), DURATION);
        eprintln!("{integrator:?} at 8 ms: {out:?}");
        assert!(out.blow_up.is_none(), "{integrator:?}: {:?}", out.blow_up);
        assert!(
            out.energy_gain < gain_bound,
            "{integrator:?}: energy grew by {:.2} %",
            out.energy_gain * 100.0
        );
        assert!(out.max_speed < 30.0, "{integrator:?}: {}", out.max_speed);
    }
}

#[test]
fn paper_wcsph_fails_above_its_edge_and_the_solver_reports_the_runaway() {
    let bound = acoustic_bound();
    assert!((bound - 0.00894).abs() < 1e-4, "0.4 h/c = {bound}");
    // Forward Euler: the edge lies between 10 and 12 ms, 1.1–1.3 × the acoustic bound 8.9 ms.
    // Measured: 10 ms +0.95 % (the smooth drift), 12 ms +19 % and growing.
    let held = run_for(case1(Integrator::ForwardEuler, 0.010), DURATION);
    let failed = run_for(case1(Integrator::ForwardEuler, 0.012), DURATION);
    eprintln!("forward Euler at 10 ms: {held:?}\nforward Euler at 12 ms: {failed:?}");
    assert!(
        held.blow_up.is_none() && held.energy_gain < 0.02,
        "{held:?}"
    );
    assert!(failed.energy_gain > 0.10, "{failed:?}");
    assert!(
        0.010 > bound && 0.012 < 1.5 * bound,
        "the acoustic bound explains the edge"
    );
    // The runaway goes on until the detector stops it. Measured at 32 ms: the speed limit
    // (1.5 c = 67) at step 28, t = 0.896 s, just after the block lands.
    for (integrator, dt) in [
        (Integrator::ForwardEuler, 0.032),
        (Integrator::SymplecticEuler, 0.048),
    ] {
        let out = run_for(case1(integrator, dt), DURATION);
        eprintln!("{integrator:?} at {dt} s: {out:?}");
        let e = out
            .blow_up
            .unwrap_or_else(|| panic!("{integrator:?} at {dt} s: not detected"));
        assert!(e.step >= 1 && (e.step as f64) * dt as f64 <= DURATION + 1e-9);
        assert!((e.time - e.step as f64 * dt as f64).abs() < 1e-6);
        assert!(
            matches!(
                e.cause,
                BlowUpCause::SpeedLimit { .. }
                    | BlowUpCause::NonFinite { .. }
                    | BlowUpCause::EnergyGrowth { .. }
            ),
            "{e}"
        );
        assert!(e.to_string().contains(&format!("step {}", e.step)), "{e}");
    }
    // Symplectic Euler holds 3.5 × longer steps than forward Euler: measured at 24 ms, no
    // energy gain and the speed bounded; it fails between 32 and 48 ms.
    let out = run_for(case1(Integrator::SymplecticEuler, 0.024), DURATION);
    eprintln!("symplectic Euler at 24 ms: {out:?}");
    assert!(out.blow_up.is_none() && out.energy_gain < 0.001, "{out:?}");
}

#[test]
fn forward_eulers_energy_runaway_is_detected_between_its_edge_and_the_speed_limit() {
    // At 16 ms forward Euler is past its 11 ms edge but under 1.5 c until late: before the
    // energy check nothing stopped it (energy +19 % … +548 % between 11 and 24 ms). Now the run
    // stops with the energy cause as soon as KE + PE passes 10 % above its start.
    let out = run_for(case1(Integrator::ForwardEuler, 0.016), DURATION);
    eprintln!("forward Euler at 16 ms: {out:?}");
    let e = out.blow_up.expect("the runaway is detected");
    let BlowUpCause::EnergyGrowth { growth, limit } = e.cause else {
        panic!("expected the energy cause, got {e}");
    };
    assert!(
        (limit - 0.1).abs() < 1e-12,
        "the scene's default limit: {limit}"
    );
    assert!(
        growth > limit && growth < 1.0,
        "stopped as it passed: {growth}"
    );
    let message = e.to_string();
    assert!(
        message.contains("energy grew by") && message.contains(&format!("step {}", e.step)),
        "{message}"
    );
    // With the check off the same run goes on gaining energy (the detector, not the run, changed).
    let mut unchecked = setup(CASE1);
    unchecked.config.integrator = Integrator::ForwardEuler;
    unchecked.config.time_step = 0.016;
    unchecked.config.energy_growth_limit = None;
    let free = run_for(simulation(unchecked), (e.time + 0.2).min(DURATION));
    assert!(free.energy_gain > growth, "{free:?}");
}

/// PCISPH, DFSPH and PBF on case 1 at h = 2 spacings with step `dt` for the whole duration: no
/// blow-up, under 5 % energy gain, and no splash faster than 5 × the landing speed of 7.
fn assert_incompressible_methods_hold(dt: f32) {
    for method in [Method::Pcisph, Method::Dfsph, Method::Pbf] {
        let out = run_for(case1_h2(method, Integrator::SymplecticEuler, dt), DURATION);
        eprintln!("{method:?} at {} ms, h = 2 s: {out:?}", dt * 1e3);
        assert!(out.blow_up.is_none(), "{method:?}: {:?}", out.blow_up);
        assert!(out.energy_gain < 0.05, "{method:?}: {out:?}");
        assert!(out.max_speed < 5.0 * 7.0, "{method:?}: {out:?}");
    }
}

#[test]
fn incompressible_methods_hold_case_1_where_wcsph_blows_up() {
    // On case 1 at h = 2 spacings: at the paper's own h = 3.9 spacings (155 neighbours) PCISPH
    // blows up at the landing at every step from 1 to 64 ms, DFSPH at most, and PBF's
    // artificial pressure shoots the block apart (docs/stability/). At h = 2 spacings WCSPH's
    // edges are 1.7 ms (forward Euler) and 10.9 ms (symplectic Euler), PCISPH's 20 ms, DFSPH's
    // 23 ms; PBF holds from 9 ms up. Measured at 16 ms: WCSPH's detector fires at t = 0.56 s
    // (forward Euler, still falling: the block's own oscillation runs away) and 0.78 s
    // (symplectic Euler, at the landing); PCISPH, DFSPH and PBF land and settle with no
    // blow-up, energy gains of 0.09 %, 0 and 0.9 %, and the fastest splash at 25, 16 and 9
    // units/s (the block lands at 7; bound 5 × 7).
    let dt = 0.016;
    for integrator in [Integrator::ForwardEuler, Integrator::SymplecticEuler] {
        let out = run_for(case1_h2(Method::Wcsph, integrator, dt), DURATION);
        eprintln!("WCSPH {integrator:?} at 16 ms, h = 2 s: {out:?}");
        assert!(out.blow_up.is_some(), "WCSPH {integrator:?} held 16 ms");
    }
    assert_incompressible_methods_hold(dt);
}

#[test]
fn incompressible_methods_hold_small_steps_on_the_papers_kernels() {
    // The paper's scene keeps `family: Mueller`. With the spiky gradient in their pressure
    // solves PCISPH blew up at every Δt ≤ 1.8 ms here (t = 1.03 s at 1 ms: a pair pressed into
    // the floor–wall edge barely changes its poly6 density, so the solve piles up pressure that
    // spiky then over-applies, 82 kPa in one step) and PBF at ≤ 1–3 ms (t = 1.29 s at 1 ms).
    // They now take poly6's own gradient (`methods::with_consistent_kernels`); DFSPH keeps
    // spiky's (with poly6's it gained 11 % energy at the landing). Measured at 1 ms: no blow-up,
    // no energy gain, fastest splash 18.1 (PCISPH), 20.2 (DFSPH), 16.2 (PBF) units/s.
    let dt = 0.001;
    assert_incompressible_methods_hold(dt);
}

/// A resting pool (the tank scene settled for 1 s with `method`) and one particle released
/// 0.18 m above its surface in the middle; returns the energy gain (J) and the dropped
/// particle's largest speed and height, the settled surface, and the fastest pool particle.
fn drop_onto_pool(method: Method, dt: f32, clamp: bool) -> DropOutcome {
    let mut setup = setup_with("validation/hydrostatic_tank", method);
    setup.config.time_step = dt;
    setup.config.clamp_negative_pressure = clamp;
    let config = setup.config.clone();
    let mut pool = simulation(setup);
    let steps = (1.0 / dt as f64).round() as usize;
    if let Err(e) = run(&mut pool, steps) {
        // Without a remedy for tension the pool itself may not settle: that fails the checks
        // as surely as a misbehaving drop does.
        return DropOutcome {
            blow_up: Some(e),
            gain_j: f64::NAN,
            e0: f64::NAN,
            fall_energy_j: f64::NAN,
            free_fall_speed: f32::NAN,
            speed: f32::NAN,
            height: f32::NAN,
            final_height: f32::NAN,
            surface: f32::NAN,
            release: f32::NAN,
            pool_speed: f32::NAN,
        };
    }
    let snap = pool.snapshot();
    let mut heights: Vec<f32> = snap.positions.iter().map(|p| p.y).collect();
    heights.sort_by(f32::total_cmp);
    let surface = heights[heights.len() * 99 / 100];
    let release = 0.78f32;
    let (mut positions, mut velocities) = (snap.positions, snap.velocities);
    positions.push(Vec3::new(0.2, release, 0.2));
    velocities.push(Vec3::ZERO);
    let id = (positions.len() - 1) as u32;
    let mass = config.particle_mass as f64;
    let gravity = config.gravity.length() as f64;
    let mut sim = Simulation::new(config, positions, velocities).expect("valid");
    let e0 = energy(sim.last_stats());
    let mut out = DropOutcome {
        blow_up: None,
        gain_j: 0.0,
        e0,
        fall_energy_j: mass * gravity * (release - surface) as f64,
        free_fall_speed: (2.0 * gravity * (release - surface) as f64).sqrt() as f32,
        speed: 0.0,
        height: 0.0,
        final_height: 0.0,
        surface,
        release,
        pool_speed: 0.0,
    };
    for _ in 0..steps {
        match sim.step() {
            Ok(s) => out.gain_j = out.gain_j.max(energy(&s) - e0),
            Err(e) => {
                out.blow_up = Some(e);
                break;
            }
        }
        let p = sim.particles();
        for (k, &pid) in p.ids.iter().enumerate() {
            let v = p.velocities[k].length();
            if pid == id {
                out.speed = out.speed.max(v);
                out.height = out.height.max(p.positions[k].y);
                out.final_height = p.positions[k].y;
            } else {
                out.pool_speed = out.pool_speed.max(v);
            }
        }
    }
    out
}

#[derive(Debug)]
#[allow(dead_code)] // read through Debug
struct DropOutcome {
    blow_up: Option<BlowUp>,
    gain_j: f64,
    e0: f64,
    fall_energy_j: f64,
    free_fall_speed: f32,
    speed: f32,
    height: f32,
    final_height: f32,
    surface: f32,
    release: f32,
    pool_speed: f32,
}

#[test]
fn an_isolated_particle_dropped_onto_a_resting_pool_neither_gains_energy_nor_shoots_away() {
    // The seed's failure: with negative pressures, a lone particle near the surface is pulled
    // in by the under-dense surface layer and shot off. Every method cuts tension (WCSPH's
    // clamp, PCISPH/DFSPH/PBF count only compression), so the particle falls, enters the pool
    // and stays. Bounds: the total kinetic + potential energy never rises more than 0.5 % of
    // its initial value above it (measured: WCSPH +0.43 J of 269 J, 0.16 %, which is the settled
    // WCSPH pool breathing by itself, ±0.5 J without the drop; PCISPH, DFSPH, PBF < 0.07 J); no
    // particle, the dropped one included, is ever faster than 1.1 × the free-fall speed from the
    // release point to the settled surface (1.9–2.1 m/s; measured 1.75–1.76 for the dropped
    // particle, 0.27–0.71 in the pool); the dropped particle never rises above its release point
    // and ends below the surface + h (it ends 0.005–0.04 m below the surface).
    let passes = |out: &DropOutcome| {
        // (NaN, e.g. a surface above the release point, fails every comparison.)
        let speed_bound = 1.1 * out.free_fall_speed;
        out.blow_up.is_none()
            && out.gain_j < 0.005 * out.e0
            && out.speed < speed_bound
            && out.pool_speed < speed_bound
            && out.height <= out.release + 1e-4
            && out.final_height < out.surface + 0.08
    };
    let mut failures = Vec::new();
    for (method, dt) in [
        (Method::Wcsph, 0.001),
        (Method::Pcisph, 0.004),
        (Method::Dfsph, 0.004),
        (Method::Pbf, 0.004),
    ] {
        let out = drop_onto_pool(method, dt, true);
        eprintln!("{method:?}: {out:?}");
        if !passes(&out) {
            failures.push(format!("{method:?}: {out:?}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    // The same checks catch the failure with the remedy off: WCSPH without the clamp. Measured:
    // the pool does not even settle (its surface tears apart under tension, particles reach
    // 56–61 m/s, the solver's speed limit, and the ceiling), and when the pool does get through
    // its second of settling the dropped particle reaches 24 m/s.
    let out = drop_onto_pool(Method::Wcsph, 0.001, false);
    eprintln!("WCSPH without the clamp: {out:?}");
    assert!(!passes(&out), "unclamped WCSPH passed the checks: {out:?}");
}
