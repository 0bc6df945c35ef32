//! Weakly compressible SPH: Müller, Charypar & Gross 2003, "Particle-Based Fluid Simulation for
//! Interactive Applications" (SCA '03), as the seed paper implements it, with its equations put
//! right (see [`crate::passes::wcsph_accelerations`]).
//!
//! One step: density by kernel summation (poly6 in the seed's Müller pair; the cubic spline or
//! Wendland C2 in the energy-consistent families, see [`crate::KernelFamily`]) → pressure from the equation of state (linear `k(ρ − ρ0)`
//! or Tait) → pressure + viscosity + gravity accelerations → integration (forward Euler,
//! symplectic Euler or leap-frog) → wall response. Nothing iterates; the time step must resolve
//! sound waves (`Δt ≲ 0.4 h / c`), which is the method's cost.

use super::{PressureSolver, SolveReport, StepContext, with_kernels};
use crate::WallBoundary;
use crate::integrator::IntegratorState;
use crate::passes::{self, ForceInputs, MIN_PARTICLES_PER_TASK};
use rayon::prelude::*;
use sph_kernels::Kernel;

/// The WCSPH method; it keeps `p/ρ²` per particle, the force pass's buffers and the
/// integrator's state.
#[derive(Debug, Default)]
pub struct Wcsph {
    pressure_terms: Vec<f32>,
    force_scratch: passes::ForceScratch,
    /// The walls at each particle, kept from the density pass for the wall pressure.
    wall_samples: Vec<crate::WallSample>,
    /// `p̄` of the extrapolated wall pressure (empty unless the scene asks for it).
    wall_filter: crate::WallPressureFilter,
    integrator: IntegratorState,
    /// The walls (density and gradient from the density kernel), built on the first step.
    walls: Option<Option<WallBoundary>>,
}

impl Wcsph {
    /// One step with `density_kernel` for the density sum and the walls, and `gradient_kernel`
    /// for the pressure force (the same kernel for an energy-consistent family).
    fn step_with<K: Kernel, G: Kernel>(
        &mut self,
        ctx: StepContext<'_>,
        density_kernel: &K,
        gradient_kernel: G,
    ) -> SolveReport {
        let StepContext {
            particles,
            neighbors,
            config,
            kernels,
            dt,
            mut domain,
            ..
        } = ctx;
        let neighbors = &*neighbors;
        let n = particles.len();

        // The walls' density and its gradient both come from the density kernel: the wall
        // pressure force is then the exact gradient of the wall's share of the density (energy-
        // consistent; a spiky slope table was 1.46× the true dρ_b/dd at the wall).
        let walls = self
            .walls
            .get_or_insert_with(|| WallBoundary::for_config(config, density_kernel, density_kernel))
            .as_ref();
        passes::compute_densities_from_lists(
            neighbors,
            density_kernel,
            config.particle_mass,
            &mut particles.densities,
        );
        if let Some(walls) = walls {
            passes::add_wall_density(
                &particles.positions,
                walls,
                &mut particles.densities,
                &mut self.wall_samples,
            );
        }
        // The one field read at neighbours that this step computes before reading it: the
        // ghosts then derive p and p/ρ² with the same equation of state, bit for bit.
        crate::domain::refresh(&mut domain, crate::Field::Scalars(&mut particles.densities));

        self.pressure_terms.resize(n, 0.0);
        let eos = config.eos;
        let rest = config.rest_density;
        let clamp = config.clamp_negative_pressure;
        particles
            .pressures
            .par_iter_mut()
            .zip(self.pressure_terms.par_iter_mut())
            .zip(particles.densities.par_iter())
            .with_min_len(MIN_PARTICLES_PER_TASK)
            .for_each(|((p, term), &rho)| {
                *p = eos.pressure(rho, rest, clamp);
                *term = *p / (rho * rho);
            });

        passes::wcsph_accelerations(
            &ForceInputs {
                positions: &particles.positions,
                velocities: &particles.velocities,
                densities: &particles.densities,
                pressure_terms: &self.pressure_terms,
                neighbors,
                gradient_kernel,
                viscosity_kernel: kernels.viscosity,
                mass: config.particle_mass,
                // The fused loop computes Müller's Laplacian only; other models add their own pass.
                viscosity: config.viscosity_model.mueller_viscosity(config.viscosity),
                gravity: config.gravity,
            },
            &mut self.force_scratch,
            &mut particles.accelerations,
        );
        passes::add_viscosity(
            config,
            &particles.positions,
            &particles.velocities,
            &particles.densities,
            neighbors,
            &gradient_kernel,
            &mut particles.accelerations,
        );
        if let Some(walls) = walls {
            passes::add_kept_wall_pressure(
                walls,
                &self.wall_samples,
                &particles.pressures,
                &particles.densities,
                &mut particles.accelerations,
            );
            if let Some(filter_time) = walls.filter_time() {
                // This step's pressure is known before the force: filter it in first.
                self.wall_filter
                    .update(&particles.pressures, dt, filter_time);
                self.wall_filter.add_accelerations(
                    walls,
                    &self.wall_samples,
                    &particles.densities,
                    &mut particles.accelerations,
                );
            }
        }

        self.integrator
            .advance(config.integrator, particles, dt, config.container.as_ref());
        SolveReport {
            iterations: 1,
            density_error: None,
        }
    }
}

impl PressureSolver for Wcsph {
    fn name(&self) -> &'static str {
        "wcsph"
    }

    fn step(&mut self, ctx: StepContext<'_>) -> SolveReport {
        let (family, h) = (ctx.config.kernel, ctx.config.support_radius);
        with_kernels!(family, h, |density, gradient| self
            .step_with(ctx, &density, gradient))
    }

    fn wall_pressures(&self) -> Option<&[f32]> {
        let values = self.wall_filter.values();
        (!values.is_empty()).then_some(values)
    }

    fn scale_kept_velocities(&mut self, keep: f32) {
        self.integrator.scale_velocities(keep);
    }

    fn permute(&mut self, order: &[u32]) {
        // pressure_terms is recomputed every step; the integrator and the wall filter remember.
        self.integrator.permute(order);
        self.wall_filter.permute(order);
    }

    fn save_state(&self) -> Vec<Vec<f32>> {
        vec![self.integrator.save(), self.wall_filter.save()]
    }

    fn restore_state(&mut self, mut state: Vec<Vec<f32>>, n: usize) -> Result<(), String> {
        // Checkpoints written before the wall filter existed hold the integrator alone.
        if state.len() == 1 {
            state.push(Vec::new());
        }
        super::check_state(self.name(), &state[..1], 1, n, 3)?;
        super::check_state(self.name(), &state[1..], 1, n, 1)?;
        let mut state = state.into_iter();
        self.integrator.restore(&state.next().unwrap_or_default());
        self.wall_filter.restore(state.next().unwrap_or_default());
        Ok(())
    }
}
