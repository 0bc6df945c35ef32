//! Prints kinetic + potential energy of a bundled scene over time, for one integrator and step.
//! Usage: `cargo run --release --example energy_trace -- SCENE [forward_euler|symplectic_euler|leap_frog] [dt]`
use sph::solver::{Integrator, Simulation};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("paper/case1_block", String::as_str);
    let path = format!("{}/scenes/{name}.ron", env!("CARGO_MANIFEST_DIR"));
    let setup = sph::scenes::load(&path).and_then(|s| s.build(&Default::default()));
    let mut setup = match setup {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    if let Some(i) = args.get(2) {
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
    let e0 = sim.last_stats().kinetic_energy + sim.last_stats().potential_energy;
    println!(
        "{:>8} {:>12} {:>12} {:>12} {:>9}",
        "t", "kinetic", "potential", "total-E0", "v_max"
    );
    let every = ((0.25 / dt as f64).round() as u64).max(1);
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
            Ok(_) => {}
            Err(e) => {
                println!("{e}");
                return;
            }
        }
    }
}
