//! Time integration of positions and velocities from accelerations, with the container applied.

use crate::{BoxContainer, Integrator, Particles, passes::MIN_PARTICLES_PER_TASK};
use glam::Vec3;
use rayon::prelude::*;

/// What an integrator remembers between steps (leap-frog's staggered velocities).
#[derive(Clone, Debug, Default)]
pub struct IntegratorState {
    /// `v_{n−½}` for leap-frog; empty until its first step.
    half_velocities: Vec<Vec3>,
}

impl IntegratorState {
    /// Keeps the remembered per-particle state aligned with a particle reordering.
    pub fn permute(&mut self, order: &[u32]) {
        if !self.half_velocities.is_empty() {
            crate::particles::permute_vec(&mut self.half_velocities, order);
        }
    }

    /// Multiplies the remembered velocities (leap-frog's `v_{n−½}`) by `keep`.
    pub fn scale_velocities(&mut self, keep: f32) {
        self.half_velocities.par_iter_mut().for_each(|v| *v *= keep);
    }

    /// The remembered per-particle state as flat `f32`s (`v_{n−½}` as x, y, z per particle;
    /// empty when there is none), for a checkpoint.
    pub fn save(&self) -> Vec<f32> {
        self.half_velocities
            .iter()
            .flat_map(|v| v.to_array())
            .collect()
    }

    /// Restores what [`IntegratorState::save`] returned (its length must be a multiple of 3).
    pub fn restore(&mut self, values: &[f32]) {
        self.half_velocities = values
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
    }

    /// Advances `particles` by `dt` using their `accelerations`, then resolves wall contacts.
    pub fn advance(
        &mut self,
        integrator: Integrator,
        particles: &mut Particles,
        dt: f32,
        container: Option<&BoxContainer>,
    ) {
        let Particles {
            positions,
            velocities,
            accelerations,
            ..
        } = particles;
        let accelerations = &*accelerations;
        let resolve = |x: &mut Vec3, v: &mut Vec3| {
            if let Some(c) = container {
                c.resolve(x, v)
            } else {
                0
            }
        };
        match integrator {
            Integrator::ForwardEuler => {
                positions
                    .par_iter_mut()
                    .zip(velocities.par_iter_mut())
                    .zip(accelerations.par_iter())
                    .with_min_len(MIN_PARTICLES_PER_TASK)
                    .for_each(|((x, v), a)| {
                        *x += *v * dt;
                        *v += *a * dt;
                        resolve(x, v);
                    });
            }
            Integrator::SymplecticEuler => {
                symplectic_euler_slices(positions, velocities, accelerations, dt, container)
            }
            Integrator::LeapFrog => {
                let first = self.half_velocities.len() != positions.len();
                if first {
                    // v_{−½} chosen so that v_{½} = v_0 + ½ Δt a_0.
                    self.half_velocities.clear();
                    self.half_velocities.extend(
                        velocities
                            .iter()
                            .zip(accelerations.iter())
                            .map(|(v, a)| *v - *a * (0.5 * dt)),
                    );
                }
                positions
                    .par_iter_mut()
                    .zip(velocities.par_iter_mut())
                    .zip(self.half_velocities.par_iter_mut())
                    .zip(accelerations.par_iter())
                    .with_min_len(MIN_PARTICLES_PER_TASK)
                    .for_each(|(((x, v), half), a)| {
                        *half += *a * dt;
                        *x += *half * dt;
                        *v = *half + *a * (0.5 * dt);
                        let contacts = resolve(x, half);
                        if let (true, Some(c)) = (contacts != 0, container) {
                            c.respond(v, contacts);
                        }
                    });
            }
        }
    }
}

/// `v ← v + Δt a`, then `x ← x + Δt v`, then the walls: the integrator of the pressure-projection
/// methods (and of WCSPH with [`Integrator::SymplecticEuler`]).
pub fn symplectic_euler(particles: &mut Particles, dt: f32, container: Option<&BoxContainer>) {
    let Particles {
        positions,
        velocities,
        accelerations,
        ..
    } = particles;
    symplectic_euler_slices(positions, velocities, accelerations, dt, container);
}

fn symplectic_euler_slices(
    positions: &mut [Vec3],
    velocities: &mut [Vec3],
    accelerations: &[Vec3],
    dt: f32,
    container: Option<&BoxContainer>,
) {
    positions
        .par_iter_mut()
        .zip(velocities.par_iter_mut())
        .zip(accelerations.par_iter())
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|((x, v), a)| {
            *v += *a * dt;
            *x += *v * dt;
            if let Some(c) = container {
                c.resolve(x, v);
            }
        });
}
