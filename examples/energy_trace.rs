//! Prints kinetic + potential energy of a bundled scene over time, for one integrator and step.
//! Usage: `cargo run --release --example energy_trace -- SCENE [forward_euler|symplectic_euler|leap_frog] [dt]`
//! Environment: `SPACING`, `METHOD`, `DURATION`, `EVERY_S` (print interval), `WALL_PRESSURE`
//! (`akinci`, or the extrapolated wall pressure's filter time in seconds, e.g. `0.2`).
mod common;

use sph::solver::{Integrator, Simulation};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("paper/case1_block", String::as_str);
    let mut setup = common::setup_from_env(name);
    setup.config.energy_growth_limit = None;
    if let Some(d) = std::env::var("DURATION").ok().and_then(|v| v.parse().ok()) {
        setup.duration = d;
    }
    if let Some(wall_pressure) = common::wall_pressure_from_env() {
        setup.config.wall_pressure = wall_pressure;
    }
    if let Some(i) = args.get(2).filter(|i| i.as_str() != "-") {
        setup.config.integrator = match i.as_str() {
            "symplectic_euler" => Integrator::SymplecticEuler,
            "leap_frog" => Integrator::LeapFrog,
            _ => Integrator::ForwardEuler,
        };
    }
    if let Some(dt) = args.get(3).and_then(|s| s.parse().ok()) {
        setup.config.time_step = dt;
    }
    let dt = setup.config.time_step;
    let mut sim =
        Simulation::new(setup.config, setup.positions, setup.velocities).expect("valid scene");
    // A WCSPH tank settles before its start by default; the energy reference is the state
    // after it (where the run's clock starts), as the solver's own energy check takes it.
    if let Some(settled) = sim.settle_before_start().expect("the settling holds") {
        println!("settled before the start in {} steps", settled.steps);
    }
    let e0 = sim.last_stats().kinetic_energy + sim.last_stats().potential_energy;
    println!(
        "{:>8} {:>12} {:>12} {:>12} {:>9}",
        "t", "kinetic", "potential", "total-E0", "v_max"
    );
    let every_s: f64 = std::env::var("EVERY_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.05);
    let every = ((every_s / dt as f64).round() as u64).max(1);
    let mut peak = 0.0f64;
    while sim.time() < setup.duration - 1e-9 {
        match sim.step() {
            Ok(s) if s.step % every == 0 => println!(
                "{:>8.3} {:>12.2} {:>12.2} {:>12.2} {:>9.3}",
                s.time,
                s.kinetic_energy,
                s.potential_energy,
                s.kinetic_energy + s.potential_energy - e0,
                s.max_speed
            ),
            Ok(s) => peak = peak.max(s.kinetic_energy + s.potential_energy - e0),
            Err(e) => {
                println!("{e}");
                return;
            }
        }
    }
    println!(
        "E0 {e0:.3}, peak gain {peak:.4} ({:.3} %)",
        100.0 * peak / e0
    );
}
