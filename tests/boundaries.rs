//! Boundaries made of particles (Akinci et al. 2012 style, `walls: Particles`) and static
//! obstacles (`domain.obstacles`): every method holds a resting column between particle walls,
//! water flows around an obstacle without entering it and without gaining energy, and the
//! obstacle is felt through pressure, not only through the projection.

mod common;

use common::*;
use glam::Vec3;
use sph::scenes::Overrides;
use sph::solver::{Method, Obstacle, Simulation, WallModel};

const TANK: &str = "validation/hydrostatic_tank";

#[test]
fn particle_walls_hold_a_resting_column_for_every_method() {
    // The bounds of tests/methods.rs (density-map walls), with the measured values here.
    // DFSPH at the tank's step (2 ms) with its default warm start, and at twice that with the
    // warm start bounded (`warm_start_bound: 4`): unbounded at 4 ms the column moves at 0.27
    // m/s, over this bound (SPlisHSPlasH's form; the bound costs iterations on dam breaks).
    let rest_speed = 0.1 * (9.81f32 * 0.6).sqrt();
    for (method, dt, bound, speed_bound, density_bound) in [
        (Method::Wcsph, 0.0005, None, rest_speed, 0.01),
        (Method::Pcisph, 0.002, None, rest_speed, 0.0011),
        (Method::Dfsph, 0.002, None, rest_speed, 0.0011),
        (Method::Dfsph, 0.004, Some(4.0), rest_speed, 0.0011),
        (Method::Pbf, 0.004, None, rest_speed, 0.005),
    ] {
        let mut setup = setup_with(TANK, method);
        setup.config.wall_model = WallModel::Particles;
        setup.config.time_step = dt;
        setup.config.solver.warm_start_bound = bound;
        let mut sim = simulation(setup);
        let steps = (2.0 / dt as f64).round() as usize;
        let stats = run(&mut sim, steps).unwrap_or_else(|e| panic!("{method:?}: {e}"));
        let last = stats.last().unwrap();
        let mean_error =
            stats.iter().map(|s| s.density_error_mean).sum::<f32>() / stats.len() as f32;
        eprintln!(
            "{method:?} dt = {dt}, warm start bound {bound:?}: max speed {:.3} m/s, mean density error {:.3} %",
            last.max_speed,
            mean_error * 100.0
        );
        assert!(
            last.max_speed < speed_bound,
            "{method:?}: still moving at {} m/s",
            last.max_speed
        );
        assert!(mean_error < density_bound, "{method:?}: {mean_error}");
    }
}

/// The obstacle dam break at `spacing`, stepped for `seconds`; returns the simulation, the
/// smallest distance any particle came to the obstacle (checked every step) and the largest
/// growth of total energy over its start.
fn obstacle_run(method: Method, spacing: f32, dt: f32, seconds: f64) -> (Simulation, f32, f64) {
    let mut setup = scene("dam_break_obstacle")
        .build(&Overrides {
            spacing: Some(spacing),
            method: Some(method),
        })
        .expect("bundled scene");
    setup.config.time_step = dt;
    let obstacle = setup.config.container.as_ref().unwrap().obstacles[0];
    let mut sim = simulation(setup);
    let (mut closest, mut gain, mut start) = (f32::INFINITY, f64::MIN, None);
    for _ in 0..(seconds / dt as f64).round() as usize {
        let s = sim.step().unwrap_or_else(|e| panic!("{method:?}: {e}"));
        let energy = s.kinetic_energy + s.potential_energy;
        gain = gain.max(energy - *start.get_or_insert(energy));
        for p in &sim.particles().positions {
            closest = closest.min(obstacle.distance(*p));
            assert!(!obstacle.contains(*p), "{method:?}: particle inside at {p}");
        }
    }
    (sim, closest, gain)
}

#[test]
fn water_flows_around_an_obstacle_without_entering_it_or_gaining_energy() {
    // Coarse (spacing 0.1, 1000 particles) to fit CI; the front reaches the obstacle
    // (x = 2 m) at about t = 0.35 s and passes it by 0.8 s.
    for (method, dt) in [
        (Method::Wcsph, 0.0005),
        (Method::Pcisph, 0.002),
        (Method::Dfsph, 0.002),
        (Method::Pbf, 0.004),
    ] {
        let (sim, closest, gain) = obstacle_run(method, 0.1, dt, 0.8);
        let beyond = sim
            .particles()
            .positions
            .iter()
            .filter(|p| p.x > 2.4)
            .count();
        eprintln!("{method:?}: closest {closest:.4} m, energy gain {gain:.2} J, {beyond} beyond");
        assert!(beyond > 50, "{method:?}: the water passed the obstacle");
        // Gravity, walls and viscosity only take energy: a gain is the solver's error. E0 is
        // about 4.9 kJ; the bound is issue 14's 0.5 % of it. WCSPH now starts at the
        // hydrostatic profile, whose elastic energy ρ g² H³ A / (6 c²) ≈ 12 J (not counted in
        // KE + PE) the collapse releases into the flow: measured 6.2 J for WCSPH (0 from a
        // uniform start before), 0 and about 2 J for PCISPH and DFSPH. PBF gained 1.1 kJ here
        // with its artificial pressure on; off (the default now), it gains nothing measurable.
        assert!(gain < 0.005 * 4.9e3, "{method:?}: energy grew by {gain} J");
    }
}

#[test]
fn the_obstacle_is_felt_upstream_as_pressure() {
    // The boundary particles give the fluid next to the obstacle the density of a full
    // neighbourhood, so the flow that runs into it stagnates under pressure. Measured: the
    // fluid's mean pressure in the layer in front of the upstream face (x in [1.9, 2.0]) at
    // t = 0.6 s, against the same layer of the same dam break without the obstacle (3.9 kPa
    // over 10 particles vs 0 Pa over 4).
    let upstream_pressure = |sim: &Simulation| {
        let p = sim.particles();
        let (sum, count) = p
            .positions
            .iter()
            .zip(&p.pressures)
            .filter(|(x, _)| (1.9..2.0).contains(&x.x) && x.y < 0.6 && (0.55..0.95).contains(&x.z))
            .fold((0.0f64, 0usize), |(s, c), (_, &pr)| (s + pr as f64, c + 1));
        (sum / count.max(1) as f64, count)
    };
    let (with_particles, _, _) = obstacle_run(Method::Wcsph, 0.1, 0.0005, 0.6);
    let (pressure, count) = upstream_pressure(&with_particles);
    let mut setup = scene("dam_break_obstacle")
        .build(&Overrides {
            spacing: Some(0.1),
            method: Some(Method::Wcsph),
        })
        .unwrap();
    setup.config.time_step = 0.0005;
    setup.config.container.as_mut().unwrap().obstacles.clear();
    let mut free = simulation(setup);
    run(&mut free, 1200).unwrap();
    let (free_pressure, free_count) = upstream_pressure(&free);
    eprintln!(
        "upstream of the obstacle: {pressure:.0} Pa over {count} particles; without it {free_pressure:.0} Pa over {free_count}"
    );
    assert!(count > 5, "fluid reached the obstacle");
    assert!(
        pressure > 2.0 * free_pressure.max(100.0),
        "the obstacle's pressure is felt: {pressure} vs {free_pressure}"
    );
}

#[test]
fn a_particle_starting_inside_an_obstacle_is_rejected() {
    let mut setup = setup(TANK);
    setup
        .config
        .container
        .as_mut()
        .unwrap()
        .obstacles
        .push(Obstacle {
            min: Vec3::new(0.1, 0.1, 0.1),
            max: Vec3::new(0.2, 0.2, 0.2),
        });
    let Err(error) = Simulation::new(setup.config, setup.positions, setup.velocities) else {
        panic!("particles inside the obstacle must be rejected");
    };
    assert!(error.to_string().contains("inside obstacle 0"), "{error}");
}
