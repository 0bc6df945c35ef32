//! The seed paper's case 1 driven through the library alone: a 10×10×10 block of its fluid
//! dropped in a box. Usage: `paper_block [forward_euler|symplectic_euler|leap_frog] [dt] [spacing] [clamp]`.
use glam::Vec3;
use sph_solver::{BoxContainer, Integrator, Simulation, SolverConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut config = SolverConfig::paper();
    config.integrator = match args.get(1).map(String::as_str) {
        Some("symplectic_euler") => Integrator::SymplecticEuler,
        Some("leap_frog") => Integrator::LeapFrog,
        _ => Integrator::ForwardEuler,
    };
    config.time_step = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.008);
    let spacing: f32 = args
        .get(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or((config.particle_mass / config.rest_density).cbrt());
    config.clamp_negative_pressure = args.get(4).is_some_and(|s| s == "clamp");
    config.container = Some(BoxContainer {
        restitution: 0.5,
        ..BoxContainer::new(Vec3::ZERO, Vec3::new(4.0, 6.0, 4.0))
    });
    let mut positions = Vec::new();
    for k in 0..10 {
        for j in 0..10 {
            for i in 0..10 {
                positions.push(
                    Vec3::new(0.7, 2.5, 0.7)
                        + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * spacing,
                );
            }
        }
    }
    let n = positions.len();
    let mut sim = Simulation::new(config, positions, vec![Vec3::ZERO; n]).expect("valid setup");
    println!("initial: {:?}", sim.last_stats());
    let steps = (4.0 / sim.config().time_step) as usize;
    for step in 0..steps {
        match sim.step() {
            Ok(s) if step % (steps / 10).max(1) == 0 => println!(
                "t={:.3} vmax={:.3} rho_err_mean={:.4} max={:.4} ke={:.3} nbrs={:.1}",
                s.time,
                s.max_speed,
                s.density_error_mean,
                s.density_error_max,
                s.kinetic_energy,
                s.mean_neighbors
            ),
            Ok(_) => {}
            Err(e) => {
                println!("{e}");
                return;
            }
        }
    }
    println!("final: {:?}", sim.last_stats());
}
