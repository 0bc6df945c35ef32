//! Predictive-corrective incompressible SPH: Solenthaler & Pajarola 2009, "Predictive-Corrective
//! Incompressible SPH" (ACM TOG 28(3)).
//!
//! One step: viscosity + gravity → start from zero (the paper's Alg. 2) or from a share of the
//! last step's pressure ([`crate::PressureSolverSettings::pcisph_warm_start`], off by default)
//! → iterate { predict velocities and positions with the current
//! pressure force (§3, Alg. 2), predict densities there, raise each pressure by δ times its
//! density error (eq. 8; clamped at zero so that the solve never pulls particles together),
//! recompute the pressure force } until the mean compression is below the tolerance → integrate
//! with symplectic Euler. Ours, not the paper's: where the tolerance is crossed between two
//! checks, only the share of the last update that matches where the linearly interpolated
//! error meets the tolerance is kept
//! ([`crate::PressureSolverSettings::pcisph_interpolated_stop`], on by default), so that the
//! pressure does not jump with the integer iteration count (the resting tank's frames pulsed
//! ±20 % with a count alternating 7, 8, 7, …). δ (eq. 8) is precomputed on a filled prototype
//! neighbourhood and recomputed when Δt changes. Kernels: the scene's [`crate::KernelFamily`] (by default the cubic
//! spline for density and gradient, a consistent pair as in SPlisHSPlasH; under `Mueller` poly6
//! and its own gradient, see `with_consistent_kernels`), so the predicted density change matches
//! the real one.

use super::{PressureSolver, SolveReport, StepContext, with_consistent_kernels};
use crate::Field;
use crate::WallBoundary;
use crate::domain::refresh;
use crate::passes::{self, MIN_PARTICLES_PER_TASK};
use glam::Vec3;
use rayon::prelude::*;
use sph_kernels::Kernel;

/// The PCISPH method and its scratch arrays.
#[derive(Debug, Default)]
pub struct Pcisph {
    non_pressure: Vec<Vec3>,
    pressure_acceleration: Vec<Vec3>,
    predicted_positions: Vec<Vec3>,
    predicted_densities: Vec<f32>,
    pressure_terms: Vec<f32>,
    /// The pressures and their force before the last iteration's update (the interpolated
    /// stop's other end; empty unless `pcisph_interpolated_stop`).
    previous_pressures: Vec<f32>,
    previous_acceleration: Vec<Vec3>,
    /// (Δt, h, m, ρ0) → δ, cached.
    delta: Option<((f32, f32, f32, f32), f32)>,
    /// Density-map walls (cubic spline), built on the first step if asked for.
    walls: Option<Option<WallBoundary>>,
    /// The walls at each particle's position at the start of the step (for the wall load).
    wall_samples: Vec<crate::WallSample>,
    /// `p̄` of the extrapolated wall pressure (empty unless the scene asks for it).
    wall_filter: crate::WallPressureFilter,
}

fn delta<G: Kernel>(kernel: &G, dt: f32, mass: f32, rest_density: f32) -> f32 {
    // Solenthaler & Pajarola eq. 8: δ = −1 / (β (−Σ∇W · Σ∇W − Σ ∇W·∇W)), β = 2 (Δt m / ρ0)².
    let spacing = (mass / rest_density).cbrt();
    let super::LatticeSums {
        gradient: sum,
        gradient_squared: sum_sq,
        ..
    } = super::lattice_sums(kernel, spacing);
    let beta = 2.0 * (dt * mass / rest_density).powi(2);
    1.0 / (beta * (sum.length_squared() + sum_sq))
}

/// The pressure accelerations of `pressures` (fluid pairs and walls) into `out`; `terms` holds
/// `p/ρ0²` of the same pressures (PCISPH's pressure force has ρ0² in its denominators, §3),
/// written by the pass that set the pressures.
#[allow(clippy::too_many_arguments)]
fn pressure_force<G: Kernel>(
    positions: &[Vec3],
    pressures: &[f32],
    terms: &[f32],
    neighbors: &sph_neighbors::NeighborLists,
    gradient_kernel: &G,
    (mass, rest): (f32, f32),
    walls: Option<&WallBoundary>,
    out: &mut [Vec3],
) {
    passes::pressure_accelerations(positions, terms, neighbors, gradient_kernel, mass, out);
    if let Some(walls) = walls {
        passes::add_wall_pressure(positions, pressures, rest, walls, out);
    }
}

impl PressureSolver for Pcisph {
    fn name(&self) -> &'static str {
        "pcisph"
    }

    fn step(&mut self, ctx: StepContext<'_>) -> SolveReport {
        let (family, h) = (ctx.config.kernel, ctx.config.support_radius);
        with_consistent_kernels!(family, h, |density, gradient| self
            .step_with(ctx, &density, &gradient))
    }

    fn wall_pressures(&self) -> Option<&[f32]> {
        let values = self.wall_filter.values();
        (!values.is_empty()).then_some(values)
    }

    fn permute(&mut self, order: &[u32]) {
        // The warm start reads `particles.pressures`, which the simulation permutes (and
        // checkpoints); only the wall filter is ours.
        self.wall_filter.permute(order);
    }

    fn save_state(&self) -> Vec<Vec<f32>> {
        vec![self.wall_filter.save()]
    }

    fn restore_state(&mut self, mut state: Vec<Vec<f32>>, n: usize) -> Result<(), String> {
        // Checkpoints written before the wall filter existed hold nothing.
        if state.is_empty() {
            state.push(Vec::new());
        }
        super::check_state(self.name(), &state, 1, n, 1)?;
        self.wall_filter.restore(state.pop().unwrap_or_default());
        Ok(())
    }
}

impl Pcisph {
    /// One step with `kernel` for densities and `gradient_kernel` for the pressure force.
    fn step_with<K: Kernel, G: Kernel>(
        &mut self,
        ctx: StepContext<'_>,
        kernel: &K,
        gradient_kernel: &G,
    ) -> SolveReport {
        let StepContext {
            particles,
            neighbors,
            config,
            kernels,
            dt,
            mut domain,
            owned,
            ..
        } = ctx;
        let neighbors = &*neighbors;
        let n = particles.len();
        let h = config.support_radius;
        let mass = config.particle_mass;
        let rest = config.rest_density;
        let settings = config.solver;

        let walls = self
            .walls
            .get_or_insert_with(|| WallBoundary::for_config(config, kernel, kernel))
            .as_ref();
        passes::compute_densities(
            &particles.positions,
            neighbors,
            kernel,
            mass,
            walls,
            &mut particles.densities,
        );
        // Distributed: the viscosity reads neighbours' densities; a ghost's `p` (the warm
        // start) is its owner's of the last step, exchanged with it.
        refresh(&mut domain, Field::Scalars(&mut particles.densities));
        self.non_pressure.resize(n, Vec3::ZERO);
        passes::non_pressure_accelerations(
            &particles.velocities,
            &particles.densities,
            neighbors,
            &kernels.viscosity,
            mass,
            config.viscosity_model.mueller_viscosity(config.viscosity),
            config.gravity,
            &mut self.non_pressure,
        );
        passes::add_viscosity(
            config,
            &particles.positions,
            &particles.velocities,
            &particles.densities,
            neighbors,
            gradient_kernel,
            &mut self.non_pressure,
        );
        if let Some(walls) = walls.filter(|w| w.filter_time().is_some()) {
            // The extrapolated wall pressure's load reads the filtered pressure of the steps
            // before: it does not change during the iterations, a force like gravity.
            self.wall_samples.resize(n, crate::WallSample::default());
            self.wall_samples
                .par_iter_mut()
                .zip(particles.positions.par_iter())
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|(sample, &x)| *sample = walls.sample(x));
            // PCISPH's pressure force has ρ0 in its denominators (§3).
            let rest_densities = vec![rest; n];
            self.wall_filter.add_accelerations(
                walls,
                &self.wall_samples,
                &rest_densities,
                &mut self.non_pressure,
            );
        }

        let key = (dt, h, mass, rest);
        let delta = match self.delta {
            Some((k, d)) if k == key => d,
            _ => {
                let d = delta(gradient_kernel, dt, mass, rest);
                self.delta = Some((key, d));
                d
            }
        };

        self.pressure_acceleration.clear();
        self.pressure_acceleration.resize(n, Vec3::ZERO);
        self.predicted_positions.resize(n, Vec3::ZERO);
        self.predicted_densities.resize(n, 0.0);
        self.pressure_terms.resize(n, 0.0);
        let share = settings.pcisph_warm_start;
        let inv_rest2 = 1.0 / (rest * rest);
        particles
            .pressures
            .par_iter_mut()
            .zip(self.pressure_terms.par_iter_mut())
            .with_min_len(MIN_PARTICLES_PER_TASK)
            .for_each(|(p, term)| {
                *p *= share;
                *term = *p * inv_rest2;
            });
        if share > 0.0 {
            // The warm-started pressure's force, which the first prediction moves with. The
            // update `p += δ (ρ* − ρ0)` lowers a pressure that over-pushes, so no clamp is needed.
            pressure_force(
                &particles.positions,
                &particles.pressures,
                &self.pressure_terms,
                neighbors,
                gradient_kernel,
                (mass, rest),
                walls,
                &mut self.pressure_acceleration,
            );
        }
        let container = config.container.as_ref();

        let interpolated_stop = settings.pcisph_interpolated_stop;
        if interpolated_stop {
            self.previous_pressures.resize(n, 0.0);
            self.previous_acceleration.resize(n, Vec3::ZERO);
        }
        let mut iterations = 0;
        let mut error = 0.0;
        // The error measured by the previous iteration's check (NaN before the second).
        let mut previous_error = f32::NAN;
        // The share of the last update kept (1 unless the stop is interpolated).
        let mut share_of_last_update = 1.0f32;
        while iterations < settings.max_iterations.max(1) {
            iterations += 1;
            if iterations > 1 {
                previous_error = error;
            }
            // Predict positions with the current pressure force; the walls clamp them.
            self.predicted_positions
                .par_iter_mut()
                .enumerate()
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|(i, x)| {
                    let v = particles.velocities[i]
                        + (self.non_pressure[i] + self.pressure_acceleration[i]) * dt;
                    let p = particles.positions[i] + v * dt;
                    *x = match container {
                        Some(c) => c.confine(p),
                        None => p,
                    };
                });
            refresh(&mut domain, Field::Vectors(&mut self.predicted_positions));
            passes::compute_densities(
                &self.predicted_positions,
                neighbors,
                kernel,
                mass,
                walls,
                &mut self.predicted_densities,
            );
            error = crate::domain::mean_compression(
                &mut domain,
                &self.predicted_densities,
                owned,
                rest,
            );
            if interpolated_stop {
                self.previous_pressures
                    .copy_from_slice(&particles.pressures);
                // The force pass below overwrites its output: the last force is kept by a swap.
                std::mem::swap(
                    &mut self.pressure_acceleration,
                    &mut self.previous_acceleration,
                );
            }
            particles
                .pressures
                .par_iter_mut()
                .zip(self.pressure_terms.par_iter_mut())
                .zip(self.predicted_densities.par_iter())
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|((p, term), &rho)| {
                    *p = (*p + delta * (rho - rest)).max(0.0);
                    *term = *p * inv_rest2;
                });
            if domain.is_some() {
                // Ghosts' pressures came from incomplete predicted densities: take the owners'.
                refresh(&mut domain, Field::Scalars(&mut particles.pressures));
                for (term, p) in self.pressure_terms[owned..]
                    .iter_mut()
                    .zip(&particles.pressures[owned..])
                {
                    *term = *p * inv_rest2;
                }
            }
            pressure_force(
                &particles.positions,
                &particles.pressures,
                &self.pressure_terms,
                neighbors,
                gradient_kernel,
                (mass, rest),
                walls,
                &mut self.pressure_acceleration,
            );
            if iterations >= settings.min_iterations && error < settings.tolerance {
                if interpolated_stop
                    && iterations > settings.min_iterations
                    && previous_error > settings.tolerance
                {
                    // The check before this one failed and this one passes. Each check
                    // measures the pressures of the iteration before it, and the paper's stop
                    // applies one update beyond the passing check: stopped here it applies
                    // p_k, stopped one check earlier it would have applied p_{k−1}. t is where
                    // between the two checks the linearly interpolated error meets the
                    // tolerance, and p_{k−1} + t (p_k − p_{k−1}) is applied: t = 1 is the paper's
                    // stop at this count, t = 0 its stop one iteration earlier, so the applied
                    // pressure no longer jumps when the count changes. Not at the minimum
                    // count, whose updates are all kept (at small steps, where the count is
                    // the minimum of 2, interpolating there made the paper's case 1 at h = 2
                    // spacings blow up at 1 ms).
                    share_of_last_update = ((previous_error - settings.tolerance)
                        / (previous_error - error))
                        .clamp(0.0, 1.0);
                }
                break;
            }
        }
        if share_of_last_update < 1.0 {
            // The interpolated stop (`PressureSolverSettings::pcisph_interpolated_stop`): the
            // pressure force is linear in the pressures, so both interpolate alike.
            let t = share_of_last_update;
            particles
                .pressures
                .par_iter_mut()
                .zip(self.previous_pressures.par_iter())
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|(p, &before)| *p = before + t * (*p - before));
            self.pressure_acceleration
                .par_iter_mut()
                .zip(self.previous_acceleration.par_iter())
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|(a, &before)| *a = before + (*a - before) * t);
        }

        // Symplectic Euler with the final pressure force.
        let Self {
            non_pressure,
            pressure_acceleration,
            ..
        } = self;
        particles
            .accelerations
            .par_iter_mut()
            .zip(non_pressure.par_iter())
            .zip(pressure_acceleration.par_iter())
            .for_each(|((a, np), pa)| *a = *np + *pa);
        particles
            .densities
            .copy_from_slice(&self.predicted_densities);
        crate::integrator::symplectic_euler(particles, dt, container);
        if let Some(filter_time) = walls.and_then(WallBoundary::filter_time) {
            self.wall_filter
                .update(&particles.pressures, dt, filter_time);
        }
        SolveReport {
            iterations,
            density_error: Some(error),
        }
    }
}
