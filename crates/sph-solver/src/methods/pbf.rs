//! Position based fluids: Macklin & Müller 2013, "Position Based Fluids" (ACM TOG 32(4)).
//!
//! One step (Alg. 1): apply gravity and predict positions → search neighbours at the predicted
//! positions → a fixed number of constraint iterations, each computing densities (the family's
//! density kernel; Macklin & Müller pair poly6 with spiky's gradient, but under the `Mueller`
//! family we take poly6's own gradient: λ is a Newton step on the poly6 sum, and with spiky's
//! gradient it overshot and blew up at Δt ≤ 1–3 ms, see `with_consistent_kernels`), the
//! density constraints `C_i = ρ_i/ρ0 − 1` (eq. 1; only compression, so surfaces do not clump),
//! `λ_i = −C_i / (Σ_k |∇_k C_i|² + ε)` (eq. 11) and position corrections
//! `Δx_i = (1/ρ0) Σ_j m (λ_i + λ_j + s_corr) ∇W(x_ij)` (eq. 12) with the artificial
//! pressure `s_corr = −k (W(r)/W(0.2h))⁴` (eq. 13, off by default: a fixed displacement per
//! step, it adds energy as 1/Δt², see [`crate::PressureSolverSettings::pbf_artificial_pressure`]),
//! the walls clamping positions → velocities from the position change → the scene's viscosity
//! (any [`crate::ViscosityModel`], explicit on those velocities; the artificial model takes its
//! speed of sound from the scene's equation of state, which PBF otherwise ignores) and XSPH
//! (eq. 17).
//!
//! Closing signed pass (`solver: (pbf_signed_sweep: ω)`, 0.3 by default, ours, not Macklin &
//! Müller's): after the `pbf_iterations`, one more iteration on the signed constraint
//! `ω (ρ_i/ρ0 − 1)`, with each particle's summed λ kept at or below zero, so it takes back part
//! of an over-correction of this step while each particle's summed pressure stays ≥ 0 (no
//! tension at the surface). It is counted as an iteration. The
//! compression-only iterations never took an over-correction back, and at rest that one-sided
//! correction was a step-to-step noise: the tank at 4.6–5.8 % of √(gH) at 4 iterations, 1.1–1.4 %
//! with the pass (docs/validation.md, "PBF's signed pass"). DFSPH's closing sweep is the same
//! idea; ω is scaled for supports wider than two spacings (`super::signed_sweep_relaxation`).
//!
//! Macklin & Müller apply XSPH alone; we add the scene's viscosity so that PBF dissipates what
//! the other methods do: without it a resting tank's start-up motion never died (0.02 m/s rms
//! after 4 s; docs/validation.md, "Settled").
//!
//! PBF has no pressure variable, but its corrections are the displacement a pressure would
//! cause in one step: `Δx_i = −Δt² Σ_j m (p_i/ρ0² + p_j/ρ0²) ∇W_ij` matches eq. 12 term by term
//! with `p_i = −ρ0 λ_i / Δt²`. The `pressures` array holds that, summed over the iterations (each
//! iteration's λ is a further displacement): the physical pressure the step applied, in Pa.

use super::{PressureSolver, SolveReport, StepContext, with_consistent_kernels};
use crate::Field;
use crate::WallBoundary;
use crate::domain::refresh;
use crate::passes::{self, MIN_PARTICLES_PER_TASK};
use glam::Vec3;
use rayon::prelude::*;
use sph_kernels::{Kernel, KernelLaplacian};

/// The PBF method and its scratch arrays.
#[derive(Debug, Default)]
pub struct Pbf {
    start_positions: Vec<Vec3>,
    lambda: Vec<f32>,
    /// `Σ_iterations λ_i` of this step (the applied pressure, see the module's doc).
    lambda_sum: Vec<f32>,
    corrections: Vec<Vec3>,
    xsph: Vec<Vec3>,
    /// Accelerations of a viscosity model other than Müller's Laplacian.
    viscous: Vec<Vec3>,
    /// The walls (density and gradient from the density kernel), built on the first step.
    walls: Option<Option<WallBoundary>>,
    /// ω of the closing signed pass, scaled to the lattice (built on the first step).
    sweep_relaxation: Option<f32>,
}

impl PressureSolver for Pbf {
    fn name(&self) -> &'static str {
        "pbf"
    }

    fn step(&mut self, ctx: StepContext<'_>) -> SolveReport {
        let (family, h) = (ctx.config.kernel, ctx.config.support_radius);
        with_consistent_kernels!(family, h, |density, gradient| self
            .step_with(ctx, &density, &gradient))
    }

    fn permute(&mut self, _order: &[u32]) {}
}

impl Pbf {
    /// One step with `density_kernel` for densities and `gradient_kernel` for the constraint
    /// gradients (Macklin & Müller's poly6/spiky pair in the Müller family; one kernel in the
    /// others).
    fn step_with<K: Kernel, G: Kernel>(
        &mut self,
        ctx: StepContext<'_>,
        density_kernel: &K,
        gradient_kernel: &G,
    ) -> SolveReport {
        let StepContext {
            particles,
            neighbors,
            search,
            config,
            kernels,
            dt,
            mut domain,
            owned,
            ..
        } = ctx;
        let n = particles.len();
        let h = config.support_radius;
        let mass = config.particle_mass;
        let rest = config.rest_density;
        let settings = config.solver;
        let container = config.container.as_ref();
        let clamp = |p: Vec3| match container {
            Some(c) => c.confine(p),
            None => p,
        };

        // Predict (eqs. 1–2 of Alg. 1); the viscosity and XSPH act at the end.
        self.start_positions.clear();
        self.start_positions.extend_from_slice(&particles.positions);
        let gravity = config.gravity;
        particles
            .positions
            .par_iter_mut()
            .zip(particles.velocities.par_iter_mut())
            .with_min_len(MIN_PARTICLES_PER_TASK)
            .for_each(|(x, v)| {
                *v += gravity * dt;
                *x = clamp(*x + *v * dt);
            });
        search.search_keyed(&particles.positions, &particles.ids, h, neighbors);
        let neighbors = &*neighbors;

        // Σ_k |∇_k C|² of a full neighbourhood at rest (∇C = m/ρ0 ∇W) sets the scale of λ:
        // ε is relative to it, and so is the artificial pressure, which Macklin & Müller give
        // as a pure number in their unit-mass, unit-free setting (taken literally in SI units it
        // would be 10⁴ times λ and explode the first step).
        let spacing = (mass / rest).cbrt();
        let proto_sum_sq = super::lattice_sums(gradient_kernel, spacing).gradient_squared;
        let full_gradient_sq = proto_sum_sq * (mass / rest).powi(2);
        let epsilon = settings.pbf_relaxation * full_gradient_sq;
        let w_dq = density_kernel.value(0.2 * h);
        let k_corr = settings.pbf_artificial_pressure / full_gradient_sq;
        let scale = mass / rest;

        self.lambda.resize(n, 0.0);
        self.lambda_sum.clear();
        self.lambda_sum.resize(n, 0.0);
        self.corrections.resize(n, Vec3::ZERO);
        let walls = self
            .walls
            .get_or_insert_with(|| WallBoundary::for_config(config, density_kernel, density_kernel))
            .as_ref();
        let iterations = settings.pbf_iterations.max(1);
        let sweep = *self.sweep_relaxation.get_or_insert_with(|| {
            super::signed_sweep_relaxation(
                density_kernel,
                gradient_kernel,
                mass,
                rest,
                settings.pbf_signed_sweep,
            )
        });
        let passes = iterations + u32::from(sweep > 0.0);
        for iteration in 0..passes {
            let signed = iteration == iterations;
            if iteration > 0 {
                // Ghosts' corrections came from incomplete neighbourhoods.
                refresh(&mut domain, Field::Vectors(&mut particles.positions));
            }
            passes::compute_densities(
                &particles.positions,
                neighbors,
                density_kernel,
                mass,
                walls,
                &mut particles.densities,
            );
            {
                let positions = &particles.positions;
                let densities = &particles.densities;
                let lambda_sum = &self.lambda_sum;
                self.lambda
                    .par_iter_mut()
                    .enumerate()
                    .with_min_len(MIN_PARTICLES_PER_TASK)
                    .for_each(|(i, lambda)| {
                        let error = densities[i] / rest - 1.0;
                        let constraint = if signed {
                            sweep * error
                        } else {
                            error.max(0.0)
                        };
                        if constraint == 0.0 || (signed && lambda_sum[i] == 0.0 && error < 0.0) {
                            *lambda = 0.0;
                            return;
                        }
                        let x_i = positions[i];
                        // The walls are static neighbours: they add to ∇_i C but cannot move.
                        let mut grad_i = walls.map_or(Vec3::ZERO, |w| w.at(x_i).1 / rest);
                        let mut sum_sq = 0.0;
                        for &j in neighbors.neighbors(i) {
                            let g = gradient_kernel.gradient(x_i - positions[j as usize]) * scale;
                            grad_i += g;
                            sum_sq += g.length_squared();
                        }
                        *lambda = -constraint / (grad_i.length_squared() + sum_sq + epsilon);
                        if signed {
                            // Σλ ≤ 0: take back this step's push, never pull.
                            *lambda = lambda.min(-lambda_sum[i]);
                        }
                    });
            }
            refresh(&mut domain, Field::Scalars(&mut self.lambda));
            {
                let positions = &particles.positions;
                let lambda = &self.lambda;
                self.corrections
                    .par_iter_mut()
                    .enumerate()
                    .with_min_len(MIN_PARTICLES_PER_TASK)
                    .for_each(|(i, dx)| {
                        let x_i = positions[i];
                        let mut sum = Vec3::ZERO;
                        for &j in neighbors.neighbors(i) {
                            let j = j as usize;
                            let x_ij = x_i - positions[j];
                            let s_corr = if k_corr > 0.0 {
                                let ratio = density_kernel.value_r2(x_ij.length_squared()) / w_dq;
                                let r2 = ratio * ratio;
                                -k_corr * r2 * r2
                            } else {
                                0.0
                            };
                            sum +=
                                gradient_kernel.gradient(x_ij) * (lambda[i] + lambda[j] + s_corr);
                        }
                        let wall = walls.map_or(Vec3::ZERO, |w| w.at(x_i).1 * (lambda[i] / rest));
                        *dx = sum * scale + wall;
                    });
            }
            particles
                .positions
                .par_iter_mut()
                .zip(self.corrections.par_iter())
                .for_each(|(x, dx)| *x = clamp(*x + *dx));
            self.lambda_sum
                .par_iter_mut()
                .zip(self.lambda.par_iter())
                .for_each(|(sum, l)| *sum += *l);
        }
        refresh(&mut domain, Field::Vectors(&mut particles.positions));
        passes::compute_densities(
            &particles.positions,
            neighbors,
            density_kernel,
            mass,
            walls,
            &mut particles.densities,
        );
        let error = crate::domain::mean_compression(&mut domain, &particles.densities, owned, rest);
        // The viscosity and XSPH read neighbours' densities (ghosts' velocities below are
        // already right: their positions were refreshed, and their start positions are their
        // owners').
        refresh(&mut domain, Field::Scalars(&mut particles.densities));

        // Velocities from positions (Alg. 1, line 21), then the viscosity and XSPH (eq. 17).
        let inv_dt = 1.0 / dt;
        particles
            .velocities
            .par_iter_mut()
            .zip(particles.positions.par_iter())
            .zip(self.start_positions.par_iter())
            .for_each(|((v, x), x0)| *v = (*x - *x0) * inv_dt);
        // The scene's viscosity, explicit on the projected velocities (Macklin & Müller apply
        // only XSPH, eq. 17; without the physical term a tank never came to rest: the start-up
        // motion rang for seconds at 0.02 m/s rms, see docs/validation.md), and XSPH. Both read
        // the velocities before either changes them (a distributed ghost's are its owner's).
        let c = settings.xsph_viscosity;
        let mueller_mu = config.viscosity_model.mueller_viscosity(config.viscosity);
        let other_model = config.viscosity_model != crate::ViscosityModel::MuellerLaplacian;
        if c > 0.0 || mueller_mu > 0.0 || other_model {
            self.xsph.resize(n, Vec3::ZERO);
            self.viscous.clear();
            if other_model {
                self.viscous.resize(n, Vec3::ZERO);
                passes::add_viscosity(
                    config,
                    &particles.positions,
                    &particles.velocities,
                    &particles.densities,
                    neighbors,
                    gradient_kernel,
                    &mut self.viscous,
                );
            }
            let positions = &particles.positions;
            let velocities = &particles.velocities;
            let densities = &particles.densities;
            let viscous = &self.viscous;
            let laplacian = &kernels.viscosity;
            self.xsph
                .par_iter_mut()
                .enumerate()
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|(i, out)| {
                    let (x_i, v_i) = (positions[i], velocities[i]);
                    let mut smoothing = Vec3::ZERO;
                    let mut friction = Vec3::ZERO;
                    for &j in neighbors.neighbors(i) {
                        let j = j as usize;
                        let r2 = (x_i - positions[j]).length_squared();
                        let v_ji = velocities[j] - v_i;
                        let volume = mass / densities[j];
                        smoothing += v_ji * (volume * density_kernel.value_r2(r2));
                        if mueller_mu > 0.0 {
                            // Müller et al. 2003, eq. 14, as the other methods apply it.
                            friction += v_ji * (volume * laplacian.laplacian(r2.sqrt()));
                        }
                    }
                    let friction = friction * (mueller_mu / densities[i]);
                    // `viscous` is empty unless a model other than Müller's is on.
                    let other = viscous.get(i).copied().unwrap_or(Vec3::ZERO);
                    *out = v_i + smoothing * c + (friction + other) * dt;
                });
            particles.velocities.copy_from_slice(&self.xsph);
        }
        if let Some(c) = container {
            // Positions are inside already; remove velocity into the walls they touch.
            particles
                .positions
                .par_iter_mut()
                .zip(particles.velocities.par_iter_mut())
                .for_each(|(x, v)| {
                    let contacts = c.touching(*x);
                    if contacts != 0 {
                        c.respond(v, contacts);
                    }
                });
        }
        particles
            .pressures
            .par_iter_mut()
            .zip(self.lambda_sum.par_iter())
            .for_each(|(p, l)| *p = -l * rest / (dt * dt));
        particles
            .accelerations
            .iter_mut()
            .for_each(|a| *a = gravity);
        SolveReport {
            iterations: passes,
            density_error: Some(error),
        }
    }
}
