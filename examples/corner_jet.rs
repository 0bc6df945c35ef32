//! The fastest particles of a dam break over time: where they are and how many exceed a speed.
//! Usage: `cargo run --release --example corner_jet -- [SCENE] [DURATION_S] [THRESHOLD_M_S]`
//! (env `METHOD`, `SPACING` as the scene overrides). Issue 14, item 6: the corner jet.
mod common;

use sph::solver::Simulation;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("dam_break", String::as_str);
    let duration: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.6);
    let threshold: f32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(6.9);
    let setup = common::setup_from_env(name);
    let mut sim =
        Simulation::new(setup.config, setup.positions, setup.velocities).expect("valid scene");
    let every_s = 0.01;
    let mut next = every_s;
    let (mut peak, mut peak_at, mut most_over) = (0.0f32, 0.0f64, 0usize);
    println!(
        "{:>6} {:>7} {:>5} {:>24} {:>24}",
        "t", "v_max", "over", "x_fastest", "v_fastest"
    );
    while sim.time() < duration - 1e-9 {
        if let Err(e) = sim.step() {
            println!("{e}");
            std::process::exit(3);
        }
        if sim.time() + 1e-9 < next {
            continue;
        }
        next += every_s;
        let p = sim.particles();
        let speeds: Vec<f32> = p.velocities.iter().map(|v| v.length()).collect();
        let (i, &v) = speeds
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .expect("particles");
        let over = speeds.iter().filter(|&&s| s > threshold).count();
        if v > peak {
            (peak, peak_at) = (v, sim.time());
        }
        most_over = most_over.max(over);
        let (x, u) = (p.positions[i], p.velocities[i]);
        println!(
            "{:>6.3} {v:>7.3} {over:>5} ({:>6.3},{:>6.3},{:>6.3}) ({:>6.2},{:>6.2},{:>6.2})",
            sim.time(),
            x.x,
            x.y,
            x.z,
            u.x,
            u.y,
            u.z
        );
    }
    println!(
        "peak {peak:.3} m/s at t = {peak_at:.3} s; at most {most_over} particles over {threshold} m/s in a sample"
    );
}
