//! The resting-tank measurement shared by `tests/hydrostatic.rs` and `examples/hydrostatic.rs`:
//! the column of `scenes/validation/hydrostatic_tank.ron`, run with a method, a wall model and a
//! spacing, sampled every 10 ms, and read against ρ0 g (H − y).
#![allow(dead_code)] // each includer reads its own subset

use sph::scenes::Overrides;
use sph::scenes::format::{WallPressureName, WallsName};
use sph::solver::diagnostics::{
    column_height, hydrostatic_fit, pressure_force_densities, wall_pressure_force,
};
use sph::solver::{Method, Simulation, WallBoundary, WallModel, WallPressure};
use std::path::PathBuf;

/// What one resting-tank run measured.
#[derive(Clone, Debug)]
pub struct Measurement {
    pub particles: usize,
    pub dt: f32,
    /// Interior pressure slope / (ρ0 g), per sample of the averaging window.
    pub slopes: Vec<f64>,
    /// Vertical force of the fluid on the solids / the fluid's weight, per sample of the window.
    pub floor_forces: Vec<f64>,
    /// Highest particle speed over the window (m/s).
    pub max_speed: f32,
    /// The speed a sloshing column would have, √(g H) (m/s).
    pub natural_speed: f64,
    /// Time after which every sample's highest speed stayed below 2 % of √(g H) (s).
    pub settled_after: Option<f64>,
    /// Mean relative compression over the window.
    pub density_error: f32,
    /// Mean solver iterations per step over the window.
    pub iterations: f64,
    /// The lowest particle's height above the floor at the end, over the spacing (0.5 on the
    /// rest lattice).
    pub lowest: f64,
    /// Newton's second law on the read wall force, over the window: the mean of the vertical
    /// wall force read after every step, over the weight, minus one, minus the change of the
    /// fluid's vertical momentum over the weight × the window. Zero (to the step's offset at
    /// the window's ends) when the force read is the force the method applied, at rest or not;
    /// a wall term the method applies in another form than the reading shows here.
    pub newton_residual: f64,
    /// The vertical wall force read after every step of the window, averaged, over the weight
    /// (what a load cell would read; `floor_forces` samples the same force at the frames).
    pub step_floor_force: f64,
    /// The run's blow-up, if any.
    pub failure: Option<String>,
}

impl Measurement {
    pub fn mean_slope(&self) -> f64 {
        mean(&self.slopes)
    }

    pub fn mean_floor_force(&self) -> f64 {
        mean(&self.floor_forces)
    }

    pub fn slope_range(&self) -> (f64, f64) {
        let lo = self.slopes.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = self
            .slopes
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    }
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

/// The step each method takes on the bundled tank (spacing 0.04 m), scaled with the spacing.
pub fn tank_time_step(method: Method, spacing: f32) -> f32 {
    let at_bundled = match method {
        Method::Wcsph => 0.0002,
        Method::Pcisph | Method::Dfsph => 0.002,
        Method::Pbf => 0.004,
    };
    at_bundled * spacing / 0.04
}

/// Runs the tank for `duration` s and averages over the last `window` s (`wall_pressure`:
/// the scene's own when `None`).
pub fn measure(
    method: Method,
    walls: WallModel,
    wall_pressure: Option<WallPressure>,
    spacing: f32,
    duration: f64,
    window: f64,
) -> Measurement {
    measure_configured(
        method,
        walls,
        wall_pressure,
        spacing,
        duration,
        window,
        |_| {},
    )
}

/// [`measure`] with `configure` applied to the solver configuration last.
pub fn measure_configured(
    method: Method,
    walls: WallModel,
    wall_pressure: Option<WallPressure>,
    spacing: f32,
    duration: f64,
    window: f64,
    configure: impl FnOnce(&mut sph::solver::SolverConfig),
) -> Measurement {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/validation/hydrostatic_tank.ron");
    let mut scene = sph::scenes::load(path).expect("bundled scene parses");
    // The walls as the scene file would say them, so that the scene's own rules (the WCSPH
    // tank's settling before its start: none with the extrapolated wall pressure) apply.
    let domain = scene.scene.domain.as_mut().expect("the tank has walls");
    domain.walls = match walls {
        WallModel::Projection => WallsName::Projection,
        WallModel::DensityMap => WallsName::DensityMap,
        WallModel::Particles => WallsName::Particles,
    };
    if let Some(wall_pressure) = wall_pressure {
        domain.wall_pressure = match wall_pressure {
            WallPressure::Akinci => WallPressureName::Akinci,
            WallPressure::Extrapolated { filter_time } => WallPressureName::Extrapolated {
                filter_s: filter_time,
            },
        };
    }
    let mut setup = scene
        .build(&Overrides {
            spacing: Some(spacing),
            method: Some(method),
        })
        .expect("bundled scene is valid");
    assert_eq!(setup.config.wall_model, walls);
    setup.config.time_step = tank_time_step(method, spacing);
    configure(&mut setup.config);
    let dt = setup.config.time_step;
    let config = setup.config.clone();
    let container = config.container.clone().expect("the tank has walls");
    let boundary = WallBoundary::for_solver(&config).expect("the tank's walls act on the fluid");
    let n = setup.positions.len();
    let floor_area =
        ((container.max.x - container.min.x) * (container.max.z - container.min.z)) as f64;
    let height = column_height(n, config.particle_mass, config.rest_density, floor_area);
    let g = config.gravity.length();
    let weight = n as f64 * config.particle_mass as f64 * g as f64;
    let natural_speed = (g as f64 * height).sqrt();
    let mut sim = Simulation::new(config.clone(), setup.positions, setup.velocities)
        .expect("valid initial state");

    let sample_every = ((0.01 / dt as f64).round() as u64).max(1);
    let steps = (duration / dt as f64).round() as u64;
    let window_start = duration - window;
    let mut m = Measurement {
        particles: n,
        dt,
        slopes: Vec::new(),
        floor_forces: Vec::new(),
        max_speed: 0.0,
        natural_speed,
        settled_after: Some(0.0),
        density_error: 0.0,
        iterations: 0.0,
        lowest: 0.0,
        newton_residual: 0.0,
        step_floor_force: 0.0,
        failure: None,
    };
    let (mut error_sum, mut iteration_sum, mut window_steps) = (0.0f64, 0.0f64, 0u64);
    let momentum = |sim: &Simulation| -> f64 {
        let mass = config.particle_mass as f64;
        sim.particles()
            .velocities
            .iter()
            .map(|v| v.y as f64 * mass)
            .sum()
    };
    let wall_force = |sim: &Simulation| -> f64 {
        let p = sim.particles();
        let densities = pressure_force_densities(config.method, config.rest_density, &p.densities);
        let force = wall_pressure_force(
            &p.positions,
            &p.pressures,
            sim.filtered_wall_pressures(),
            &densities,
            config.particle_mass,
            &boundary,
        );
        -force.y
    };
    // The fluid's vertical momentum before the window's first step, and the window's force sum.
    let (mut momentum_before_window, mut wall_force_sum) = (momentum(&sim), 0.0f64);
    for step in 1..=steps {
        let stats = match sim.step() {
            Ok(stats) => stats,
            Err(e) => {
                m.failure = Some(e.to_string());
                m.settled_after = None;
                return m;
            }
        };
        let in_window = stats.time > window_start + 1e-9;
        // The vertical wall force after every step of the window (N).
        let window_force = in_window.then(|| wall_force(&sim));
        if let Some(force) = window_force {
            wall_force_sum += force;
            m.max_speed = m.max_speed.max(stats.max_speed);
            error_sum += stats.density_error_mean as f64;
            iteration_sum += stats.solver_iterations as f64;
            window_steps += 1;
        } else {
            momentum_before_window = momentum(&sim);
        }
        if step % sample_every == 0 {
            if stats.max_speed as f64 >= 0.02 * natural_speed {
                m.settled_after = None;
            } else if m.settled_after.is_none() {
                m.settled_after = Some(stats.time);
            }
            if let Some(force) = window_force {
                let p = sim.particles();
                if let Some(fit) = hydrostatic_fit(
                    &p.positions,
                    &p.pressures,
                    &container,
                    height,
                    config.support_radius,
                    config.rest_density,
                    g,
                ) {
                    m.slopes.push(fit.slope_ratio);
                }
                m.floor_forces.push(force / weight);
            }
        }
    }
    let floor = container.min.y;
    let lowest = sim
        .particles()
        .positions
        .iter()
        .map(|x| x.y - floor)
        .fold(f32::INFINITY, f32::min);
    m.lowest = lowest as f64 / spacing as f64;
    if window_steps > 0 {
        let window_time = window_steps as f64 * dt as f64;
        m.step_floor_force = wall_force_sum / window_steps as f64 / weight;
        m.newton_residual = wall_force_sum / window_steps as f64 / weight
            - 1.0
            - (momentum(&sim) - momentum_before_window) / (weight * window_time);
    }
    m.density_error = (error_sum / window_steps.max(1) as f64) as f32;
    m.iterations = iteration_sum / window_steps.max(1) as f64;
    m
}

/// A run for [`on_own_threads`] (it may borrow what outlives the call).
pub type Job<'a, T> = Box<dyn FnOnce() -> T + Send + 'a>;

/// Runs `jobs` at once, each on one thread of its own, and returns their results in order.
/// Results do not depend on the thread count, and 1500 particles are too few to gain from
/// sharing one pool: the runs of a test that shared the global pool spent a third of their
/// time in the kernel, waking and parking its threads.
pub fn on_own_threads<'a, T: Send>(jobs: Vec<Job<'a, T>>) -> Vec<T> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .into_iter()
            .map(|job| {
                scope.spawn(move || {
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(1)
                        .build()
                        .expect("a one-thread pool")
                        .install(job)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a tank run"))
            .collect()
    })
}

/// Moves `config`'s step by `ulps` units in the last place of its f32: the same physics, a
/// different trajectory (the resting tank is chaotic at the level of its fastest particle).
pub fn offset_step(config: &mut sph::solver::SolverConfig, ulps: i32) {
    let bits = config.time_step.to_bits() as i32 + ulps;
    config.time_step = f32::from_bits(bits as u32);
}

/// The median, the least and the greatest of `values` (an odd count, at least one).
pub fn median_and_range(values: impl IntoIterator<Item = f64>) -> (f64, f64, f64) {
    let mut values: Vec<f64> = values.into_iter().collect();
    values.sort_by(f64::total_cmp);
    (
        values[values.len() / 2],
        values[0],
        values[values.len() - 1],
    )
}
