//! The [`Simulation`]: a fluid, a method, and the loop that steps them.

use crate::domain::{self, Domain};
use crate::methods::{PressureSolver, StepContext, new_solver};
use crate::passes::{EnergySums, FixedSum};
use crate::{
    BlowUp, BlowUpCause, ConfigError, Method, NeighborAlgorithm, Particles, SolverConfig,
    StepStats, TimeStepping, passes,
};
use glam::Vec3;
use rayon::prelude::*;
use sph_kernels::MuellerKernels;
use sph_neighbors::{BruteForce, NeighborLists, NeighborSearch, UniformGrid, morton_order_keyed};
use std::time::{Duration, Instant};

/// Wall time spent in each stage of the step loop, summed over all steps so far.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    /// Z-order reordering of particles.
    pub reorder: Duration,
    /// Neighbour search.
    pub neighbor_search: Duration,
    /// The method's step (densities, pressures, forces, integration).
    pub solver: Duration,
    /// Blow-up checks and statistics.
    pub diagnostics: Duration,
}

/// Particle state in original order (`ids` 0..n), for output.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    /// Simulated time (s).
    pub time: f64,
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Velocities.
    pub velocities: Vec<Vec3>,
    /// Densities.
    pub densities: Vec<f32>,
    /// Pressures.
    pub pressures: Vec<f32>,
    /// The walls' time-filtered pressure per particle
    /// ([`Simulation::filtered_wall_pressures`]), when the scene extrapolates it.
    pub wall_pressures: Option<Vec<f32>>,
}

/// A running SPH simulation that a caller drives step by step.
///
/// Build it from a [`SolverConfig`] and the initial particles, call [`Simulation::step`], and read
/// the state ([`Simulation::particles`], [`Simulation::snapshot`]) and the statistics
/// ([`StepStats`]) between steps. It does no I/O. Parallel passes run on the current rayon pool:
/// wrap calls in `ThreadPool::install` to choose the thread count. Results are bit-identical for
/// the same inputs, on any number of threads, whatever the particles' storage order, and split
/// over any number of processes ([`Simulation::new_part`]): neighbour lists come in the order of
/// an anchored grid's cells and the particles' ids, and sums over particles are exact.
pub struct Simulation {
    // `pub(crate)` for `checkpoint.rs`, which saves and restores a simulation.
    pub(crate) config: SolverConfig,
    pub(crate) kernels: MuellerKernels,
    pub(crate) particles: Particles,
    pub(crate) search: Box<dyn NeighborSearch>,
    pub(crate) neighbors: NeighborLists,
    pub(crate) solver: Box<dyn PressureSolver>,
    pub(crate) steps: u64,
    pub(crate) time: f64,
    pub(crate) speed_limit: f32,
    pub(crate) last: StepStats,
    /// Kinetic + potential energy at the start, potential measured from the energy datum (J);
    /// the reference of the energy-growth check.
    pub(crate) initial_energy: f64,
    /// `M g·x_datum` (J): added to [`StepStats::potential_energy`] (measured from the origin) it
    /// measures the potential from the datum; fixed at the start.
    pub(crate) energy_datum_offset: f64,
    pub(crate) timings: StageTimings,
    pub(crate) order: Vec<u32>,
    /// This process's share of a distributed fluid; `None` in one process.
    pub(crate) domain: Option<Box<dyn Domain>>,
    /// Particles `[0, owned)` are this process's, the rest ghosts (all of them in one process).
    pub(crate) owned: usize,
    /// Particles in the whole fluid (over every process).
    pub(crate) global_count: u64,
    /// A [`crate::Settling`] with `before_start` that has not run yet ([`Simulation::settle_before_start`]).
    pub(crate) settle_pending: bool,
}

/// What [`Simulation::settle_before_start`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SettleReport {
    /// Steps taken before the start (not counted in [`Simulation::steps`]).
    pub steps: u64,
    /// Simulated time they covered (s).
    pub duration: f64,
    /// The fastest particle's speed at the end of the settling, before the velocities are set
    /// to zero (m/s): how far from rest the drag left the fluid.
    pub max_speed: f32,
    /// Wall-clock time it took.
    pub wall: std::time::Duration,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation")
            .field("method", &self.solver.name())
            .field("particles", &self.particles.len())
            .field("steps", &self.steps)
            .field("time", &self.time)
            .finish()
    }
}

fn positive(field: &'static str, value: f32) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::NotPositive {
            field,
            value: value as f64,
        })
    }
}

fn unit_interval(field: &'static str, value: f32) -> Result<(), ConfigError> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field,
            value: value as f64,
            min: 0.0,
            max: 1.0,
        })
    }
}

/// Checks every parameter of `config` the solver depends on.
pub fn validate_config(config: &SolverConfig) -> Result<(), ConfigError> {
    positive("support_radius", config.support_radius)?;
    positive("particle_mass", config.particle_mass)?;
    positive("rest_density", config.rest_density)?;
    positive("time_step", config.time_step)?;
    positive("stiffness", config.eos.stiffness())?;
    if let crate::EquationOfState::Tait { exponent, .. } = config.eos {
        positive("exponent", exponent)?;
    }
    if !(config.viscosity.is_finite() && config.viscosity >= 0.0) {
        return Err(ConfigError::OutOfRange {
            field: "viscosity",
            value: config.viscosity as f64,
            min: 0.0,
            max: f64::INFINITY,
        });
    }
    if !config.gravity.is_finite() {
        return Err(ConfigError::NotFinite {
            field: "gravity",
            value: config.gravity.to_string(),
        });
    }
    if let TimeStepping::Adaptive { cfl, min, max } = config.time_stepping {
        positive("cfl", cfl)?;
        positive("min_dt", min)?;
        positive("max_dt", max)?;
        if min > max {
            return Err(ConfigError::OutOfRange {
                field: "min_dt",
                value: min as f64,
                min: 0.0,
                max: max as f64,
            });
        }
    }
    let s = &config.solver;
    positive("tolerance", s.tolerance)?;
    positive("divergence_tolerance", s.divergence_tolerance)?;
    if s.max_iterations == 0 || s.min_iterations > s.max_iterations {
        return Err(ConfigError::OutOfRange {
            field: "max_iterations",
            value: s.max_iterations as f64,
            min: s.min_iterations.max(1) as f64,
            max: f64::INFINITY,
        });
    }
    for (field, value) in [
        ("pbf_relaxation", s.pbf_relaxation),
        ("pbf_artificial_pressure", s.pbf_artificial_pressure),
        ("xsph_viscosity", s.xsph_viscosity),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(ConfigError::OutOfRange {
                field,
                value: value as f64,
                min: 0.0,
                max: f64::INFINITY,
            });
        }
    }
    unit_interval("dfsph_signed_sweep", s.dfsph_signed_sweep)?;
    unit_interval("pbf_signed_sweep", s.pbf_signed_sweep)?;
    if let Some(limit) = config.speed_limit {
        positive("speed_limit", limit)?;
    }
    if let Some(settling) = config.settling {
        if !(settling.duration.is_finite() && settling.duration >= 0.0) {
            return Err(ConfigError::OutOfRange {
                field: "settling.duration",
                value: settling.duration,
                min: 0.0,
                max: f64::INFINITY,
            });
        }
        positive("settling.time_constant", settling.time_constant)?;
        // τ ≤ Δt would zero every velocity each step: the particles would freeze, not relax.
        if settling.time_constant <= config.time_step {
            return Err(ConfigError::OutOfRange {
                field: "settling.time_constant",
                value: settling.time_constant as f64,
                min: config.time_step as f64,
                max: f64::INFINITY,
            });
        }
    }
    if let Some(c) = &config.container {
        if !(c.min.is_finite() && c.max.is_finite() && c.min.cmplt(c.max).all()) {
            return Err(ConfigError::InvalidContainer {
                min: c.min,
                max: c.max,
            });
        }
        unit_interval("restitution", c.restitution)?;
        unit_interval("friction", c.friction)?;
        for (index, o) in c.obstacles.iter().enumerate() {
            if !(o.min.is_finite() && o.max.is_finite() && o.min.cmplt(o.max).all()) {
                return Err(ConfigError::InvalidObstacle {
                    index,
                    min: o.min,
                    max: o.max,
                });
            }
        }
    }
    Ok(())
}

impl Simulation {
    /// A simulation of the particles at `positions` with `velocities`, at time zero.
    ///
    /// Validates the configuration and the initial state, then computes the initial neighbour
    /// lists and densities so that [`Simulation::last_stats`] describes the starting state.
    pub fn new(
        config: SolverConfig,
        positions: Vec<Vec3>,
        velocities: Vec<Vec3>,
    ) -> Result<Self, ConfigError> {
        let ids = (0..positions.len() as u32).collect();
        Self::build(config, ids, positions, velocities, None)
    }

    /// This process's part of a fluid distributed over the processes of `domain`: the
    /// particles with `ids` (their indices in the whole fluid, every id in `0..n` on exactly one
    /// process), at `positions` with `velocities`. Any split will do: the first step's
    /// [`Domain::migrate`] moves each particle to its owner. Collective: every process calls it
    /// with the same `config`, and every one gets an error when any part is invalid.
    ///
    /// Stepping every part gives, bit for bit, the particles (and [`StepStats`]) that
    /// [`Simulation::new`] over the whole fluid gives, for every method, wall model and
    /// integrator: each method refreshes its ghosts before every pass that reads a field it
    /// computed at neighbours, and its convergence test is over every process's particles.
    pub fn new_part(
        config: SolverConfig,
        ids: Vec<u32>,
        positions: Vec<Vec3>,
        velocities: Vec<Vec3>,
        domain: Box<dyn Domain>,
    ) -> Result<Self, ConfigError> {
        Self::build(config, ids, positions, velocities, Some(domain))
    }

    fn build(
        config: SolverConfig,
        ids: Vec<u32>,
        positions: Vec<Vec3>,
        velocities: Vec<Vec3>,
        mut domain: Option<Box<dyn Domain>>,
    ) -> Result<Self, ConfigError> {
        domain::agree(
            &mut domain.as_mut().map(|d| &mut **d as &mut dyn Domain),
            validate_particles(&config, &ids, &positions, &velocities),
        )?;
        let global_count: u64 = domain::gather_u64(
            &mut domain.as_mut().map(|d| &mut **d as &mut dyn Domain),
            positions.len() as u64,
        )
        .iter()
        .sum();
        if global_count == 0 {
            return Err(ConfigError::NoParticles);
        }
        let mut extremes = [
            velocities.iter().map(|v| v.length()).fold(0.0f32, f32::max) as f64,
            // The lowest height along gravity, negated (for the energy datum without a container).
            -lowest_height(&config, &positions),
        ];
        domain::max(
            &mut domain.as_mut().map(|d| &mut **d as &mut dyn Domain),
            &mut extremes,
        );
        let [initial_speed, minus_lowest] = extremes;
        let search: Box<dyn NeighborSearch> = match config.neighbor_search {
            NeighborAlgorithm::Grid => Box::new(UniformGrid::new().anchored(grid_anchor(&config))),
            NeighborAlgorithm::AllPairs => Box::new(BruteForce),
        };
        let speed_limit = config
            .speed_limit
            .unwrap_or_else(|| derived_speed_limit(&config, initial_speed as f32));
        let mut particles = Particles::new(positions, velocities);
        particles.ids = ids;
        let mut simulation = Self {
            kernels: MuellerKernels::new(config.support_radius),
            solver: new_solver(&config),
            owned: particles.len(),
            particles,
            search,
            neighbors: NeighborLists::new(),
            steps: 0,
            time: 0.0,
            speed_limit,
            last: StepStats::default(),
            initial_energy: 0.0,
            energy_datum_offset: 0.0,
            timings: StageTimings::default(),
            order: Vec::new(),
            domain,
            global_count,
            settle_pending: config
                .settling
                .is_some_and(|s| s.before_start && s.duration > 0.0),
            config,
        };
        if simulation.domain.is_some() {
            simulation.distribute(false, 0.0);
        }
        simulation.search_neighbors();
        crate::methods::with_kernels!(
            simulation.config.kernel,
            simulation.config.support_radius,
            |density, _gradient| passes::compute_densities_from_lists(
                &simulation.neighbors,
                &density,
                simulation.config.particle_mass,
                &mut simulation.particles.densities,
            )
        );
        simulation.last = simulation.statistics(0, simulation.config.time_step);
        simulation.energy_datum_offset =
            energy_datum_offset(&simulation.config, global_count, -minus_lowest);
        simulation.initial_energy = simulation.energy_above_datum(&simulation.last);
        Ok(simulation)
    }

    /// The neighbour search over the local particles, in the order of cells and ids.
    pub(crate) fn search_neighbors(&mut self) {
        self.search.search_keyed(
            &self.particles.positions,
            &self.particles.ids,
            self.config.support_radius,
            &mut self.neighbors,
        );
    }

    /// Start of a step of `dt` in a distributed run: drops the ghosts, moves particles to their
    /// owners with the method's state, Z-orders the owned particles when `reorder`, and appends
    /// fresh ghosts.
    pub(crate) fn distribute(&mut self, reorder: bool, dt: f32) {
        let Some(mut domain) = self.domain.take() else {
            return;
        };
        let local = self.particles.len();
        let mut state = self.solver.save_state();
        let widths: Vec<usize> = state
            .iter()
            .map(|a| a.len().checked_div(local).unwrap_or(0))
            .collect();
        for (array, &width) in state.iter_mut().zip(&widths) {
            array.truncate(width * self.owned);
        }
        self.particles.truncate(self.owned);
        domain.migrate(&mut self.particles, &mut state);
        self.owned = self.particles.len();
        if reorder {
            self.reorder();
            for array in &mut state {
                permute_flat(array, &self.order);
            }
        }
        let mut band = self.config.support_radius * (1.0 + GHOST_MARGIN);
        if self.config.method == Method::Pbf {
            // PBF searches at positions predicted by `x + Δt (v + g Δt)` (then confined, which
            // brings no two particles closer): each of a pair moves by at most
            // Δt (v_max + |g| Δt), so the pairs within h at the predicted positions are within
            // this band at the start.
            let reach = self.last.max_speed + self.config.gravity.length() * dt;
            band += 2.0 * dt * reach * (1.0 + GHOST_MARGIN);
        }
        domain.add_ghosts(&mut self.particles, &mut state, band);
        self.domain = Some(domain);
        // The arrays were the method's own, cut and extended with their particles: they fit.
        if let Err(why) = self.solver.restore_state(state, self.particles.len()) {
            panic!("the method's state no longer matches its particles: {why}");
        }
    }

    /// Z-orders the particles (the grid's cells, id ties), leaving the permutation in
    /// `self.order` for the per-particle state kept elsewhere.
    fn reorder(&mut self) {
        let start = Instant::now();
        morton_order_keyed(
            &self.particles.positions,
            &self.particles.ids,
            self.config.support_radius,
            Some(grid_anchor(&self.config)),
            &mut self.order,
        );
        self.particles.permute(&self.order);
        self.timings.reorder += start.elapsed();
    }

    /// Advances one time step.
    ///
    /// On a blow-up (a non-finite value, a speed over [`Simulation::speed_limit`], or a particle
    /// outside the container) the step is still taken and counted, and the error names the step,
    /// the time and the cause; the caller decides whether to stop (the CLI does).
    pub fn step(&mut self) -> Result<StepStats, BlowUp> {
        if self.settle_pending {
            self.settle_before_start()?;
        }
        let dt = self.next_time_step();
        // The damped start during the run; the step's midpoint, so that a time summed from
        // decimal steps (0.9999999999999454 after 2000 steps of 0.5 ms) does not damp one step
        // past the duration.
        let damped = self.config.settling.is_some_and(|settling| {
            !settling.before_start && self.time + 0.5 * f32_as_decimal_f64(dt) < settling.duration
        });
        self.advance(dt, damped)
    }

    /// One step of `dt`, with the settling drag when `damped`.
    fn advance(&mut self, dt: f32, damped: bool) -> Result<StepStats, BlowUp> {
        let reorder_every = self.config.reorder_every as u64;
        let reorder = reorder_every > 0 && self.steps.is_multiple_of(reorder_every);
        if self.domain.is_some() {
            self.distribute(reorder, dt);
        } else if reorder {
            self.reorder();
            self.solver.permute(&self.order);
        }

        let start = Instant::now();
        self.search_neighbors();
        let searched = Instant::now();
        self.timings.neighbor_search += searched - start;

        let report = self.solver.step(StepContext {
            particles: &mut self.particles,
            neighbors: &mut self.neighbors,
            search: self.search.as_mut(),
            config: &self.config,
            kernels: &self.kernels,
            dt,
            domain: self.domain.as_mut().map(|d| &mut **d as &mut dyn Domain),
            owned: self.owned,
        });
        if let Some(settling) = self.config.settling
            && damped
        {
            // The damped start (`Settling`): a drag −v/τ on every particle, ghosts included,
            // so that a process's copy of a neighbour moves as its owner's does, and on any
            // velocity the method keeps (leap-frog's half-step velocities).
            let keep = 1.0 - dt / settling.time_constant;
            self.particles
                .velocities
                .par_iter_mut()
                .for_each(|v| *v *= keep);
            self.solver.scale_kept_velocities(keep);
        }
        let solved = Instant::now();
        self.timings.solver += solved - searched;

        self.steps += 1;
        // The f32 step as its shortest decimal, so 125 steps of 0.008 make 1.0 s, not 1.0000005.
        self.time += f32_as_decimal_f64(dt);
        let mut check = self.check_blow_up();
        let mut stats = self.statistics(report.iterations, dt);
        if let Some(error) = report.density_error {
            stats.density_error_mean = error;
        }
        if check.is_none() {
            check = self.check_energy_growth(&stats);
        }
        self.last = stats;
        self.timings.diagnostics += solved.elapsed();
        match check {
            Some(cause) => Err(BlowUp {
                step: self.steps,
                time: self.time,
                cause,
            }),
            None => Ok(stats),
        }
    }

    /// Runs the [`crate::Settling`] of a configuration with `before_start` (once; the first
    /// [`Simulation::step`] calls it when it has not been called): steps `duration` seconds
    /// with the drag `−v/τ`, then sets every velocity (and any the method keeps) to zero and
    /// the time, the step count, the stage timings and the energy reference back to the start.
    /// The run that follows is undamped and starts from the positions the drag relaxed the
    /// fluid into: the discrete equilibrium of the method and its walls, which the continuum's
    /// hydrostatic start only approaches (WCSPH with Akinci's wall term, whose bottom layer
    /// sinks to a tenth of a spacing above the floor, rings in the column's first acoustic
    /// mode from the hydrostatic start; docs/validation.md, "A damped start").
    ///
    /// `Ok(None)` when there is nothing to settle (no such settling, or it already ran); on a
    /// blow-up during the settling the error names its step and time within the settling.
    pub fn settle_before_start(&mut self) -> Result<Option<SettleReport>, BlowUp> {
        if !self.settle_pending {
            return Ok(None);
        }
        self.settle_pending = false;
        let Some(settling) = self.config.settling else {
            return Ok(None);
        };
        let started = Instant::now();
        // The step's midpoint against the duration, as the damped start during a run does.
        loop {
            let dt = self.next_time_step();
            if self.time + 0.5 * f32_as_decimal_f64(dt) >= settling.duration {
                break;
            }
            self.advance(dt, true)?;
        }
        let report = SettleReport {
            steps: self.steps,
            duration: self.time,
            max_speed: self.last.max_speed,
            wall: started.elapsed(),
        };
        self.particles
            .velocities
            .par_iter_mut()
            .for_each(|v| *v = Vec3::ZERO);
        self.solver.scale_kept_velocities(0.0);
        self.steps = 0;
        self.time = 0.0;
        self.timings = StageTimings::default();
        let dt = self.config.time_step;
        self.last = self.statistics(0, dt);
        self.initial_energy = self.energy_above_datum(&self.last);
        Ok(Some(report))
    }

    /// The step to take next: fixed, or from the Courant condition on the last step's speeds.
    fn next_time_step(&self) -> f32 {
        match self.config.time_stepping {
            TimeStepping::Fixed => self.config.time_step,
            TimeStepping::Adaptive { cfl, min, max } => {
                let sound = match self.config.method {
                    Method::Wcsph => self.config.eos.sound_speed(self.config.rest_density),
                    _ => 0.0,
                };
                let speed = self.last.max_speed + sound;
                let dt = if speed > 0.0 {
                    cfl * self.config.support_radius / speed
                } else {
                    max
                };
                dt.clamp(min, max)
            }
        }
    }

    /// The statistics of the owned particles, over every process.
    fn statistics(&mut self, iterations: u32, dt: f32) -> StepStats {
        let p = &self.particles;
        let owned = self.owned;
        let rest = self.config.rest_density;
        let inv_rest = 1.0 / rest;
        let compression = |d: f32| (d - rest).max(0.0) * inv_rest;
        let densities = &p.densities[..owned];
        let mut maxima = [
            p.velocities[..owned]
                .par_iter()
                .map(|v| v.length_squared())
                .reduce(|| 0.0, f32::max) as f64,
            densities
                .par_iter()
                .map(|&d| compression(d))
                .reduce(|| 0.0, f32::max) as f64,
        ];
        let energy = EnergySums::of(
            &p.positions[..owned],
            &p.velocities[..owned],
            self.config.gravity,
        );
        let [compression_sum] = passes::fixed_sums(owned, |i| [compression(densities[i]) as f64]);
        let mut sums = [
            energy.sums[0],
            energy.sums[1],
            energy.sums[2],
            energy.sums[3],
            energy.sums[4],
            compression_sum,
            // Neighbour pairs of the owned particles (an integer, exact as a FixedSum).
            FixedSum::of_count(self.neighbors.offsets().get(owned).copied().unwrap_or(0) as u64),
        ];
        let mut domain = self.domain.as_mut().map(|d| &mut **d as &mut dyn Domain);
        domain::max(&mut domain, &mut maxima);
        domain::sum(&mut domain, &mut sums);
        let energy = EnergySums {
            sums: [sums[0], sums[1], sums[2], sums[3], sums[4]],
        };
        let (kinetic_energy, potential_energy, momentum) = energy.finish(self.config.particle_mass);
        let n = self.global_count as f64;
        let max_speed = (maxima[0] as f32).sqrt();
        StepStats {
            step: self.steps,
            time: self.time,
            dt,
            max_speed,
            cfl: dt * max_speed / self.config.support_radius,
            density_error_mean: (sums[5].value() / n) as f32,
            density_error_max: maxima[1] as f32,
            kinetic_energy,
            potential_energy,
            momentum,
            mean_neighbors: (sums[6].value() / n) as f32,
            solver_iterations: iterations,
        }
    }

    /// Of the owned particles in an unphysical state, the one with the lowest id, over every
    /// process (the lowest id, not the first in storage, so that the answer does not depend on
    /// the order or the split of the particles).
    fn check_blow_up(&mut self) -> Option<BlowUpCause> {
        let p = &self.particles;
        let limit2 = self.speed_limit * self.speed_limit;
        let container = self.config.container.as_ref();
        let found = (0..self.owned)
            .into_par_iter()
            .with_min_len(1024)
            .filter(|&i| {
                let (x, v) = (p.positions[i], p.velocities[i]);
                !x.is_finite()
                    || !v.is_finite()
                    || !p.densities[i].is_finite()
                    || !p.pressures[i].is_finite()
                    || v.length_squared() > limit2
                    || container.is_some_and(|c| !c.contains(x))
            })
            .min_by_key(|&i| p.ids[i]);
        let local = found.map(|found| {
            let (x, v, id) = (p.positions[found], p.velocities[found], p.ids[found]);
            if !x.is_finite() {
                BlowUpCause::NonFinite {
                    particle: id,
                    quantity: "position",
                }
            } else if !v.is_finite() {
                BlowUpCause::NonFinite {
                    particle: id,
                    quantity: "velocity",
                }
            } else if !p.densities[found].is_finite() {
                BlowUpCause::NonFinite {
                    particle: id,
                    quantity: "density",
                }
            } else if !p.pressures[found].is_finite() {
                BlowUpCause::NonFinite {
                    particle: id,
                    quantity: "pressure",
                }
            } else if v.length_squared() > limit2 {
                BlowUpCause::SpeedLimit {
                    particle: id,
                    speed: v.length(),
                    limit: self.speed_limit,
                }
            } else {
                BlowUpCause::Escaped {
                    particle: id,
                    position: x,
                }
            }
        });
        domain::first_blow_up(
            &mut self.domain.as_mut().map(|d| &mut **d as &mut dyn Domain),
            local,
        )
    }

    /// Kinetic + potential energy with the potential measured from the energy datum (see
    /// [`energy_datum_offset`]), so that it is positive and a relative growth means something.
    fn energy_above_datum(&self, stats: &StepStats) -> f64 {
        stats.kinetic_energy + stats.potential_energy + self.energy_datum_offset
    }

    /// The energy-growth check of [`SolverConfig::energy_growth_limit`].
    fn check_energy_growth(&self, stats: &StepStats) -> Option<BlowUpCause> {
        let limit = self.config.energy_growth_limit?;
        if self.initial_energy <= 0.0 {
            return None;
        }
        let growth = self.energy_above_datum(stats) / self.initial_energy - 1.0;
        (growth > limit).then_some(BlowUpCause::EnergyGrowth { growth, limit })
    }

    /// The initial kinetic + potential energy of the energy-growth check (potential from the
    /// container's lowest point), J.
    pub fn initial_energy(&self) -> f64 {
        self.initial_energy
    }

    /// The configuration.
    pub fn config(&self) -> &SolverConfig {
        &self.config
    }

    /// The time-filtered pressure the walls carry per particle, in the storage order of
    /// [`Simulation::particles`], when the scene extrapolates the wall pressure
    /// ([`crate::WallPressure::Extrapolated`]); `None` otherwise.
    pub fn filtered_wall_pressures(&self) -> Option<&[f32]> {
        self.solver.wall_pressures()
    }

    /// The particles in storage order (which reordering may change; see [`Particles::ids`]):
    /// the owned ones, then, in a part of a distributed fluid, the ghosts.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The whole fluid's state in original order, on every process: each process's owned
    /// particles, gathered (collective in a distributed run; [`Simulation::snapshot`] in one
    /// process).
    pub fn gathered_snapshot(&mut self) -> Snapshot {
        let mut snapshot = self.snapshot();
        let Some(domain) = self.domain.as_mut() else {
            return snapshot;
        };
        let mut bytes = Vec::with_capacity(self.owned * crate::ParticleRecord::BYTES);
        for k in 0..self.owned {
            crate::ParticleRecord::of(&self.particles, k).encode(&mut bytes);
        }
        for part in domain.all_gather(bytes) {
            for record in part.chunks_exact(crate::ParticleRecord::BYTES) {
                let r = crate::ParticleRecord::decode(record);
                let id = r.id as usize;
                snapshot.positions[id] = r.position;
                snapshot.velocities[id] = r.velocity;
                snapshot.densities[id] = r.density;
                snapshot.pressures[id] = r.pressure;
            }
        }
        snapshot
    }

    /// The particles this process owns, in id order: what one piece of a distributed frame
    /// holds (`sph run --pieces`). Not collective; in one process, the whole fluid (as
    /// [`Simulation::snapshot`]).
    pub fn owned_snapshot(&self) -> Snapshot {
        let p = &self.particles;
        let mut order: Vec<usize> = (0..self.owned).collect();
        order.sort_unstable_by_key(|&k| p.ids[k]);
        let filtered = self.solver.wall_pressures();
        Snapshot {
            time: self.time,
            positions: order.iter().map(|&k| p.positions[k]).collect(),
            velocities: order.iter().map(|&k| p.velocities[k]).collect(),
            densities: order.iter().map(|&k| p.densities[k]).collect(),
            pressures: order.iter().map(|&k| p.pressures[k]).collect(),
            wall_pressures: filtered.map(|f| order.iter().map(|&k| f[k]).collect()),
        }
    }

    /// This process's share of a distributed fluid (`None` in one process), e.g. for a caller's
    /// own collectives between steps.
    pub fn domain_mut(&mut self) -> Option<&mut (dyn Domain + 'static)> {
        self.domain.as_deref_mut()
    }

    /// How many of [`Simulation::particles`] this process owns (all of them in one process).
    pub fn owned(&self) -> usize {
        self.owned
    }

    /// Particles in the whole fluid, over every process.
    pub fn global_count(&self) -> u64 {
        self.global_count
    }

    /// The particle state in original order, for output. In a part of a distributed fluid
    /// ([`Simulation::new_part`]) only the owned particles' entries are filled, the others zero.
    pub fn snapshot(&self) -> Snapshot {
        let p = &self.particles;
        let n = self.global_count as usize;
        let filtered = self.solver.wall_pressures();
        let mut s = Snapshot {
            time: self.time,
            positions: vec![Vec3::ZERO; n],
            velocities: vec![Vec3::ZERO; n],
            densities: vec![0.0; n],
            pressures: vec![0.0; n],
            wall_pressures: filtered.map(|_| vec![0.0; n]),
        };
        for (k, &id) in p.ids[..self.owned].iter().enumerate() {
            let id = id as usize;
            s.positions[id] = p.positions[k];
            s.velocities[id] = p.velocities[k];
            s.densities[id] = p.densities[k];
            s.pressures[id] = p.pressures[k];
            if let (Some(all), Some(filtered)) = (&mut s.wall_pressures, filtered) {
                all[id] = filtered[k];
            }
        }
        s
    }

    /// The neighbour lists of the last step (or of the initial state before any step).
    pub fn neighbors(&self) -> &NeighborLists {
        &self.neighbors
    }

    /// The name of the pressure solver.
    pub fn method_name(&self) -> &'static str {
        self.solver.name()
    }

    /// The name of the neighbour search.
    pub fn neighbor_search_name(&self) -> &'static str {
        self.search.name()
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Statistics of the last step; before the first step, of the initial state.
    pub fn last_stats(&self) -> &StepStats {
        &self.last
    }

    /// The speed beyond which a step is reported as a blow-up: the configured one, or else the
    /// larger of 1.5 × the equation of state's sound speed and 4 × the larger of the free-fall
    /// speed over the container's largest extent and the fastest initial particle.
    pub fn speed_limit(&self) -> f32 {
        self.speed_limit
    }

    /// Cumulative wall time per stage.
    pub fn timings(&self) -> &StageTimings {
        &self.timings
    }

    /// Approximate heap bytes held by the particle state, neighbour lists and search buffers.
    pub fn heap_bytes(&self) -> usize {
        self.particles.heap_bytes() + self.neighbors.heap_bytes() + self.search.heap_bytes()
    }
}

/// Checks the configuration and the initial particles (`index` in an error is the particle's id).
fn validate_particles(
    config: &SolverConfig,
    ids: &[u32],
    positions: &[Vec3],
    velocities: &[Vec3],
) -> Result<(), ConfigError> {
    validate_config(config)?;
    for len in [velocities.len(), ids.len()] {
        if positions.len() != len {
            return Err(ConfigError::LengthMismatch {
                positions: positions.len(),
                velocities: len,
            });
        }
    }
    for ((&id, p), v) in ids.iter().zip(positions).zip(velocities) {
        let index = id as usize;
        if !p.is_finite() {
            return Err(ConfigError::NonFiniteParticle {
                index,
                quantity: "position",
                value: *p,
            });
        }
        if !v.is_finite() {
            return Err(ConfigError::NonFiniteParticle {
                index,
                quantity: "velocity",
                value: *v,
            });
        }
        if let Some(c) = config.container.as_ref().filter(|c| !c.contains(*p)) {
            return Err(ConfigError::OutsideContainer {
                index,
                position: *p,
                min: c.min,
                max: c.max,
            });
        }
        if let Some(c) = &config.container
            && let Some(obstacle) = c.obstacles.iter().position(|o| o.contains(*p))
        {
            return Err(ConfigError::InsideObstacle {
                index,
                position: *p,
                obstacle,
            });
        }
    }
    Ok(())
}

/// Relative margin of the ghost band over the support radius: the f32 test
/// `(dx² + dy²) + dz² < h²` can accept a pair whose exact distance is a hair above `h`.
const GHOST_MARGIN: f32 = 1e-4;

/// The point the neighbour grid's cells are laid from: fixed by the configuration (the
/// container's corner, else the origin), so that a particle's cell depends on its position
/// alone, the same in every process and after a resume.
pub(crate) fn grid_anchor(config: &SolverConfig) -> glam::DVec3 {
    config
        .container
        .as_ref()
        .map_or(glam::DVec3::ZERO, |c| c.min.as_dvec3())
}

/// The lowest height along gravity (`−ĝ·x`… as `−g·x/|g|²·|g|`, the projection onto −g) of the
/// finite `positions`, for the energy datum without a container; +∞ for none.
fn lowest_height(config: &SolverConfig, positions: &[Vec3]) -> f64 {
    let g = config.gravity.as_dvec3();
    positions
        .iter()
        .filter(|x| x.is_finite())
        .map(|x| -g.dot(x.as_dvec3()))
        .fold(f64::INFINITY, f64::min)
}

/// `M g·x_datum` (J) for the lowest point the fluid can reach: the container's corner lowest along
/// gravity, or without a container the lowest initial particle (`lowest`, from
/// [`lowest_height`]), for `count` particles.
fn energy_datum_offset(config: &SolverConfig, count: u64, lowest: f64) -> f64 {
    let g = config.gravity.as_dvec3();
    let datum = match &config.container {
        Some(c) => {
            let (lo, hi) = (c.min.as_dvec3(), c.max.as_dvec3());
            // The corner lowest along gravity: the one maximising g·x.
            glam::DVec3::new(
                if g.x > 0.0 { hi.x } else { lo.x },
                if g.y > 0.0 { hi.y } else { lo.y },
                if g.z > 0.0 { hi.z } else { lo.z },
            )
        }
        None => {
            if g == glam::DVec3::ZERO || !lowest.is_finite() {
                glam::DVec3::ZERO
            } else {
                -g * (lowest / g.length_squared())
            }
        }
    };
    config.particle_mass as f64 * count as f64 * g.dot(datum)
}

/// `values`, `width` entries per particle, reordered so that particle `k` holds old `order[k]`.
fn permute_flat(values: &mut Vec<f32>, order: &[u32]) {
    let width = values.len().checked_div(order.len()).unwrap_or(0);
    if width == 0 {
        return;
    }
    let permuted: Vec<f32> = order
        .iter()
        .flat_map(|&i| {
            values[i as usize * width..(i as usize + 1) * width]
                .iter()
                .copied()
        })
        .collect();
    *values = permuted;
}

fn derived_speed_limit(config: &SolverConfig, initial_speed: f32) -> f32 {
    // A weakly compressible fluid moving faster than sound has left the regime its equation of
    // state models (Mach ≪ 1 is the design point); 1.5 c is a clear sign of a blow-up. Flows driven
    // by gravity or initial motion get at least 4× their natural speed.
    let sound = config.eos.sound_speed(config.rest_density);
    let fall_height = config
        .container
        .as_ref()
        .map(|c| (c.max - c.min).max_element())
        .unwrap_or(10.0 * config.support_radius);
    let free_fall = (2.0 * config.gravity.length() * fall_height).sqrt();
    (1.5 * sound).max(4.0 * free_fall.max(initial_speed))
}

/// `0.008f32` as `0.008f64` (not 0.00800000037997961): the decimal the user wrote.
fn f32_as_decimal_f64(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}
