//! Where are the fastest particles? Runs a scene for a number of steps and prints the five
//! fastest particles' positions and speeds (a debugging aid for boundary handling).
//! Usage: `cargo run --release --example fastest_particles -- SCENE.ron METHOD STEPS [DT]`
use sph::solver::{Method, Simulation};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "scenes/validation/hydrostatic_tank.ron".into());
    let mut setup = match sph::scenes::load(&path).and_then(|s| s.build(&Default::default())) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    if let Some(m) = args.get(2).and_then(|m| Method::from_name(m)) {
        setup.config.method = m;
    }
    let steps: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1000);
    if let Some(dt) = args.get(4).and_then(|s| s.parse().ok()) {
        setup.config.time_step = dt;
    }
    let mut sim =
        Simulation::new(setup.config, setup.positions, setup.velocities).expect("valid scene");
    for _ in 0..steps {
        if let Err(e) = sim.step() {
            println!("{e}");
            break;
        }
    }
    let p = sim.particles();
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| {
        p.velocities[b]
            .length()
            .total_cmp(&p.velocities[a].length())
    });
    println!("t = {:.3} s, {:?}", sim.time(), sim.last_stats());
    for &i in order.iter().take(8) {
        println!(
            "id {:5} at {:.3} v {:.3} |v| = {:.3} rho {:.1} p {:.1} neighbours {}",
            p.ids[i],
            p.positions[i],
            p.velocities[i],
            p.velocities[i].length(),
            p.densities[i],
            p.pressures[i],
            sim.neighbors().neighbors(i).len()
        );
    }
}
