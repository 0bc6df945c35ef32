//! The resting-tank table of docs/validation.md: every method and wall model at one spacing,
//! the interior pressure slope against ρ0 g, the floor force against the weight, the rest speed.
//!
//! Run with `cargo run --release --example hydrostatic -- [SPACING] [DURATION] [WINDOW] [METHODS]
//! [WALLS] [WALL_PRESSURE]` (defaults 0.04 m, 1.0 s, 0.3 s, `wcsph,pcisph,dfsph,pbf`,
//! `DensityMap,Particles`, the scene's wall pressure; `Akinci` or `Extrapolated[:FILTER_S]`);
//! one markdown row per run. `PCISPH_WARM_START=0.5` sets PCISPH's warm start, `TOLERANCE=0.0001`
//! the iterative solvers' density tolerance, `PBF_ITERATIONS=16` PBF's constraint iterations,
//! `DT=0.004` the step in s (default: the method's tank step, scaled with the spacing); for
//! DFSPH `DIVERGENCE_TOLERANCE=0.001`, `WARM_START=false`, `WARM_START_BOUND=4`, and
//! `MIN_ITERATIONS=3` for the density solves of PCISPH and DFSPH; `SETTLING=1.0,0.1` a damped
//! start (`time: (settling: (duration: 1.0, time_constant: 0.1))`), `SETTLING=1.0,0.1,before`
//! the same settling before `t = 0` (`before_start: true`); `DFSPH_SIGNED_SWEEP=0` DFSPH's
//! closing signed sweep's ω, `PBF_SIGNED_SWEEP=0` PBF's; `PCISPH_INTERPOLATED_STOP=false` PCISPH's
//! first-passing-check stop; `DFSPH_DIVERGENCE_WARM_START=0.9` the share of the divergence
//! solve's warm start. `RUNS=5` runs each case five
//! times, its step from two units in the last place below the configured one to two above, all
//! at once on one thread each, and adds a row of medians [ranges] (the rest speed is chaotic at
//! the 2 % level: docs/validation.md, "Item 1 at a glance").

mod common;
#[path = "../tests/common/hydrostatic.rs"]
mod hydrostatic;

use common::from_env;

use sph::solver::{Method, WallModel, WallPressure};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let spacing: f32 = args
        .first()
        .map_or(0.04, |s| s.parse().expect("spacing in m"));
    let duration: f64 = args
        .get(1)
        .map_or(1.0, |s| s.parse().expect("duration in s"));
    let window: f64 = args.get(2).map_or(0.3, |s| s.parse().expect("window in s"));
    let methods: Vec<Method> = args.get(3).map_or(Method::ALL.to_vec(), |s| {
        s.split(',')
            .map(|m| Method::from_name(m).expect("wcsph|pcisph|dfsph|pbf"))
            .collect()
    });
    let walls: Vec<WallModel> =
        args.get(4)
            .map_or(vec![WallModel::DensityMap, WallModel::Particles], |s| {
                s.split(',')
                    .map(|w| match w {
                        "DensityMap" => WallModel::DensityMap,
                        "Particles" => WallModel::Particles,
                        other => panic!("unknown wall model {other}"),
                    })
                    .collect()
            });
    let wall_pressure = match args.get(5).map(String::as_str) {
        None => None,
        Some("Akinci") => Some(WallPressure::Akinci),
        Some(other) if other.starts_with("Extrapolated") => Some(WallPressure::Extrapolated {
            filter_time: other
                .strip_prefix("Extrapolated:")
                .map_or(0.2, |t| t.parse().expect("filter time in s")),
        }),
        Some(other) => panic!("unknown wall pressure {other}"),
    };
    // Scene settings from the environment: `solver: (pcisph_warm_start, tolerance,
    // pbf_iterations)` and `time: (dt)`.
    let pcisph_warm_start: Option<f32> = from_env("PCISPH_WARM_START", "a share in [0, 1)");
    let tolerance: Option<f32> = from_env("TOLERANCE", "a relative compression, e.g. 0.0001");
    let pbf_iterations: Option<u32> = from_env("PBF_ITERATIONS", "a count, e.g. 16");
    let dt: Option<f32> = from_env("DT", "a step in s, e.g. 0.004");
    let divergence_tolerance: Option<f32> = from_env(
        "DIVERGENCE_TOLERANCE",
        "a relative change per step, e.g. 0.001",
    );
    let warm_start: Option<bool> = from_env("WARM_START", "true or false");
    let min_iterations: Option<u32> = from_env("MIN_ITERATIONS", "a count, e.g. 2");
    let warm_start_bound: Option<f32> = from_env("WARM_START_BOUND", "a count, e.g. 4");
    let signed_sweep: Option<f32> = from_env("DFSPH_SIGNED_SWEEP", "a relaxation in [0, 1]");
    let pbf_sweep: Option<f32> = from_env("PBF_SIGNED_SWEEP", "a relaxation in [0, 1]");
    let interpolated_stop: Option<bool> = from_env("PCISPH_INTERPOLATED_STOP", "true or false");
    let divergence_warm_start: Option<f32> =
        from_env("DFSPH_DIVERGENCE_WARM_START", "a share in [0, 1]");
    let settling: Option<sph::solver::Settling> = std::env::var("SETTLING").ok().map(|s| {
        let mut fields = s.split(',');
        let mut next = || {
            fields
                .next()
                .expect("SETTLING=DURATION,TIME_CONSTANT[,before] in s, e.g. 1.0,0.1,before")
        };
        let duration = next().parse().expect("SETTLING's duration in s");
        let time_constant = next().parse().expect("SETTLING's time constant in s");
        sph::solver::Settling {
            duration,
            time_constant,
            before_start: fields.next() == Some("before"),
        }
    });
    println!(
        "| spacing | particles | method | walls | dt (ms) | slope / ρ0g mean [min–max] | floor force / weight (Newton's residual) | max speed / √(gH) | settled after (s) | compression | iterations/step | lowest / s | status |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let runs: usize = from_env("RUNS", "an odd count, e.g. 5").unwrap_or(1);
    assert!(
        runs % 2 == 1,
        "RUNS must be odd (the median is one of the runs)"
    );
    let configure = |config: &mut sph::solver::SolverConfig| {
        if let Some(share) = pcisph_warm_start {
            config.solver.pcisph_warm_start = share;
        }
        if let Some(tolerance) = tolerance {
            config.solver.tolerance = tolerance;
        }
        if let Some(dt) = dt {
            config.time_step = dt;
        }
        if let Some(tolerance) = divergence_tolerance {
            config.solver.divergence_tolerance = tolerance;
        }
        if let Some(on) = warm_start {
            config.solver.warm_start = on;
        }
        if let Some(count) = min_iterations {
            config.solver.min_iterations = count;
        }
        if warm_start_bound.is_some() {
            config.solver.warm_start_bound = warm_start_bound;
        }
        if let Some(count) = pbf_iterations {
            config.solver.pbf_iterations = count;
        }
        if let Some(omega) = signed_sweep {
            config.solver.dfsph_signed_sweep = omega;
        }
        if let Some(omega) = pbf_sweep {
            config.solver.pbf_signed_sweep = omega;
        }
        if let Some(on) = interpolated_stop {
            config.solver.pcisph_interpolated_stop = on;
        }
        if let Some(share) = divergence_warm_start {
            config.solver.dfsph_divergence_warm_start = share;
        }
        if settling.is_some() {
            config.settling = settling;
        }
    };
    for &method in &methods {
        for &wall in &walls {
            let start = std::time::Instant::now();
            // With RUNS > 1, the step runs from (RUNS − 1)/2 units in the last place below the
            // configured one to as many above: the same physics, but the resting tank is
            // chaotic at the level of its fastest particle, so its rest speed is a distribution
            // (docs/validation.md, "Item 1 at a glance"). The runs go at once, one thread each.
            let half = (runs / 2) as i32;
            let jobs: Vec<hydrostatic::Job<'_, hydrostatic::Measurement>> = (-half..=half)
                .map(|ulps| -> hydrostatic::Job<'_, hydrostatic::Measurement> {
                    let configure = &configure;
                    Box::new(move || {
                        hydrostatic::measure_configured(
                            method,
                            wall,
                            wall_pressure,
                            spacing,
                            duration,
                            window,
                            |config| {
                                configure(config);
                                hydrostatic::offset_step(config, ulps);
                            },
                        )
                    })
                })
                .collect();
            let measured: Vec<hydrostatic::Measurement> = if runs == 1 {
                jobs.into_iter().map(|job| job()).collect()
            } else {
                hydrostatic::on_own_threads(jobs)
            };
            for m in &measured {
                let (lo, hi) = m.slope_range();
                let dt_ms = if runs == 1 {
                    format!("{:.3}", m.dt * 1e3)
                } else {
                    format!("{:?}", m.dt * 1e3)
                };
                println!(
                    "| {spacing} | {} | {} | {wall:?} | {dt_ms} | {:.3} [{lo:.3}–{hi:.3}] | {:.4} ({:+.4}; every step {:.4}) | {:.4} | {} | {:.3} % | {:.1} | {:.2} | {} ({:.0} s) |",
                    m.particles,
                    method.name(),
                    m.mean_slope(),
                    m.mean_floor_force(),
                    m.newton_residual,
                    m.step_floor_force,
                    m.max_speed as f64 / m.natural_speed,
                    m.settled_after
                        .map_or("never".to_owned(), |t| format!("{t:.2}")),
                    m.density_error * 100.0,
                    m.iterations,
                    m.lowest,
                    m.failure.as_deref().unwrap_or("ok"),
                    start.elapsed().as_secs_f64(),
                );
            }
            if runs > 1 {
                let median = |f: &dyn Fn(&hydrostatic::Measurement) -> f64| {
                    hydrostatic::median_and_range(measured.iter().map(f))
                };
                let (slope, slope_lo, slope_hi) = median(&|m| m.mean_slope());
                let (force, force_lo, force_hi) = median(&|m| m.mean_floor_force());
                let (rest, rest_lo, rest_hi) = median(&|m| m.max_speed as f64 / m.natural_speed);
                let (settled, _, _) = median(&|m| m.settled_after.unwrap_or(f64::INFINITY));
                println!(
                    "| {spacing} | {} | {} | {wall:?} | median of {runs} | {slope:.3} [{slope_lo:.3}–{slope_hi:.3}] | {force:.4} [{force_lo:.4}–{force_hi:.4}] | {rest:.4} [{rest_lo:.4}–{rest_hi:.4}] | {} | – | – | – | {} of {runs} miss the rest bound |",
                    measured[0].particles,
                    method.name(),
                    if settled.is_finite() {
                        format!("{settled:.2}")
                    } else {
                        "never".to_owned()
                    },
                    measured
                        .iter()
                        .filter(|m| m.max_speed as f64 >= 0.02 * m.natural_speed
                            || m.settled_after.is_none_or(|t| t > duration - 0.3))
                        .count(),
                );
            }
        }
    }
}
