//! How a resting tank moves: runs `scenes/validation/hydrostatic_tank.ron` with one method and
//! step, printing every `EVERY` seconds the rms and max speed (and where the fastest particle
//! is), then the velocity autocorrelation over the last 0.3 s at lags of 1–50 steps: near 1 a
//! slow motion that viscosity must damp, near 0 at two steps the solver's step-to-step noise.
//! Usage: `cargo run --release --example rest_motion -- METHOD DT DURATION`, with the optional
//! environment settings `EVERY` (s), `XSPH` (PBF's c) and `PBF_ITERATIONS` (PBF's count).
mod common;

use common::from_env;
use glam::Vec3;
use sph::solver::{Method, Simulation};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let method = args
        .get(1)
        .and_then(|m| Method::from_name(m))
        .expect("METHOD: wcsph, pcisph, dfsph or pbf");
    let dt: f32 = parse(args.get(2), "DT, a step in s");
    let duration: f32 = parse(args.get(3), "DURATION, in s");
    let every: f32 = from_env("EVERY", "a reporting interval in s").unwrap_or(0.25);
    let mut setup = sph::scenes::load("scenes/validation/hydrostatic_tank.ron")
        .and_then(|s| s.build(&Default::default()))
        .unwrap_or_else(|e| panic!("{e}"));
    setup.config.method = method;
    setup.config.time_step = dt;
    if let Some(c) = from_env("XSPH", "a coefficient") {
        setup.config.solver.xsph_viscosity = c;
    }
    if let Some(count) = from_env("PBF_ITERATIONS", "a count") {
        setup.config.solver.pbf_iterations = count;
    }
    let mut sim = Simulation::new(setup.config, setup.positions, setup.velocities)
        .unwrap_or_else(|e| panic!("{e}"));
    let steps = (duration / dt).round() as usize;
    let kept = ((0.3 / dt) as usize).min(steps);
    let report_every = ((every / dt) as usize).max(1);
    // Velocities by particle id over the last `kept` steps.
    let mut history: Vec<Vec<Vec3>> = Vec::with_capacity(kept);
    for step in 0..steps {
        if let Err(e) = sim.step() {
            println!("{e}");
            return;
        }
        let p = sim.particles();
        if step + kept >= steps {
            let mut by_id = vec![Vec3::ZERO; p.len()];
            for (id, v) in p.ids.iter().zip(&p.velocities) {
                by_id[*id as usize] = *v;
            }
            history.push(by_id);
        }
        if step.is_multiple_of(report_every) {
            let mean_square =
                p.velocities.iter().map(|v| v.length_squared()).sum::<f32>() / p.len() as f32;
            let fastest = (0..p.len())
                .max_by(|&a, &b| {
                    p.velocities[a]
                        .length()
                        .total_cmp(&p.velocities[b].length())
                })
                .unwrap_or(0);
            println!(
                "t {:.3} s: rms {:.4} m/s, max {:.4} m/s at {:.3} moving {:.3}",
                sim.time(),
                mean_square.sqrt(),
                p.velocities[fastest].length(),
                p.positions[fastest],
                p.velocities[fastest]
            );
        }
    }
    for lag in [1usize, 2, 3, 5, 10, 25, 50] {
        if lag >= history.len() {
            break;
        }
        let (mut product, mut square) = (0.0f64, 0.0f64);
        for t in 0..history.len() - lag {
            for (now, later) in history[t].iter().zip(&history[t + lag]) {
                product += now.dot(*later) as f64;
                square += now.length_squared() as f64;
            }
        }
        println!(
            "lag {lag} steps ({:.3} s): velocity autocorrelation {:.3}",
            lag as f32 * dt,
            product / square
        );
    }
}

fn parse<T: std::str::FromStr>(value: Option<&String>, what: &str) -> T {
    value
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("expected {what}, got {value:?}"))
}
