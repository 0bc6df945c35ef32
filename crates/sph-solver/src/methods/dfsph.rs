//! Divergence-free SPH: Bender & Koschier 2015, "Divergence-Free Smoothed Particle Hydrodynamics"
//! (SCA '15), and 2017, "Divergence-Free SPH for Incompressible and Viscous Fluids" (IEEE TVCG).
//!
//! One step (2017, Alg. 1, with the divergence solve moved to the start of the step, where the
//! fresh densities and factors of the new positions are available — the same sequence):
//! densities and the factors `α_i = ρ_i / (|Σ_j m ∇W_ij|² + Σ_j |m ∇W_ij|²)` (eq. 11) →
//! divergence-free solve (§3.2: `κ^v_i = (Dρ_i/Dt) α_i / Δt`, only compression counted) →
//! viscosity + gravity → constant-density solve (§3.1: `κ_i = (ρ*_i − ρ0) α_i / Δt²`, with the
//! predicted density `ρ*_i = ρ_i + Δt Σ_j m (v_i − v_j)·∇W_ij`, only compression counted) →
//! positions from the corrected velocities. Both solves update velocities by
//! `v_i −= Δt Σ_j m (κ_i/ρ_i + κ_j/ρ_j) ∇W_ij` (eq. 9). Kernel: the cubic spline for density and
//! gradient. Each iteration predicts, checks the mean error, and applies the increment it
//! computed whether or not the check passed (2017, Alg. 2 and 3, as SPlisHSPlasH): the
//! divergence solve corrects at least once a step, the density solve at least `min_iterations`
//! times.
//! Until 2026-12-21 the loop stopped before applying the increment of the passing check; at
//! rest the divergence solve then never acted (its 1 % per step is never reached) and the
//! resting tank moved at 0.15 √(gH), its pressure pulsing ±40 % from frame to frame
//! (docs/validation.md, "DFSPH's solve loop").
//!
//! Warm start (§4, in SPlisHSPlasH's form): each solve begins by applying a share of the
//! stiffness it summed last step (half, as SPlisHSPlasH; for the divergence solve the share is
//! `solver: (dfsph_divergence_warm_start)`, ½ by default, below), but only
//! where the prediction *before* the warm start is compressed (density solve: `ρ*_i > ρ0`;
//! divergence solve: `Dρ_i/Dt > 0`). The solve corrects only
//! compression, so a push applied to a particle that is separating could never be taken back:
//! the first warm start here applied half the last κ to every particle and gained 48 % energy
//! in 0.3 s on the 27,000-particle dam break at Δt = 0.67 ms; with the compression test its
//! energy peaks 0.09 % above the start there (issue 14's bound: 0.5 %).
//! `solver: (warm_start_bound: B)` also bounds it by `B` first Jacobi increments of the
//! compression the particle has now (the default from 2026-12-15 to 2026-12-20, with B = 4):
//! that held a resting tank between walls at Δt = 4 ms (0.08–0.09 m/s instead of 0.26–0.27,
//! with the loop before 2026-12-21), but it cuts the warm start wherever a particle carries
//! more pressure than its present compression would give, the interior of every column, and
//! costs 25–55 % more iterations on the dam breaks of issue 14 item 7 (9.9 instead of 8.0 a
//! step at 59k, 20.4 instead of 13.1 at 118k, with the old loop; docs/performance.md). A larger
//! share than ½ cuts iterations further (6.2 at 0.7, old loop) but shakes the resting tank.
//! `κ` here is `p/ρ` (a pressure over density, independent of Δt), so an adaptive step needs no
//! rescaling.
//! The divergence solve's share (session 13, an option): with SPlisHSPlasH's ½ its stiffness
//! is mostly rebuilt every step, and the density solve then carries most of a column's weight
//! in iterations; carried at 0.9 it holds a steady share of the pressure from step to step (a
//! leaky running sum), which cut the iterations on SPlisHSPlasH's DamBreakModel from 9.3 /
//! 10.6 to 5.9 / 8.7 a step at 59k / 118k without energy gain, but the carried stiffness moves
//! the flow (SPHERIC Test 2's heights 35 % further from the experiment), so ½ stays the
//! default. At 1 (a running sum, never leaked) the stiffness carried into the falling cube's
//! impact gained 4.4 % energy; the density solve's share above ½ shakes the resting tank
//! (docs/performance.md, "DFSPH's divergence warm start").
//!
//! Closing signed sweep (`solver: (dfsph_signed_sweep: ω)`, 0.3 by default, ours, not Bender &
//! Koschier's): once the density solve's loop ends (converged, or at `max_iterations`, so the
//! count reported can be `max_iterations + 1`), one more Jacobi increment on the signed
//! predicted error `ρ*_i − ρ0`, relaxed by ω, with each particle's summed κ kept ≥ 0 (IISPH's
//! relaxed Jacobi and clamp, Ihmsen et al. 2014). The compression-only loop never takes back
//! an over-correction; at rest that was the step-to-step noise that kept the resting tank at
//! 3.4–5.5 % of √(gH) at DFSPH's step, 1.4–1.75 % with the sweep (docs/validation.md). ω is the
//! relaxation at a support of two spacings; wider supports scale it down so that the sweep's
//! worst lattice mode is damped alike (`super::signed_sweep_relaxation`, session 11). The error
//! the solve reports is its last check's, before the sweep (which can only lower stiffness
//! where a particle is predicted under-dense and raise it where it is compressed).
//!
//! The `pressures` written are the physical pressure of the step, `p_i = ρ_i (κ_i + κ^v_i)` with
//! both solves' summed stiffnesses, warm start included (`p/ρ² = κ/ρ`: eq. 9 against the
//! symmetric pressure force). Kernels: the scene's [`crate::KernelFamily`] (the cubic spline by
//! default).

use super::{PressureSolver, SolveReport, StepContext, with_kernels};
use crate::Field;
use crate::domain::refresh;
use crate::particles::permute_vec;
use crate::passes::{self, MIN_PARTICLES_PER_TASK};
use crate::{WallBoundary, WallSample};
use glam::Vec3;
use rayon::prelude::*;
use sph_kernels::Kernel;
use sph_neighbors::NeighborLists;

/// The DFSPH method: factors, the summed stiffnesses of the last solves (the warm start and the
/// reported pressure) and scratch arrays.
#[derive(Debug, Default)]
pub struct Dfsph {
    alpha: Vec<f32>,
    kappa: Vec<f32>,
    kappa_sums: StiffnessSums,
    source: Vec<f32>,
    /// `κ_j/ρ_j` of the stiffnesses being applied (one division per particle, not per pair).
    kappa_over_density: Vec<f32>,
    accelerations: Vec<Vec3>,
    /// The walls at each particle (empty without them).
    wall_samples: Vec<WallSample>,
    /// `p̄` of the extrapolated wall pressure (empty unless the scene asks for it).
    wall_filter: crate::WallPressureFilter,
    /// `∇W_ij` for every entry of the neighbour lists, computed once per step: positions do not
    /// change during the solves, and every iteration needs each gradient twice.
    gradients: Vec<Vec3>,
    walls: Option<Option<WallBoundary>>,
    /// ω of the closing signed sweep, scaled to the lattice (built on the first step).
    sweep_relaxation: Option<f32>,
}

/// Each solve's stiffness summed over its iterations this step (the warm start of the next
/// step and the reported pressure).
#[derive(Debug, Default)]
struct StiffnessSums {
    density: Vec<f32>,
    divergence: Vec<f32>,
}

impl StiffnessSums {
    /// The divergence solve's sums or the density solve's.
    fn of(&mut self, divergence: bool) -> &mut Vec<f32> {
        if divergence {
            &mut self.divergence
        } else {
            &mut self.density
        }
    }
}

/// What the solves read and never change within a step.
struct Fluid<'a> {
    positions: &'a [Vec3],
    densities: &'a [f32],
    neighbors: &'a NeighborLists,
    /// `∇W_ij`, in the order of the neighbour lists.
    gradients: &'a [Vec3],
    mass: f32,
    /// Empty, or the walls per particle: they act as static neighbours.
    wall_samples: &'a [WallSample],
}

impl Fluid<'_> {
    /// `Σ_j m (v_i − v_j)·∇W_ij + v_i·∇ρ_b`: the SPH rate of density change of particle `i`.
    #[inline]
    fn density_rate(&self, i: usize, velocities: &[Vec3]) -> f32 {
        let v_i = velocities[i];
        let mut rate = 0.0;
        for (&j, g) in self.neighbors.neighbors(i).iter().zip(self.gradients_of(i)) {
            rate += (v_i - velocities[j as usize]).dot(*g);
        }
        let wall = self
            .wall_samples
            .get(i)
            .map_or(0.0, |w| v_i.dot(w.gradient));
        rate * self.mass + wall
    }

    /// What a solve corrects at particle `i`: the divergence solve its rate of compression
    /// `max(Dρ_i/Dt, 0)` (zero for particles with too few neighbours, which are not corrected),
    /// the density solve its predicted compression `max(ρ_i + Δt Dρ_i/Dt − ρ0, 0)`.
    #[inline]
    fn source(&self, i: usize, velocities: &[Vec3], divergence: bool, rest: f32, dt: f32) -> f32 {
        if divergence && self.neighbors.neighbors(i).len() < 12 {
            return 0.0;
        }
        self.signed_error(i, velocities, divergence, rest, dt)
            .max(0.0)
    }

    /// [`Fluid::source`] without the clamp at zero: the signed rate of density change, or the
    /// signed predicted density error `ρ_i + Δt Dρ_i/Dt − ρ0`.
    #[inline]
    fn signed_error(
        &self,
        i: usize,
        velocities: &[Vec3],
        divergence: bool,
        rest: f32,
        dt: f32,
    ) -> f32 {
        let rate = self.density_rate(i, velocities);
        if divergence {
            rate
        } else {
            self.densities[i] + dt * rate - rest
        }
    }

    /// The gradients `∇W_ij` of particle `i`'s neighbours.
    #[inline]
    fn gradients_of(&self, i: usize) -> &[Vec3] {
        let offsets = self.neighbors.offsets();
        &self.gradients[offsets[i] as usize..offsets[i + 1] as usize]
    }

    /// [`Fluid::apply_kappa`] in a distributed run: ghosts get their owners' κ first and their
    /// owners' velocities after (a no-op on one process).
    fn apply_kappa_everywhere(
        &self,
        kappa: &mut [f32],
        scaled: &mut Vec<f32>,
        dt: f32,
        velocities: &mut [Vec3],
        domain: &mut Option<&mut dyn crate::Domain>,
    ) {
        refresh(domain, Field::Scalars(kappa));
        self.apply_kappa(kappa, scaled, dt, velocities);
        refresh(domain, Field::Vectors(velocities));
    }

    /// `v_i −= Δt (Σ_j m (κ_i/ρ_i + κ_j/ρ_j) ∇W_ij + (κ_i/ρ_i) ∇ρ_b)` for every particle (Jacobi).
    fn apply_kappa(&self, kappa: &[f32], scaled: &mut Vec<f32>, dt: f32, velocities: &mut [Vec3]) {
        scaled.resize(kappa.len(), 0.0);
        scaled
            .par_iter_mut()
            .zip(kappa.par_iter().zip(self.densities.par_iter()))
            .with_min_len(MIN_PARTICLES_PER_TASK)
            .for_each(|(s, (k, rho))| *s = k / rho);
        let scaled = &*scaled;
        velocities
            .par_iter_mut()
            .enumerate()
            .with_min_len(MIN_PARTICLES_PER_TASK)
            .for_each(|(i, v)| {
                let k_i = scaled[i];
                let mut sum = Vec3::ZERO;
                for (&j, g) in self.neighbors.neighbors(i).iter().zip(self.gradients_of(i)) {
                    sum += *g * (k_i + scaled[j as usize]);
                }
                let wall = self
                    .wall_samples
                    .get(i)
                    .map_or(Vec3::ZERO, |w| w.gradient * k_i);
                *v -= (sum * self.mass + wall) * dt;
            });
    }
}

/// The share of the last step's summed stiffness the density solve starts from (SPlisHSPlasH's
/// 0.5; 0.7 left the 1500-particle tank at 0.01 % moving at 0.046 √(gH) instead of 0.017 with
/// the loop before 2026-12-21; with the loop and the sweep of session 10, 0.55 / 0.6 / 0.7 at
/// the defaults: 1.4 / 4 / 20 % of √(gH) in the medians at 1500). The divergence solve's share
/// is `PressureSolverSettings::dfsph_divergence_warm_start`.
const DENSITY_WARM_START_SHARE: f32 = 0.5;

/// One solve's parameters.
struct Solve {
    divergence: bool,
    /// ω of the closing signed sweep (0: none; the density solve only).
    signed_sweep: f32,
    warm_start: bool,
    /// The share of the last step's summed stiffness the warm start applies.
    warm_start_share: f32,
    warm_start_bound: Option<f32>,
    tolerance: f32,
    min_iterations: u32,
    max_iterations: u32,
}

impl Dfsph {
    /// Applies `self.kappa` to `velocities` ([`Fluid::apply_kappa_everywhere`]).
    fn apply_kappa_everywhere(
        &mut self,
        fluid: &Fluid<'_>,
        dt: f32,
        velocities: &mut [Vec3],
        domain: &mut Option<&mut dyn crate::Domain>,
    ) {
        fluid.apply_kappa_everywhere(
            &mut self.kappa,
            &mut self.kappa_over_density,
            dt,
            velocities,
            domain,
        );
    }

    /// Iterates one of the two solves on `velocities`; returns (iterations, the mean error of
    /// the last check, made before that iteration's increment was applied and not re-measured
    /// after it).
    /// Distributed, ghosts' κ are refreshed before every velocity update and ghosts'
    /// velocities after it, and the error is the mean over the owned particles of every process.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        fluid: &Fluid<'_>,
        velocities: &mut [Vec3],
        rest: f32,
        dt: f32,
        solve: Solve,
        domain: &mut Option<&mut dyn crate::Domain>,
        owned: usize,
    ) -> (u32, f32) {
        let n = fluid.positions.len();
        self.kappa.resize(n, 0.0);
        self.source.resize(n, 0.0);
        let scale = if solve.divergence {
            1.0 / dt
        } else {
            1.0 / (dt * dt)
        };
        let sums = self.kappa_sums.of(solve.divergence);
        if solve.warm_start && sums.len() == n {
            // Warm start: a share of last step's summed κ, where the prediction is compressed.
            let velocities_now = &*velocities;
            let alpha = &self.alpha;
            sums.par_iter_mut()
                .zip(self.kappa.par_iter_mut())
                .enumerate()
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|(i, (sum, kappa))| {
                    let source = fluid.source(i, velocities_now, solve.divergence, rest, dt);
                    let warm = solve.warm_start_share * *sum;
                    *kappa = match solve.warm_start_bound {
                        _ if source <= 0.0 => 0.0,
                        None => warm,
                        Some(bound) => warm.min(bound * source * scale * alpha[i]),
                    };
                    *sum = *kappa;
                });
            self.apply_kappa_everywhere(fluid, dt, velocities, domain);
        } else {
            sums.clear();
            sums.resize(n, 0.0);
        }
        let mut iterations = 0;
        let mut error = 0.0;
        while iterations < solve.max_iterations.max(1) {
            iterations += 1;
            let alpha = &self.alpha;
            let velocities_now = &*velocities;
            self.kappa
                .par_iter_mut()
                .zip(self.source.par_iter_mut())
                .enumerate()
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|(i, (kappa, source))| {
                    *source = fluid.source(i, velocities_now, solve.divergence, rest, dt);
                    *kappa = *source * scale * alpha[i];
                });
            let source = &self.source;
            let (sum, count) = crate::domain::owned_sum(domain, owned, |i| source[i] as f64);
            error = (sum / (count * rest as f64)) as f32 * if solve.divergence { dt } else { 1.0 };
            // The increment just computed is applied even when this check passes (Bender &
            // Koschier 2017, Alg. 2 and 3; SPlisHSPlasH): a solve whose first check passes
            // still corrects once. Stopping before it (as this loop did until 2026-12-21)
            // left the divergence solve idle at rest, where its 1 % per step is never
            // reached, and the resting tank moving at 0.15 √(gH) instead of 0.03.
            let converged = iterations >= solve.min_iterations && error < solve.tolerance;
            let sums = self.kappa_sums.of(solve.divergence);
            sums.par_iter_mut()
                .zip(self.kappa.par_iter())
                .for_each(|(s, k)| *s += *k);
            self.apply_kappa_everywhere(fluid, dt, velocities, domain);
            if converged {
                break;
            }
        }
        if solve.signed_sweep > 0.0 {
            // The closing signed sweep (`PressureSolverSettings::dfsph_signed_sweep`): the
            // loop corrects compression only, so where its last increment over-corrected a
            // particle (now predicted under-dense) the excess stiffness stays until the next
            // step; at rest that one-sided correction is a step-to-step noise (the velocity
            // autocorrelation at one step was −0.19). One Jacobi increment on the signed
            // error, relaxed by ω (0.3 by default; IISPH relaxes by 0.5, which swings the 12k
            // tank here, and 1 diverges), takes part of it back wherever the particle still
            // carries stiffness: the summed κ stays ≥ 0, so no particle is pulled (no
            // tension, as in the loop). Counted as an iteration (a prediction and a velocity
            // update).
            iterations += 1;
            let alpha = &self.alpha;
            let velocities_now = &*velocities;
            let omega = solve.signed_sweep;
            let sums = self.kappa_sums.of(solve.divergence);
            self.kappa
                .par_iter_mut()
                .zip(sums.par_iter_mut())
                .enumerate()
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|(i, (kappa, sum))| {
                    let error = fluid.signed_error(i, velocities_now, solve.divergence, rest, dt);
                    *kappa = (omega * error * scale * alpha[i]).max(-*sum);
                    *sum += *kappa;
                });
            self.apply_kappa_everywhere(fluid, dt, velocities, domain);
        }
        (iterations, error)
    }
}

/// `∇W_ij` for every entry of the neighbour lists, in parallel over blocks of particles (each
/// block writes its own contiguous range of the flat array).
fn cache_gradients<G: Kernel>(
    positions: &[Vec3],
    neighbors: &NeighborLists,
    kernel: &G,
    gradients: &mut Vec<Vec3>,
) {
    const BLOCK: usize = 512;
    let offsets = neighbors.offsets();
    gradients.resize(neighbors.total(), Vec3::ZERO);
    let mut blocks = Vec::with_capacity(positions.len().div_ceil(BLOCK));
    let mut rest: &mut [Vec3] = gradients;
    for start in (0..positions.len()).step_by(BLOCK) {
        let end = (start + BLOCK).min(positions.len());
        let len = (offsets[end] - offsets[start]) as usize;
        let (block, tail) = rest.split_at_mut(len);
        blocks.push((start..end, block));
        rest = tail;
    }
    blocks.into_par_iter().for_each(|(particles, block)| {
        let base = offsets[particles.start] as usize;
        for i in particles {
            let x_i = positions[i];
            let start = offsets[i] as usize - base;
            let mine = &mut block[start..start + neighbors.neighbors(i).len()];
            for (g, &j) in mine.iter_mut().zip(neighbors.neighbors(i)) {
                *g = kernel.gradient(x_i - positions[j as usize]);
            }
        }
    });
}

impl PressureSolver for Dfsph {
    fn name(&self) -> &'static str {
        "dfsph"
    }

    fn step(&mut self, ctx: StepContext<'_>) -> SolveReport {
        let (family, h) = (ctx.config.kernel, ctx.config.support_radius);
        with_kernels!(family, h, |density, gradient| self
            .step_with(ctx, &density, &gradient))
    }

    fn wall_pressures(&self) -> Option<&[f32]> {
        let values = self.wall_filter.values();
        (!values.is_empty()).then_some(values)
    }

    fn permute(&mut self, order: &[u32]) {
        for sums in [
            &mut self.kappa_sums.density,
            &mut self.kappa_sums.divergence,
        ] {
            if sums.len() == order.len() {
                permute_vec(sums, order);
            }
        }
        self.wall_filter.permute(order);
    }

    fn save_state(&self) -> Vec<Vec<f32>> {
        // The summed stiffnesses of the last step's two solves: the warm start of the next.
        // And the extrapolated wall pressure's filtered pressure.
        vec![
            self.kappa_sums.density.clone(),
            self.kappa_sums.divergence.clone(),
            self.wall_filter.save(),
        ]
    }

    fn restore_state(&mut self, mut state: Vec<Vec<f32>>, n: usize) -> Result<(), String> {
        // Checkpoints written before the wall filter existed hold the two sums alone.
        if state.len() == 2 {
            state.push(Vec::new());
        }
        super::check_state(self.name(), &state, 3, n, 1)?;
        let mut state = state.into_iter();
        self.kappa_sums.density = state.next().unwrap_or_default();
        self.kappa_sums.divergence = state.next().unwrap_or_default();
        self.wall_filter.restore(state.next().unwrap_or_default());
        Ok(())
    }
}

impl Dfsph {
    /// One step with `kernel` for densities and the walls, `gradient_kernel` for every `∇W_ij`.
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
        let mass = config.particle_mass;
        let rest = config.rest_density;
        let settings = config.solver;

        // The walls' density and gradient are added together below (the gradient is kept).
        passes::compute_densities_from_lists(neighbors, kernel, mass, &mut particles.densities);
        self.wall_samples.clear();
        // Taken out for the step (the solves borrow `self`), put back at its end.
        let walls_kept = self
            .walls
            .take()
            .unwrap_or_else(|| WallBoundary::for_config(config, kernel, kernel));
        let walls = walls_kept.as_ref();
        if let Some(walls) = walls {
            passes::add_wall_density(
                &particles.positions,
                walls,
                &mut particles.densities,
                &mut self.wall_samples,
            );
        }
        // κ_j/ρ_j and the viscosity read neighbours' densities.
        refresh(&mut domain, Field::Scalars(&mut particles.densities));
        cache_gradients(
            &particles.positions,
            neighbors,
            gradient_kernel,
            &mut self.gradients,
        );
        self.alpha.resize(n, 0.0);
        {
            let densities = &particles.densities;
            let wall_samples = &self.wall_samples;
            let gradients = &self.gradients;
            let offsets = neighbors.offsets();
            self.alpha
                .par_iter_mut()
                .enumerate()
                .with_min_len(MIN_PARTICLES_PER_TASK)
                .for_each(|(i, alpha)| {
                    let mut sum = wall_samples.get(i).map_or(Vec3::ZERO, |w| w.gradient);
                    let mut sum_sq = 0.0;
                    let mine = &gradients[offsets[i] as usize..offsets[i + 1] as usize];
                    for g in mine {
                        let g = *g * mass;
                        sum += g;
                        sum_sq += g.length_squared();
                    }
                    let denominator = sum.length_squared() + sum_sq;
                    // A particle with (almost) no neighbours gets no correction (SPlisHSPlasH's 1e-6 cut).
                    *alpha = if denominator > 1e-6 {
                        densities[i] / denominator
                    } else {
                        0.0
                    };
                });
        }

        let wall_samples = std::mem::take(&mut self.wall_samples);
        let gradients = std::mem::take(&mut self.gradients);
        let (div_iterations, density_iterations, error) = {
            let fluid = Fluid {
                positions: &particles.positions,
                densities: &particles.densities,
                neighbors,
                gradients: &gradients,
                mass,
                wall_samples: &wall_samples,
            };
            let divergence = Solve {
                divergence: true,
                signed_sweep: 0.0,
                warm_start: settings.warm_start,
                warm_start_share: settings.dfsph_divergence_warm_start,
                warm_start_bound: settings.warm_start_bound,
                tolerance: settings.divergence_tolerance,
                min_iterations: 1,
                max_iterations: settings.max_iterations,
            };
            let (div_iterations, _) = self.solve(
                &fluid,
                &mut particles.velocities,
                rest,
                dt,
                divergence,
                &mut domain,
                owned,
            );

            self.accelerations.resize(n, Vec3::ZERO);
            passes::non_pressure_accelerations(
                &particles.velocities,
                fluid.densities,
                neighbors,
                &kernels.viscosity,
                mass,
                config.viscosity_model.mueller_viscosity(config.viscosity),
                config.gravity,
                &mut self.accelerations,
            );
            passes::add_viscosity(
                config,
                fluid.positions,
                &particles.velocities,
                fluid.densities,
                neighbors,
                gradient_kernel,
                &mut self.accelerations,
            );
            if let Some(walls) = walls {
                // The extrapolated wall pressure's load reads the filtered pressure of the
                // steps before: it does not depend on this step's κ, a force like gravity.
                self.wall_filter.add_accelerations(
                    walls,
                    &wall_samples,
                    fluid.densities,
                    &mut self.accelerations,
                );
            }
            particles
                .velocities
                .par_iter_mut()
                .zip(self.accelerations.par_iter())
                .for_each(|(v, a)| *v += *a * dt);
            // Ghosts' accelerations came from incomplete neighbourhoods.
            refresh(&mut domain, Field::Vectors(&mut particles.velocities));

            let signed_sweep = *self.sweep_relaxation.get_or_insert_with(|| {
                super::signed_sweep_relaxation(
                    kernel,
                    gradient_kernel,
                    mass,
                    rest,
                    settings.dfsph_signed_sweep,
                )
            });
            let density = Solve {
                divergence: false,
                signed_sweep,
                warm_start: settings.warm_start,
                warm_start_share: DENSITY_WARM_START_SHARE,
                warm_start_bound: settings.warm_start_bound,
                tolerance: settings.tolerance,
                min_iterations: settings.min_iterations,
                max_iterations: settings.max_iterations,
            };
            let (density_iterations, error) = self.solve(
                &fluid,
                &mut particles.velocities,
                rest,
                dt,
                density,
                &mut domain,
                owned,
            );
            (div_iterations, density_iterations, error)
        };
        self.wall_samples = wall_samples;
        self.gradients = gradients;

        // Positions from the divergence-free, density-corrected velocities; then the walls.
        let container = config.container.as_ref();
        particles
            .positions
            .par_iter_mut()
            .zip(particles.velocities.par_iter_mut())
            .with_min_len(MIN_PARTICLES_PER_TASK)
            .for_each(|(x, v)| {
                *x += *v * dt;
                if let Some(c) = container {
                    c.resolve(x, v);
                }
            });
        // p/ρ² = κ/ρ (eq. 9 vs. the symmetric pressure force): report p = κ ρ, with κ the
        // stiffness both solves applied this step, warm starts included.
        particles
            .pressures
            .par_iter_mut()
            .zip(self.kappa_sums.density.par_iter())
            .zip(self.kappa_sums.divergence.par_iter())
            .zip(particles.densities.par_iter())
            .for_each(|(((p, k), k_v), rho)| *p = (k + k_v) * rho);
        if let Some(filter_time) = walls_kept.as_ref().and_then(WallBoundary::filter_time) {
            self.wall_filter
                .update(&particles.pressures, dt, filter_time);
        }
        self.walls = Some(walls_kept);
        particles.accelerations.copy_from_slice(&self.accelerations);
        SolveReport {
            iterations: div_iterations + density_iterations,
            density_error: Some(error),
        }
    }
}
