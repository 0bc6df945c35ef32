//! Issue 14's hydrostatic acceptance checks on the resting tank
//! (`scenes/validation/hydrostatic_tank.ron`, 0.6 m of water, h = 2 spacings), for every method
//! and both wall models (`DensityMap`, `Particles`): the interior pressure written to the output
//! against ρ0 g (H − y), the force of the fluid on the solids against its weight, and rest.
//!
//! Averages are over the last 0.3 s of a 1 s run (4 s where the targets are for the settled
//! tank), sampled every 10 ms (≥ 4 periods of the
//! column's first acoustic mode 4H/c ≈ 0.065 s). `examples/hydrostatic.rs` prints the same
//! table at any spacing (docs/validation.md has the finer resolutions, which are too slow here).
//!
//! What is met at the bundled resolution is asserted in the default run; the issue's floor-force
//! and rest targets (within 1 %, under 2 % of √(gH)) for every method in single runs are the
//! `#[ignore]`d survey below, run with `cargo test --test hydrostatic -- --ignored` (in session
//! 14 seven of its eight cases met them; DFSPH between particle walls sat at 2.0 %), and asserted
//! per method on medians of three runs by the tests after it.

#[path = "common/hydrostatic.rs"]
mod hydrostatic;

use hydrostatic::{
    Job, Measurement, measure, measure_configured, median_and_range, offset_step, on_own_threads,
};
use sph::solver::{Method, WallModel, WallPressure};

const SPACING: f32 = 0.04;

/// Every method with both wall models, `duration` seconds, measured over the last 0.3 s.
fn all_runs(duration: f64) -> Vec<(Method, WallModel, Measurement)> {
    let cases: Vec<(Method, WallModel)> = Method::ALL
        .into_iter()
        .flat_map(|method| [WallModel::DensityMap, WallModel::Particles].map(|w| (method, w)))
        .collect();
    let jobs = cases
        .iter()
        .map(|&(method, walls)| -> Job<'_, Measurement> {
            Box::new(move || measure(method, walls, None, SPACING, duration, 0.3))
        })
        .collect();
    let mut runs = Vec::new();
    for ((method, walls), m) in cases.into_iter().zip(on_own_threads(jobs)) {
        let (lo, hi) = m.slope_range();
        eprintln!(
            "{method:?} {walls:?}: slope {:.3} [{lo:.3}–{hi:.3}], floor force {:.4} × weight (Newton's residual {:+.4}), max speed {:.3} √(gH), compression {:.3} %, {:?}",
            m.mean_slope(),
            m.mean_floor_force(),
            m.newton_residual,
            m.max_speed as f64 / m.natural_speed,
            m.density_error * 100.0,
            m.failure
        );
        runs.push((method, walls, m));
    }
    runs
}

#[test]
fn every_methods_pressure_is_hydrostatic_in_the_interior() {
    // Issue 14's bound at the coarsest resolution: the mean interior slope within 5 % of ρ0 g.
    // Before (today's commit at the start of the work, same fit): WCSPH +75 %, PCISPH +30 %,
    // DFSPH −64 % (its pressure was one step's κ); now 0.99–1.04 for every method and wall.
    // The floor force and the rest speed are held here to what keeps them physical while the
    // issue's tighter targets (1 %, 2 % of √(gH)) are open: the ignored test below.
    //
    // DFSPH is held to the same bounds since 2026-12-21, when its solves began applying the
    // increment of their last check (Bender & Koschier's loop): its frames measured 0.98–1.09
    // (maps) and 0.93–1.08 (particles) ρ0 g, where they pulsed between 0.3 and 1.7 before and
    // the 0.3 s mean was a sample of the pulse (0.96–1.07 with the grid's anchor shifted).
    let mut failures = Vec::new();
    for (method, walls, m) in all_runs(1.0) {
        let name = format!("{method:?} {walls:?}");
        if let Some(f) = &m.failure {
            failures.push(format!("{name}: {f}"));
            continue;
        }
        let slope = m.mean_slope();
        if (slope - 1.0).abs() > 0.05 {
            failures.push(format!("{name}: slope {slope:.3} ρ0 g"));
        }
        let force = m.mean_floor_force();
        if (force - 1.0).abs() > 0.05 {
            failures.push(format!("{name}: floor force {force:.4} × the weight"));
        }
        // The floor force read is the force the method applied: whatever the tank does, the
        // wall force minus the weight is the fluid's change of momentum. Measured |residual|
        // ≤ 0.001 for every method and wall; PCISPH's and PBF's forces read with the particles'
        // own densities in p/ρ² (their force divides by ρ0²) missed it by 0.006 and 0.013
        // (docs/validation.md, "The floor force of PCISPH and PBF").
        if m.newton_residual.abs() > 0.003 {
            failures.push(format!(
                "{name}: the wall force read is not the force applied: (F − W)/W − ΔP/(W T) = {:+.4}",
                m.newton_residual
            ));
        }
        if m.max_speed as f64 > 0.2 * m.natural_speed {
            failures.push(format!("{name}: moving at {} m/s", m.max_speed));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
#[ignore = "a survey: single runs of every method at its defaults against issue 14's floor force within 1 % and rest under 2 % of √(gH), chaotic at that level (7 of 8 met in session 14); the asserted medians of three are the tests below; see docs/validation.md"]
fn issue_14_targets_floor_force_within_one_percent_and_rest() {
    // Judged once settled: 4 s, the last 0.3 s. Met so far by WCSPH with the extrapolated wall
    // pressure (the test below), with the default Akinci term by PCISPH on density maps; not
    // at the default settings this test runs. DFSPH meets all three at its 2 ms step in the
    // median of three runs since its closing signed sweep (session 10; single runs reach 2.2 %
    // and, once, 8.6 %: the DFSPH test below), PBF at its defaults since its closing signed
    // pass (session 11; every one of ten runs under 2 %: the PBF test below; 4.6–5.8 %
    // before). WCSPH with Akinci's term missed the floor force (0.988) because its column
    // still rang as a whole at 4 s (12 Hz, 2 cm/s; docs/validation.md) until a tank began to
    // settle before its start by default (session 14: the WCSPH test below). Single runs here,
    // and the rest is chaotic at the 2 % level, so this stays a survey, not an assertion: run
    // in session 14, seven of the eight cases met all three targets (floor force 0.9974–1.0000,
    // slope 1.008–1.036, max speed 0.8–1.9 % of √(gH)) and DFSPH between particle walls missed
    // the rest bound by a hair (2.0 %; its median of three, the DFSPH test below, meets it).
    let mut failures = Vec::new();
    for (method, walls, m) in all_runs(4.0) {
        let name = format!("{method:?} {walls:?}");
        let slope = m.mean_slope();
        if (slope - 1.0).abs() > 0.05 {
            failures.push(format!("{name}: slope {slope:.3} ρ0 g"));
        }
        let force = m.mean_floor_force();
        if (force - 1.0).abs() > 0.01 {
            failures.push(format!("{name}: floor force {force:.4} × the weight"));
        }
        if m.max_speed as f64 > 0.02 * m.natural_speed {
            failures.push(format!(
                "{name}: max speed {:.3} √(gH)",
                m.max_speed as f64 / m.natural_speed
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Item 1's first two targets at the bundled resolution: the slope within 5 %, the floor force
/// within 1 % (and no failure); what misses, by how much.
fn slope_and_floor_failures(walls: WallModel, m: &Measurement) -> Vec<String> {
    if let Some(f) = &m.failure {
        return vec![format!("{walls:?}: {f}")];
    }
    let mut failures = Vec::new();
    if (m.mean_slope() - 1.0).abs() > 0.05 {
        failures.push(format!("{walls:?}: slope {:.3}", m.mean_slope()));
    }
    if (m.mean_floor_force() - 1.0).abs() > 0.01 {
        failures.push(format!(
            "{walls:?}: floor force {:.4}",
            m.mean_floor_force()
        ));
    }
    failures
}

/// Item 1's three targets at the bundled resolution for a tank run 4 s: the slope within 5 %,
/// the floor force within 1 %, under 2 % of √(gH) for good by 3.7 s; what misses, by how much.
fn settled_failures(walls: WallModel, m: &Measurement) -> Vec<String> {
    let mut failures = slope_and_floor_failures(walls, m);
    if m.failure.is_some() {
        return failures;
    }
    let rest = m.max_speed as f64 / m.natural_speed;
    if rest >= 0.02 || m.settled_after.is_none_or(|t| t > 3.7) {
        failures.push(format!(
            "{walls:?}: max speed {rest:.4} √(gH), settled after {:?} s",
            m.settled_after
        ));
    }
    failures
}

/// Runs the tank 4 s with `method` (and `configure`) on both wall models, those in
/// `near_the_bound` three times, at the step one unit in the last place below, at and above the
/// configured one (the others once, at the configured step), and asserts item 1's three settled
/// targets on each wall model's median run ([`settled_failures`] on the medians of the slope,
/// the floor force, the max speed and the settling time).
///
/// Why three runs: the rest figure is the single fastest particle over 0.3 s, and the tank at
/// rest is chaotic at that level. Runs whose steps differ by one unit in the last place (the
/// same physics) end with max speeds 0.99–3.89 % of √(gH) (WCSPH with the extrapolated wall
/// pressure between particle walls, five such runs; docs/validation.md, "Item 1 at a glance"),
/// so one run's figure near the 2 % bound says little and any change of round-off elsewhere
/// would flip it. The slope and the floor force move by a few thousandths only. Where five
/// such runs all stay well under the bound one run is enough (CI's time is limited).
fn assert_settles_with_both_wall_models(
    method: Method,
    wall_pressure: Option<WallPressure>,
    near_the_bound: &[WallModel],
    configure: impl Fn(&mut sph::solver::SolverConfig) + Sync,
) {
    let walls_models = [WallModel::DensityMap, WallModel::Particles];
    let steps = |walls: WallModel| -> &'static [i32] {
        if near_the_bound.contains(&walls) {
            &[-1, 0, 1]
        } else {
            &[0]
        }
    };
    let configure = &configure;
    let jobs = walls_models
        .into_iter()
        .flat_map(|walls| steps(walls).iter().map(move |&ulps| (walls, ulps)))
        .map(|(walls, ulps)| -> Job<'_, Measurement> {
            Box::new(move || {
                measure_configured(method, walls, wall_pressure, SPACING, 4.0, 0.3, |config| {
                    configure(config);
                    offset_step(config, ulps);
                })
            })
        })
        .collect();
    let mut all_runs = on_own_threads(jobs).into_iter();
    let mut failures = Vec::new();
    for walls in walls_models {
        let runs: Vec<Measurement> = all_runs.by_ref().take(steps(walls).len()).collect();
        for m in &runs {
            eprintln!(
                "{method:?} {walls:?}, dt {:e} s, 4 s: slope {:.3}, floor force {:.4} (Newton's residual {:+.4}), max speed {:.4} √(gH), settled after {:?} s",
                m.dt,
                m.mean_slope(),
                m.mean_floor_force(),
                m.newton_residual,
                m.max_speed as f64 / m.natural_speed,
                m.settled_after
            );
        }
        if let Some(f) = runs.iter().find_map(|m| m.failure.as_ref()) {
            failures.push(format!("{walls:?}: {f}"));
            continue;
        }
        // Every run's floor force is the force its method applied (as in
        // `every_methods_pressure_is_hydrostatic_in_the_interior`).
        failures.extend(
            runs.iter()
                .filter(|m| m.newton_residual.abs() > 0.003)
                .map(|m| {
                    format!(
                        "{walls:?}, dt {:e} s: (F − W)/W − ΔP/(W T) = {:+.4}",
                        m.dt, m.newton_residual
                    )
                }),
        );
        let pick = |f: &dyn Fn(&Measurement) -> f64| median_and_range(runs.iter().map(f)).0;
        let settled = pick(&|m| m.settled_after.unwrap_or(f64::INFINITY));
        let median_run = Measurement {
            slopes: vec![pick(&|m| m.mean_slope())],
            floor_forces: vec![pick(&|m| m.mean_floor_force())],
            max_speed: pick(&|m| m.max_speed as f64) as f32,
            settled_after: settled.is_finite().then_some(settled),
            ..runs[runs.len() / 2].clone()
        };
        failures.extend(
            settled_failures(walls, &median_run)
                .into_iter()
                .map(|f| format!("{f} (the median of {} runs)", runs.len())),
        );
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn wcsph_with_the_extrapolated_wall_pressure_settles_to_rest_and_the_walls_carry_its_weight() {
    // Issue 14's item 1 at the bundled resolution, judged once the tank has settled: 4 s, the
    // last 0.3 s (docs/validation.md, "Item 1 at a glance"). With the extrapolated wall pressure
    // WCSPH meets all three targets with both wall models. Over five runs a unit in the last
    // place of Δt apart: slope 1.021–1.026 (maps) and 1.012–1.022 (particles) ρ0 g, floor force
    // 1.0000 and 0.9999–1.0000 of the weight, max speed 1.27–1.46 % (median 1.32 %) and
    // 0.99–3.89 % (median 1.40 %; one run in five has a particle over 2 % at 3.9 s) of √(gH).
    // Here maps one run (1.32 %; all five under 1.5 %), particles the median of three (1.40 /
    // 1.85 / 3.89 %, median 1.85 %, settled from 3.63 s). With Akinci's term alone it is still
    // moving at 4 s (2.35–3.42 %) and the floor force is 0.987–0.993.
    let extrapolated = WallPressure::Extrapolated { filter_time: 0.2 };
    assert_settles_with_both_wall_models(
        Method::Wcsph,
        Some(extrapolated),
        &[WallModel::Particles],
        |_| {},
    );
}

#[test]
fn wcsph_at_the_tanks_defaults_settles_before_its_start_to_rest_and_the_walls_carry_its_weight() {
    // Started undamped from the continuum's hydrostatic profile, WCSPH with Akinci's wall term
    // rings in the column's first mode (12 Hz, 2 cm/s mean vertical speed, undamped at 4 s: the
    // scene's ν damps a mode that long over tens of seconds), so the floor force over the last
    // 0.3 s of 4 s is 0.987–0.990 of the weight (the momentum changing, not a missing term) and
    // the fastest particle 2.35–3.42 % of √(gH): the start lattice is not the discrete
    // equilibrium of the method and its walls (Akinci's bottom layer sinks from half a spacing
    // to a tenth above the floor). The tank's default (`sph_scenes::EQUILIBRIUM_START`) settles
    // it first: one second of drag −v/τ, τ = 0.1 s, before t = 0, then at rest and undamped.
    // Measured here (4 s after it, three runs a unit of Δt apart per wall model): floor force
    // 1.0000 in all six, slope 1.018–1.033 ρ0 g, max speed 0.81 / 0.97 / 1.52 % (maps) and
    // 0.80 / 1.33 / 2.53 % (particles) of √(gH), settled from 1.67–3.73 s (docs/validation.md,
    // "An equilibrium start"). The same drag during the run's first second instead (the damped
    // start, `before_start: false`) gave medians of 1.66 / 1.57 % over the last 0.3 s of 4 s.
    assert_settles_with_both_wall_models(
        Method::Wcsph,
        None,
        &[WallModel::DensityMap, WallModel::Particles],
        |config| {
            assert_eq!(
                config.settling,
                Some(sph::scenes::EQUILIBRIUM_START),
                "the tank's default"
            )
        },
    );
}

#[test]
fn dfsph_at_its_default_tolerance_holds_the_tank_with_steady_frames_and_the_floor_its_weight() {
    // Until 2026-12-21 DFSPH's solves stopped at the check that passed without applying the
    // increment it had just computed, so at rest its divergence solve (1 % per step, never
    // reached) never acted and the density solve applied one increment a step: the tank moved
    // at 0.15 √(gH), its frames pulsed between 0.60 and 1.42 ρ0 g, floor force 1.025 (maps).
    // Applying it (Bender & Koschier 2017, Alg. 2 and 3; SPlisHSPlasH): slope 1.041
    // [0.994–1.076] and 1.049 [0.987–1.126] ρ0 g, 3.4 % and 3.5 % of √(gH). With the closing
    // signed sweep (session 10) the frames hold within ±1 %: this run, 4 s, the last 0.3 s,
    // slope 1.036 [1.036–1.037] (maps) and 1.034 [1.033–1.035] (particles) ρ0 g, floor force
    // 1.0000, in 4.0 iterations a step. The frame bounds are 3× tighter than before the sweep
    // (which fails them by 0.05 with particle walls); the rest bound of item 1 is the test
    // above's, on the median of three runs.
    let walls_models = [WallModel::DensityMap, WallModel::Particles];
    let jobs = walls_models
        .map(|walls| -> Job<'_, Measurement> {
            Box::new(move || measure(Method::Dfsph, walls, None, SPACING, 4.0, 0.3))
        })
        .into();
    let mut failures = Vec::new();
    for (walls, m) in walls_models.into_iter().zip(on_own_threads(jobs)) {
        let rest = m.max_speed as f64 / m.natural_speed;
        let (lo, hi) = m.slope_range();
        eprintln!(
            "DFSPH {walls:?}, 4 s: slope {:.3} [{lo:.3}–{hi:.3}], floor force {:.4}, max speed {rest:.4} √(gH), {:.1} iterations",
            m.mean_slope(),
            m.mean_floor_force(),
            m.iterations
        );
        failures.extend(slope_and_floor_failures(walls, &m));
        if m.failure.is_some() {
            continue;
        }
        if rest > 0.05 {
            failures.push(format!("{walls:?}: max speed {rest:.4} √(gH)"));
        }
        if lo < 0.95 || hi > 1.08 {
            failures.push(format!("{walls:?}: frames {lo:.3}–{hi:.3} ρ0 g"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn dfsph_at_its_default_step_settles_to_rest_with_both_wall_models() {
    // DFSPH's density solve corrects compression only, so an over-correction stays until the
    // next step: at the tank's 2 ms step that one-sided correction kept the tank at 3.4–3.5 %
    // of √(gH) (at 1 ms, half the step, 1.94–1.96 % in the median of five runs), whatever the
    // tolerance or the iteration count. The closing signed sweep (`dfsph_signed_sweep`, ω =
    // 0.3) takes part of it back; over five runs a unit in the last place of Δt apart: slope
    // 1.030–1.038 (maps) and 1.016–1.037 (particles) ρ0 g, floor force 1.0000, max speed median
    // 1.71 % [1.01–2.21] and 1.41 % [1.22–8.64] of √(gH) (3 of 10 runs over 2 %, each a single
    // particle kicked beside a wall; docs/validation.md, "DFSPH's signed sweep"). Here the
    // median of three per wall model. Without the sweep this fails the rest bound by 1.7×.
    let both = [WallModel::DensityMap, WallModel::Particles];
    assert_settles_with_both_wall_models(Method::Dfsph, None, &both, |_| {});
}

#[test]
fn pbf_at_its_defaults_settles_to_rest_with_both_wall_models() {
    // PBF's constraint counts only compression, so an iteration that over-corrects a particle
    // is never taken back: at its 4 ms step with the default 4 iterations the tank stayed at
    // 4.6 % (maps) and 5.8 % (particles) of √(gH) (medians of five; 5 iterations: 5.2 %, 5.0 %),
    // while 16 iterations or a quarter of the step met item 1. The closing signed pass
    // (`pbf_signed_sweep`, ω = 0.3, session 11) takes part of it back: over five runs a unit
    // in the last place of Δt apart, slope 1.000–1.017 (maps) and 0.995–1.010 (particles) ρ0 g,
    // floor force 0.9980–1.0003 and 0.9974–0.9989 of the weight, max speed median 1.14 %
    // [0.82–1.61] and 1.39 % [1.01–1.85] of √(gH), every one of ten runs under 2 %
    // (docs/validation.md, "PBF's signed pass"). Here the median of three per wall model;
    // without the pass this fails the rest bound by 2.3×.
    let both = [WallModel::DensityMap, WallModel::Particles];
    assert_settles_with_both_wall_models(Method::Pbf, None, &both, |_| {});
}

#[test]
fn pcisph_at_its_defaults_writes_a_steady_pressure() {
    // PCISPH restarts its solve from zero every step, and in a deep column its pressure after
    // k iterations grows roughly in proportion to k (the long modes converge slowly). With the
    // paper's stop (the first passing check keeps its full update) the count alternated (7.6 a
    // step on average at the tank's 2 ms) and the pressure pulsed with it: the frames' slopes
    // over the last 0.3 s of 4 s were 0.93–1.23 (maps) and 0.80–1.22 (particles) ρ0 g while the
    // floor force averaged over every step was the weight within 0.05 % (docs/validation.md,
    // "PCISPH's floor force is a sampling of a pulsing pressure"). The interpolated stop
    // (`pcisph_interpolated_stop`, the default since session 12) keeps the share of the last
    // update that matches where the tolerance was crossed between the last two checks, so the
    // pressure no longer jumps with the count: over
    // five runs a unit of Δt apart, frames within ±0.5 % in every run (1.023–1.035 maps,
    // 1.017–1.029 particles ρ0 g), floor force 1.0000, max speed medians 1.09 % and 1.24 % of
    // √(gH) (one run of five over 2 % with each wall model; docs/validation.md, "PCISPH's
    // interpolated stop"). Here the tests' step, one run per wall model.
    let walls_models = [WallModel::DensityMap, WallModel::Particles];
    let jobs = walls_models
        .map(|walls| -> Job<'_, Measurement> {
            Box::new(move || {
                measure_configured(Method::Pcisph, walls, None, SPACING, 4.0, 0.3, |_| {})
            })
        })
        .into();
    let mut failures = Vec::new();
    for (walls, m) in walls_models.into_iter().zip(on_own_threads(jobs)) {
        let (lo, hi) = m.slope_range();
        eprintln!(
            "PCISPH {walls:?}, defaults, 4 s: slope {:.3} [{lo:.3}–{hi:.3}], floor force {:.4} (every step {:.4}), max speed {:.4} √(gH), {:.1} iterations",
            m.mean_slope(),
            m.mean_floor_force(),
            m.step_floor_force,
            m.max_speed as f64 / m.natural_speed,
            m.iterations
        );
        failures.extend(settled_failures(walls, &m));
        if m.failure.is_some() {
            continue;
        }
        if hi - lo > 0.01 {
            failures.push(format!("{walls:?}: frames {lo:.3}–{hi:.3} ρ0 g"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn the_extrapolated_wall_pressure_holds_the_bottom_layer_and_steadies_wcsph() {
    // Adami et al. 2012's wall pressure from the filtered pressure (docs/validation.md,
    // "Extrapolated wall pressure"): on the 1500-particle tank WCSPH's bottom layer stays near
    // its lattice height s/2 (Akinci's term alone lets it sink to 0.08–0.10 s), the interior
    // slope holds in every frame (measured 0.961–1.049 maps, 0.887–1.087 particles; 0.74–1.28
    // with Akinci) and the walls carry the weight (1.010–1.012).
    let extrapolated = WallPressure::Extrapolated { filter_time: 0.2 };
    let walls_models = [WallModel::DensityMap, WallModel::Particles];
    let jobs = walls_models
        .into_iter()
        .flat_map(|walls| [WallPressure::Akinci, extrapolated].map(|p| (walls, p)))
        .map(|(walls, pressure)| -> Job<'_, Measurement> {
            Box::new(move || measure(Method::Wcsph, walls, Some(pressure), SPACING, 1.0, 0.3))
        })
        .collect();
    let mut runs = on_own_threads(jobs).into_iter();
    let mut failures = Vec::new();
    for walls in walls_models {
        let (Some(akinci), Some(m)) = (runs.next(), runs.next()) else {
            unreachable!("two runs per wall model")
        };
        let (lo, hi) = m.slope_range();
        eprintln!(
            "WCSPH {walls:?}: lowest {:.2} s (Akinci {:.2} s), slope {:.3} [{lo:.3}–{hi:.3}], floor force {:.4}, max speed {:.3} √(gH)",
            m.lowest,
            akinci.lowest,
            m.mean_slope(),
            m.mean_floor_force(),
            m.max_speed as f64 / m.natural_speed
        );
        if let Some(f) = &m.failure {
            failures.push(format!("{walls:?}: {f}"));
            continue;
        }
        if m.lowest < 0.3 || akinci.lowest > 0.2 {
            failures.push(format!(
                "{walls:?}: lowest particle {:.2} s extrapolated, {:.2} s Akinci",
                m.lowest, akinci.lowest
            ));
        }
        if (m.mean_slope() - 1.0).abs() > 0.02 || lo < 0.85 || hi > 1.15 {
            failures.push(format!(
                "{walls:?}: slope {:.3} [{lo:.3}–{hi:.3}]",
                m.mean_slope()
            ));
        }
        if (m.mean_floor_force() - 1.0).abs() > 0.02 {
            failures.push(format!(
                "{walls:?}: floor force {:.4}",
                m.mean_floor_force()
            ));
        }
        if m.max_speed as f64 > 0.1 * m.natural_speed {
            failures.push(format!("{walls:?}: moving at {} m/s", m.max_speed));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn warm_started_pcisph_meets_the_two_percent_slope_at_12k_particles_with_the_extrapolated_wall_pressure()
 {
    // Issue 14's 2 % at the finer resolution, for the method and wall treatment that reach it
    // (docs/validation.md): restarting its pressure at zero every step PCISPH sat at 0.908 ρ0 g
    // in every frame here, with the floor carrying 0.95 of the weight (its 0.1 % tolerance
    // stops the iterations before the pressure is rebuilt); from half the last step's pressure
    // (`solver: (pcisph_warm_start: 0.5)`) it measures 1.011 [1.010–1.013] and 0.996 in 3.0
    // iterations a step. The warm start is off by default: the 96k tank shakes with it.
    let m = measure_configured(
        Method::Pcisph,
        WallModel::DensityMap,
        Some(WallPressure::Extrapolated { filter_time: 0.2 }),
        0.02,
        1.0,
        0.3,
        |config| config.solver.pcisph_warm_start = 0.5,
    );
    let (lo, hi) = m.slope_range();
    eprintln!(
        "PCISPH, 12k, extrapolated: slope {:.3} [{lo:.3}–{hi:.3}], floor force {:.4}, max speed {:.3} √(gH), {:.1} iterations",
        m.mean_slope(),
        m.mean_floor_force(),
        m.max_speed as f64 / m.natural_speed,
        m.iterations
    );
    assert!(m.failure.is_none(), "{:?}", m.failure);
    assert!(
        (m.mean_slope() - 1.0).abs() < 0.02,
        "slope {}",
        m.mean_slope()
    );
    assert!(lo > 0.98 && hi < 1.04, "frames {lo}–{hi}");
    assert!((m.mean_floor_force() - 1.0).abs() < 0.01);
    assert!((m.max_speed as f64) < 0.05 * m.natural_speed);
    assert!(m.iterations < 4.5, "{} iterations a step", m.iterations);
}

#[test]
fn a_wcsph_tank_settles_before_its_start_by_default_and_nothing_else_does() {
    // The scene rule of `sph_scenes::EQUILIBRIUM_START`: WCSPH water that all starts at rest at
    // the hydrostatic profile, between walls with Akinci's term, filling the container across
    // gravity. A dam break's column, the iterative methods (whose solves make their own start),
    // the extrapolated wall pressure (balanced from the hydrostatic start) and a scene that sets
    // `settling` itself keep what they had.
    use sph::scenes::format::{WallPressureName, WallsName};
    let load = |name: &str| {
        sph::scenes::load(
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.ron")),
        )
        .expect("bundled scene parses")
    };
    let settling = |loaded: &sph::scenes::LoadedScene, method: Option<Method>| {
        loaded
            .build(&sph::scenes::Overrides {
                spacing: None,
                method,
            })
            .expect("bundled scene is valid")
            .config
            .settling
    };
    let tank = load("validation/hydrostatic_tank");
    assert_eq!(
        settling(&tank, None),
        Some(sph::scenes::EQUILIBRIUM_START),
        "the bundled WCSPH tank"
    );
    for method in [Method::Pcisph, Method::Dfsph, Method::Pbf] {
        assert_eq!(settling(&tank, Some(method)), None, "{method:?}");
    }
    let mut particles = tank.clone();
    particles.scene.domain.as_mut().expect("walls").walls = WallsName::Particles;
    assert!(settling(&particles, None).is_some(), "particle walls");
    let mut extrapolated = tank.clone();
    extrapolated
        .scene
        .domain
        .as_mut()
        .expect("walls")
        .wall_pressure = WallPressureName::Extrapolated { filter_s: 0.2 };
    assert_eq!(
        settling(&extrapolated, None),
        None,
        "extrapolated wall pressure"
    );
    let mut projection = tank.clone();
    projection.scene.domain.as_mut().expect("walls").walls = WallsName::Projection;
    projection.scene.probes = None; // its floor-force probe needs walls that push
    assert_eq!(settling(&projection, None), None, "projection walls");
    let mut narrower = tank.clone();
    narrower.scene.fluid[0].max = Some([0.3, 0.6, 0.4]);
    assert_eq!(
        settling(&narrower, None),
        None,
        "a column that does not fill the tank"
    );
    let mut moving = tank.clone();
    moving.scene.fluid[0].velocity = [0.1, 0.0, 0.0];
    assert_eq!(settling(&moving, None), None, "water that starts moving");
    let mut explicit = tank.clone();
    explicit.scene.time.settling = Some(sph::scenes::format::SettlingSettings {
        duration: 0.0,
        time_constant: 0.1,
        before_start: false,
    });
    let off = settling(&explicit, None).expect("as written");
    assert_eq!((off.duration, off.before_start), (0.0, false), "turned off");
    let dam_break = load("dam_break");
    assert_eq!(
        settling(&dam_break, Some(Method::Wcsph)),
        None,
        "a dam break"
    );
}

#[test]
fn a_wcsph_block_at_rest_starts_at_the_hydrostatic_number_density_and_rest_at_rho0() {
    // Item 1: a WCSPH block at rest under gravity starts at the hydrostatic profile (ρ from the
    // EOS inverted at the weight of the water above, DualSPHysics' and TrixiParticles' start);
    // `initial_density: Rest` starts it at ρ0, and the incompressible methods always start at ρ0
    // (their solves make their own pressure). Read at t = 0, before any step (so before any
    // settling), at 12k particles.
    use sph::scenes::format::InitialDensity;
    let spacing = 0.02;
    let tank = sph::scenes::load(
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("scenes/validation/hydrostatic_tank.ron"),
    )
    .expect("bundled scene parses");
    // The particles at t = 0 ordered by id, with the EOS pressure of their summed densities
    // (unclamped, so that a stretched start would show).
    let start = |loaded: &sph::scenes::LoadedScene, method: Option<Method>| {
        let setup = loaded
            .build(&sph::scenes::Overrides {
                spacing: Some(spacing),
                method,
            })
            .expect("bundled scene is valid");
        let simulation =
            sph::solver::Simulation::new(setup.config, setup.positions, setup.velocities)
                .expect("a valid start");
        let config = simulation.config();
        let p = simulation.particles();
        let mut by_id: Vec<(u32, glam::Vec3, f64)> = (0..p.len())
            .map(|i| {
                let pressure = config
                    .eos
                    .pressure(p.densities[i], config.rest_density, false);
                (p.ids[i], p.positions[i], pressure as f64)
            })
            .collect();
        by_id.sort_by_key(|e| e.0);
        (by_id, config.container.clone().expect("the tank has walls"))
    };
    let (height, rho0, g) = (0.6_f64, 1000.0_f64, 9.81_f64);
    let support = 2.0 * spacing as f64;
    let mut at_rest = tank.clone();
    at_rest.scene.fluid[0].initial_density = InitialDensity::Rest;
    let (uniform, container) = start(&at_rest, None);
    let (hydrostatic, _) = start(&tank, None);
    assert_eq!(uniform.len(), hydrostatic.len());
    // Particles more than h from every wall and the surface in the uncompressed lattice; a
    // particle's hydrostatic pressure is the weight of the water above it, ρ0 g (H − y0) with y0
    // its uncompressed height (the compression moves it lower but keeps the mass above it).
    let interior = |x: glam::Vec3| {
        let (x, y, z) = (x.x as f64, x.y as f64, x.z as f64);
        [x, z].iter().all(|&c| c > support && c < 0.4 - support)
            && y > support
            && y < height - support
    };
    let samples: Vec<(f64, f64)> = uniform
        .iter()
        .zip(&hydrostatic)
        .filter(|(u, _)| interior(u.1))
        .map(|(u, h)| (height - u.1.y as f64, h.2))
        .collect();
    assert!(samples.len() > 2000, "{} interior particles", samples.len());
    // The layers are spaced for the EOS-inverted density (the number density); the density
    // summation reads a compression along y as κ times it, κ = −Σ_j V_j y_j² W'(r_j)/r_j over
    // the filled lattice with V_j = s³ (the particle mass ρ0/Σ_j W_j makes V_j 3e-5 larger, which
    // is negligible here; the moment also scales the SPH gradient of a linear field):
    // 1.020 for the cubic spline at h = 2 spacings, so the written pressure at t = 0 is
    // κ ρ0 g (H − y0), 2 % steeper than the continuum's (docs/validation.md, "The hydrostatic
    // start read at t = 0").
    let kernel = <sph::kernels::CubicSpline as sph::kernels::Kernel>::new(support as f32);
    let reach = 3;
    let mut kappa = 0.0_f64;
    for i in -reach..=reach {
        for j in -reach..=reach {
            for k in -reach..=reach {
                let x = glam::Vec3::new(i as f32, j as f32, k as f32) * spacing;
                let r = x.length();
                if r > 0.0 && r < support as f32 {
                    let dw = sph::kernels::Kernel::derivative(&kernel, r) as f64;
                    kappa -= (spacing as f64).powi(3) * (x.y as f64).powi(2) * dw / r as f64;
                }
            }
        }
    }
    // The slope of p against the uncompressed height over the same interior, in units of ρ0 g:
    // the fit the measurements use, given each particle at y0 with its pressure at t = 0.
    let heights: Vec<glam::Vec3> = uniform.iter().map(|u| u.1).collect();
    let pressures: Vec<f32> = hydrostatic.iter().map(|h| h.2 as f32).collect();
    let slope = sph::solver::diagnostics::hydrostatic_fit(
        &heights,
        &pressures,
        &container,
        height,
        support as f32,
        rho0 as f32,
        g as f32,
    )
    .expect("an interior to fit")
    .slope_ratio;
    let worst = samples
        .iter()
        .map(|&(d, p)| (p - kappa * rho0 * g * d).abs() / (rho0 * g * height))
        .fold(0.0, f64::max);
    eprintln!(
        "hydrostatic start at t = 0: slope {slope:.4} ρ0 g (κ = {kappa:.4}), worst {worst:.2e} ρ0 g H off κ ρ0 g (H − y0)"
    );
    assert!(
        (kappa - 1.02).abs() < 0.005,
        "the cubic spline's moment {kappa}"
    );
    // The uniform lattice itself reads up to 4e-4 ρ0 g H at rest (f32 positions and sums, below),
    // and the EOS's curvature adds 3 (κ − 1) of the compression (< 1e-3 of the slope): the
    // bounds are 2e-3, five times that floor.
    assert!(
        (slope - kappa).abs() < 0.002,
        "slope {slope} ρ0 g at t = 0, κ = {kappa}"
    );
    assert!(worst < 0.002, "an interior particle {worst} ρ0 g H off");

    let largest = uniform
        .iter()
        .filter(|u| interior(u.1))
        .map(|u| u.2.abs() / (rho0 * g * height))
        .fold(0.0, f64::max);
    eprintln!("`Rest` at t = 0: largest interior pressure {largest:.2e} ρ0 g H");
    assert!(largest < 0.002, "`Rest` starts at ρ0: {largest} ρ0 g H");
    let positions = |start: &[(u32, glam::Vec3, f64)]| -> Vec<[f32; 3]> {
        start.iter().map(|e| e.1.to_array()).collect()
    };
    assert_ne!(
        positions(&hydrostatic),
        positions(&uniform),
        "the hydrostatic start moves the layers"
    );
    for method in [Method::Pcisph, Method::Dfsph, Method::Pbf] {
        assert_eq!(
            positions(&start(&tank, Some(method)).0),
            positions(&uniform),
            "{method:?} starts at ρ0"
        );
    }
}
