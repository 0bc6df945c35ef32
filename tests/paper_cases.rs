//! The seed paper's three experiments, run for real through the bundled scenes, checked for
//! physical sense: stable at the paper's 8 ms forward-Euler step, in the box, falling, settling.

mod common;

use common::*;
use sph::solver::{BlowUpCause, Integrator};

const PAPER_CASES: [&str; 3] = [
    "paper/case1_block",
    "paper/case2_front_collision",
    "paper/case3_side_collision",
];

#[test]
fn every_paper_case_is_stable_for_a_simulated_second_with_forward_euler_at_8_ms() {
    for name in PAPER_CASES {
        let setup = setup(name);
        assert_eq!(
            setup.positions.len(),
            1000,
            "{name}: the paper's 1000 particles"
        );
        assert_eq!(setup.config.integrator, Integrator::ForwardEuler);
        assert_eq!(setup.config.time_step, 0.008);
        let container = setup
            .config
            .container
            .clone()
            .expect("paper cases have a box");
        let mut sim = simulation(setup);
        let steps = (1.0 / 0.008f64).round() as usize;
        let stats = run(&mut sim, steps).unwrap_or_else(|e| panic!("{name}: {e}"));
        for s in &stats {
            assert!(
                s.max_speed.is_finite() && s.kinetic_energy.is_finite(),
                "{name}: non-finite state"
            );
            assert!(
                s.max_speed < 50.0,
                "{name}: a particle reached {} at step {}",
                s.max_speed,
                s.step
            );
        }
        assert!(
            sim.particles()
                .positions
                .iter()
                .all(|p| p.is_finite() && container.contains(*p)),
            "{name}: particles left the box"
        );
        assert!((sim.time() - 1.0).abs() < 1e-6);
    }
}

#[test]
fn case1_block_falls_then_settles_with_symplectic_euler() {
    let mut setup = setup("paper/case1_block");
    setup.config.integrator = Integrator::SymplecticEuler;
    let mut sim = simulation(setup);
    let start = centroid(&sim);
    let energy = |s: &sph::solver::StepStats| s.kinetic_energy + s.potential_energy;
    let initial_energy = energy(sim.last_stats());
    let stats = run(&mut sim, 500).expect("stable for the scene's 4 s");
    let end = centroid(&sim);
    assert!(
        end.y < start.y - 1.5,
        "the block falls: centroid height {} -> {}",
        start.y,
        end.y
    );
    // Falling 2.5 units gives the block kinetic energy; by the end the walls and viscosity must
    // have taken nearly all of it, and the total never exceeds what it started with.
    let peak = stats.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max);
    let late = stats[375..].iter().map(|s| s.kinetic_energy).sum::<f64>() / 125.0;
    let worst_gain = stats
        .iter()
        .map(|s| energy(s) - initial_energy)
        .fold(f64::MIN, f64::max);
    eprintln!(
        "case 1, symplectic Euler: peak kinetic energy {peak:.1}, mean over the last second {late:.1}, largest energy gain {worst_gain:.1}"
    );
    assert!(
        late < 0.05 * peak,
        "the block settles: mean kinetic energy {late} vs peak {peak}"
    );
    assert!(
        worst_gain < 0.01 * initial_energy,
        "total energy grew by {worst_gain} (initial {initial_energy})"
    );
}

/// The seed's forward Euler is stable at 8 ms for the first second (above), but it is not
/// energy-stable: an undamped oscillation grows by a factor (1 + ω²Δt²)^½ per step. Over 4 s of
/// case 1 the total energy rises past its initial value, which no physical process here can do,
/// until a particle passes the speed limit (measured: step 352, t = 2.82 s); symplectic Euler on
/// the same scene loses energy monotonically. This test records that limitation (and fails if it
/// ever stops being true, so that the scene comments and docs can be updated).
#[test]
fn forward_euler_injects_energy_over_four_seconds_where_symplectic_euler_does_not() {
    let energy = |s: &sph::solver::StepStats| s.kinetic_energy + s.potential_energy;
    let mut outcomes = Vec::new();
    for integrator in [Integrator::ForwardEuler, Integrator::SymplecticEuler] {
        let mut setup = setup("paper/case1_block");
        setup.config.integrator = integrator;
        let mut sim = simulation(setup);
        let initial = energy(sim.last_stats());
        let mut gain = f64::MIN;
        let mut blew_up = None;
        for _ in 0..500 {
            match sim.step() {
                Ok(s) => gain = gain.max(energy(&s) - initial),
                Err(e) => {
                    blew_up = Some(e);
                    break;
                }
            }
        }
        eprintln!(
            "{integrator:?}: largest total-energy gain {gain:.1} (initial {initial:.1}), blow-up: {blew_up:?}"
        );
        outcomes.push((gain, blew_up, initial));
    }
    let (fe_gain, fe_blow_up, initial) = &outcomes[0];
    assert!(
        *fe_gain > 0.1 * initial || fe_blow_up.is_some(),
        "forward Euler stayed energy-stable"
    );
    let (se_gain, se_blow_up, initial) = &outcomes[1];
    assert!(
        se_blow_up.is_none(),
        "symplectic Euler blew up: {se_blow_up:?}"
    );
    assert!(
        *se_gain < 0.01 * initial,
        "symplectic Euler gained {se_gain}"
    );
}

#[test]
fn collisions_bring_the_blocks_together() {
    for name in ["paper/case2_front_collision", "paper/case3_side_collision"] {
        let mut sim = simulation(setup(name));
        let n = sim.particles().len();
        let gap = |sim: &sph::solver::Simulation| {
            let snap = sim.snapshot();
            let a = snap.positions[..n / 2].iter().map(|p| p.x).sum::<f32>() / (n / 2) as f32;
            let b = snap.positions[n / 2..].iter().map(|p| p.x).sum::<f32>() / (n / 2) as f32;
            b - a
        };
        let before = gap(&sim);
        run(&mut sim, 60).expect("stable");
        let after = gap(&sim);
        assert!(
            after < before - 1.5,
            "{name}: block centres {before} apart, then {after}"
        );
    }
}

#[test]
fn the_papers_tension_without_a_clamp_blows_up_and_is_reported() {
    // p = k(ρ − ρ0) taken literally: the block's under-dense surface pulls in so hard that the
    // 8 ms forward-Euler step explodes within a few steps; the solver must say when and why.
    let mut loaded = scene("paper/case1_block");
    loaded.scene.material.clamp_negative_pressure = false;
    let mut sim = simulation(loaded.build(&Default::default()).unwrap());
    let error = run(&mut sim, 100).expect_err("must blow up");
    eprintln!("{error}");
    assert!(error.step <= 20, "detected on step {}", error.step);
    assert!(
        matches!(error.cause, BlowUpCause::SpeedLimit { .. }),
        "cause: {:?}",
        error.cause
    );
    assert!(error.to_string().contains(&format!("step {}", error.step)));
}
