//! Where the fastest particles of the resting tank are: over the last 0.3 s, every step, the
//! fastest particle's depth below the top particle (a histogram in spacings, the last bin 11 or
//! more), every 100th step its speed, place, pressure and density, and the fastest particle
//! of any step of the window (speed, place, id). For docs/validation.md,
//! "DFSPH's rest motion and the step".
//! Usage: `METHOD=dfsph DT=0.002 cargo run --release --example fastest_at_rest`; without `DT` it
//! runs at the scene's step, WCSPH's 0.2 ms (the tests give the other methods larger steps:
//! `tank_time_step` in tests/common/hydrostatic.rs). Also `SPACING`, `DURATION` (default 4 s),
//! `WALL_PRESSURE` (`akinci`, or the extrapolated wall pressure's filter time in s),
//! `PARTICLES` (set: particle walls).
mod common;
use sph::solver::Simulation;
fn main() {
    let mut setup = common::setup_from_env("validation/hydrostatic_tank");
    if let Some(dt) = common::from_env::<f32>("DT", "s") {
        setup.config.time_step = dt;
    }
    if let Some(wall_pressure) = common::wall_pressure_from_env() {
        setup.config.wall_pressure = wall_pressure;
    }
    if std::env::var("PARTICLES").is_ok() {
        setup.config.wall_model = sph::solver::WallModel::Particles;
    }
    let dt = setup.config.time_step as f64;
    let spacing = setup.spacing;
    let g = setup.config.gravity.length();
    let duration: f64 = common::from_env("DURATION", "s").unwrap_or(4.0);
    let mut sim = Simulation::new(setup.config, setup.positions, setup.velocities)
        .expect("the bundled tank is valid");
    let h_col = 0.6f32; // the bundled column's height
    let ns = (g * h_col).sqrt();
    let steps = (duration / dt).round() as u64;
    let mut hist = vec![0u64; 12];
    // The fastest particle of any step of the window (a kick between the 100-step samples).
    let mut peak: Option<(f64, f32, glam::Vec3, f32, f32, u32)> = None;
    for step in 1..=steps {
        let s = sim.step().expect("the tank runs");
        if s.time > duration - 0.3 {
            let p = sim.particles();
            let (mut best, mut bi) = (0.0f32, 0usize);
            let mut above = 0;
            for (i, v) in p.velocities.iter().enumerate() {
                let sp = v.length();
                if sp > best {
                    best = sp;
                    bi = i;
                }
                if sp > 0.02 * ns {
                    above += 1;
                }
            }
            let x = p.positions[bi];
            let ymax = p.positions.iter().map(|x| x.y).fold(f32::MIN, f32::max);
            if peak.is_none_or(|(_, fastest, ..)| best > fastest) {
                peak = Some((s.time, best, x, ymax, p.pressures[bi], p.ids[bi]));
            }
            let band = (((ymax - x.y) / spacing) as usize).min(11);
            hist[band] += 1;
            if step % 100 == 0 {
                println!(
                    "t {:.3} stats {:.4} max {:.4} √gH at y {:.3} (surface {:.3}) x {:.3} z {:.3}, {} particles above 2 %, p {:.1} rho {:.2}",
                    s.time,
                    s.max_speed / ns,
                    best / ns,
                    x.y,
                    ymax,
                    x.x,
                    x.z,
                    above,
                    p.pressures[bi],
                    p.densities[bi]
                );
            }
        }
    }
    println!("fastest particle's depth below the top particle, in spacings: {hist:?}");
    if let Some((t, speed, x, ymax, pressure, id)) = peak {
        println!(
            "fastest of the window: t {t:.4} s, {:.4} √gH, particle {id} at ({:.3}, {:.3}, {:.3}), {:.1} spacings below the top particle, p {pressure:.1} Pa",
            speed / ns,
            x.x,
            x.y,
            x.z,
            (ymax - x.y) / spacing
        );
    }
}
