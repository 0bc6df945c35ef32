//! Pressure solvers, one file each, behind the [`PressureSolver`] trait.
//!
//! A method receives the particles with fresh neighbour lists for their current positions and
//! advances them by one time step: it computes densities and pressures its own way, calls the
//! shared passes in [`crate::passes`] for what all methods have in common, and integrates with
//! [`crate::integrator::IntegratorState`]. The [`crate::Simulation`] around it does the
//! neighbour search, the blow-up checks and the statistics, identically for every method.
//!
//! To add a method: copy `wcsph.rs` (the simplest), give the type a new [`crate::Method`]
//! variant, and construct it in [`new_solver`].

mod dfsph;
mod pbf;
mod pcisph;
mod wcsph;

pub use dfsph::Dfsph;
pub use pbf::Pbf;
pub use pcisph::Pcisph;
pub use wcsph::Wcsph;

use crate::{KernelFamily, Method, Particles, SolverConfig};
use sph_kernels::MuellerKernels;
use sph_neighbors::{NeighborLists, NeighborSearch};

/// Everything a method may read or change during one step.
pub struct StepContext<'a> {
    /// The particles, to be advanced from time `t` to `t + dt`.
    pub particles: &'a mut Particles,
    /// Neighbour lists for the particles' positions at time `t`.
    pub neighbors: &'a mut NeighborLists,
    /// The neighbour search, for methods that must search again at predicted positions (PBF).
    pub search: &'a mut dyn NeighborSearch,
    /// The configuration.
    pub config: &'a SolverConfig,
    /// Kernels for the configured support radius.
    pub kernels: &'a MuellerKernels,
    /// The step's Δt.
    pub dt: f32,
    /// This process's share of a distributed fluid (`None` in one process): a method refreshes
    /// the ghosts ([`crate::Domain::refresh`]) of every field a later pass reads at neighbours.
    pub domain: Option<&'a mut dyn crate::Domain>,
    /// Particles `[0, owned)` are this process's, the rest ghosts (all of them in one process):
    /// global measures (a convergence test) sum over the owned ones, over every process.
    pub owned: usize,
}

/// What a method reports about its step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveReport {
    /// Pressure iterations used (1 for a non-iterative method; for DFSPH, both solves together).
    pub iterations: u32,
    /// The mean relative compression the solver reached (its convergence measure), if it
    /// measures one; otherwise the statistics use the densities left in the particles.
    pub density_error: Option<f32>,
}

/// A pressure solver: one way of advancing an SPH fluid by one time step.
pub trait PressureSolver: Send {
    /// The method's name as in [`Method::name`].
    fn name(&self) -> &'static str;

    /// Advances the fluid by `ctx.dt`, leaving densities, pressures and accelerations of the
    /// step in `ctx.particles`.
    fn step(&mut self, ctx: StepContext<'_>) -> SolveReport;

    /// Reorders any per-particle state the method keeps, as [`Particles::permute`] does.
    fn permute(&mut self, order: &[u32]);

    /// Multiplies any velocity the method keeps between steps by `keep` (the damped start,
    /// [`crate::Settling`], scales the particles' velocities and then this): WCSPH's leap-frog
    /// moves positions with its own `v_{n−½}`, which the particles' velocities do not reach.
    /// Default: nothing kept.
    fn scale_kept_velocities(&mut self, keep: f32) {
        let _ = keep;
    }

    /// The time-filtered pressure the walls carry with [`crate::WallPressure::Extrapolated`]
    /// ([`crate::WallPressureFilter`]), per particle in storage order; `None` when the method
    /// keeps none. Default: none.
    fn wall_pressures(&self) -> Option<&[f32]> {
        None
    }

    /// The per-particle state the method carries from one step to the next (in storage order),
    /// as flat `f32` arrays, for a checkpoint ([`crate::Checkpoint`]). Scratch arrays recomputed
    /// every step are not part of it. Default: none.
    fn save_state(&self) -> Vec<Vec<f32>> {
        Vec::new()
    }

    /// Restores what [`PressureSolver::save_state`] returned, for `n` particles; an error names
    /// what does not fit. Default: accepts only an empty state.
    fn restore_state(&mut self, state: Vec<Vec<f32>>, n: usize) -> Result<(), String> {
        let _ = n;
        if state.iter().all(Vec::is_empty) {
            Ok(())
        } else {
            Err(format!(
                "{} keeps no state between steps, but the checkpoint has {} arrays",
                self.name(),
                state.len()
            ))
        }
    }
}

/// Checks that a restored method state has `arrays` arrays of `n × width` (or zero) values.
pub(crate) fn check_state(
    method: &str,
    state: &[Vec<f32>],
    arrays: usize,
    n: usize,
    width: usize,
) -> Result<(), String> {
    if state.len() != arrays {
        return Err(format!(
            "{method} keeps {arrays} arrays between steps, the checkpoint has {}",
            state.len()
        ));
    }
    for (k, a) in state.iter().enumerate() {
        if !a.is_empty() && a.len() != n * width {
            return Err(format!(
                "{method} state array {k} has {} values, expected {} ({n} particles × {width})",
                a.len(),
                n * width
            ));
        }
    }
    Ok(())
}

/// The solver for `config.method`.
pub fn new_solver(config: &SolverConfig) -> Box<dyn PressureSolver> {
    match config.method {
        Method::Wcsph => Box::new(Wcsph::default()),
        Method::Pcisph => Box::new(Pcisph::default()),
        Method::Dfsph => Box::new(Dfsph::default()),
        Method::Pbf => Box::new(Pbf::default()),
    }
}

/// Runs `$body` with `$density` and `$gradient` bound to the kernels of `$family` for support
/// `$h` (one monomorphised copy per family, so the hot loops see concrete kernel types).
macro_rules! with_kernels {
    ($family:expr, $h:expr, |$density:ident, $gradient:ident| $body:expr) => {
        match $family {
            $crate::KernelFamily::Mueller => {
                let $density = <sph_kernels::Poly6 as sph_kernels::Kernel>::new($h);
                let $gradient = <sph_kernels::Spiky as sph_kernels::Kernel>::new($h);
                $body
            }
            $crate::KernelFamily::CubicSpline => {
                let $density = <sph_kernels::CubicSpline as sph_kernels::Kernel>::new($h);
                let $gradient = $density;
                $body
            }
            $crate::KernelFamily::WendlandC2 => {
                let $density = <sph_kernels::WendlandC2 as sph_kernels::Kernel>::new($h);
                let $gradient = $density;
                $body
            }
        }
    };
}
pub(crate) use with_kernels;

/// [`with_kernels!`] for the methods that sum the density again at predicted positions
/// (PCISPH's predicted densities and δ, PBF's constraint and λ): a correction computed with
/// `∇W` moves that sum as predicted only when `∇W` is the gradient of the density kernel, so under
/// [`crate::KernelFamily::Mueller`] these take poly6's own gradient, not spiky's. With spiky, a
/// pair pressed together at a wall barely changes its poly6 density (∇W_poly6 → 0 as r → 0)
/// while spiky pushes it apart at full strength: the solve piles up pressure that the force
/// then over-applies. On the paper's case 1 at h = 2 spacings that blew PCISPH up at every
/// Δt ≤ 1.8 ms and PBF at ≤ 1–3 ms (docs/stability/README.md); with poly6's gradient both hold
/// from 1 ms and never gain energy. DFSPH keeps the pair: it predicts the density change as
/// `Δt Σ m v_ij·∇W` with the same `∇W` it applies (consistent within its solve), and with
/// poly6's gradient it gained 11 % energy at the landing at 1 ms (measured). WCSPH keeps the
/// seed's pair, the paper's method.
macro_rules! with_consistent_kernels {
    ($family:expr, $h:expr, |$density:ident, $gradient:ident| $body:expr) => {
        match $family {
            $crate::KernelFamily::Mueller => {
                let $density = <sph_kernels::Poly6 as sph_kernels::Kernel>::new($h);
                let $gradient = $density;
                $body
            }
            other => $crate::methods::with_kernels!(other, $h, |$density, $gradient| $body),
        }
    };
}
pub(crate) use with_consistent_kernels;

/// The particle mass that puts a particle inside a cubic lattice of spacing `spacing` exactly at
/// `rest_density` with the density kernel of `family`: `m = ρ0 / Σ_j W(x_ij)` over the lattice.
///
/// `ρ0 s³` is the continuum answer, but a kernel sum over a coarse lattice is not the integral
/// (poly6 at h = 2 s over-estimates by 1 %): with `ρ0 s³` a WCSPH block would start 1 % compressed
/// and release that elastic energy as a jolt on its first steps.
pub fn rest_mass(
    family: KernelFamily,
    rest_density: f32,
    spacing: f32,
    support_radius: f32,
) -> f32 {
    let sum = with_kernels!(family, support_radius, |density, _gradient| {
        lattice_sums(&density, spacing).value
    });
    (rest_density as f64 / sum) as f32
}

/// Kernel sums over a filled cubic lattice of spacing `s` around a particle at a lattice node
/// (itself included): the prototype neighbourhood of PCISPH's δ, PBF's ε and [`rest_mass`].
pub(crate) struct LatticeSums {
    /// `Σ_j W(x_ij)`.
    pub value: f64,
    /// `Σ_j ∇W(x_ij)` (zero by symmetry, up to round-off).
    pub gradient: glam::Vec3,
    /// `Σ_j |∇W(x_ij)|²`.
    pub gradient_squared: f32,
}

pub(crate) fn lattice_sums<K: sph_kernels::Kernel>(kernel: &K, spacing: f32) -> LatticeSums {
    let n = (kernel.support() / spacing).ceil() as i32 + 1;
    let mut sums = LatticeSums {
        value: 0.0,
        gradient: glam::Vec3::ZERO,
        gradient_squared: 0.0,
    };
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let r = glam::Vec3::new(i as f32, j as f32, k as f32) * spacing;
                sums.value += kernel.value(r.length()) as f64;
                let g = kernel.gradient(r);
                sums.gradient += g;
                sums.gradient_squared += g.length_squared();
            }
        }
    }
    sums
}

/// The relaxation a closing signed sweep (DFSPH's and PBF's) applies with `gradient_kernel`,
/// given the scene's `omega`: ω scaled so that the sweep's worst mode is damped as at a support
/// of two spacings, where ω was measured. The spacing is the lattice's whose kernel sum gives
/// `mass` its `rest` density (the inverse of [`rest_mass`]).
///
/// One Jacobi sweep on the *signed* density error multiplies a Bloch mode `e^{ik·x}` of the
/// error on a filled lattice by `1 − ω μ(k)`, with `μ(k) = |Σ_r ∇W(r) sin(k·r)|² / Σ_r |∇W(r)|²`
/// (the system `J Jᵀ` of the density constraints over its diagonal; ours, derived for the
/// lattice). It diverges where `ω μ > 2`. At h = 2 spacings `μ_max` is 2.8 for the cubic
/// spline's gradient (the default family) and 3.8 for poly6's (PBF under `Mueller`): with the
/// cubic spline ω = 0.3 damps every mode (`ω μ_max` = 0.85, the worst mode's factor 0.15), 0.7
/// puts `ω μ_max` at 2.0 (the tank shook) and 1 at 2.8 (it blew up), as measured for DFSPH
/// (docs/validation.md); 0.5 (1.4) already swung the 12k tank's frames, the sweep being repeated
/// step after step through the warm start. At the paper's h = 3.9 spacings `μ_max` is 24.5 for
/// poly6's gradient (250 neighbours): PBF's unscaled ω = 0.3 (`ω μ_max` = 7.4) gained energy on
/// the paper's case 1 at every step from 2 ms (its edge 16.6 → 1.4 ms); scaled, `ω μ_max` is the
/// same at every wider support and the edge 16.1 ms. Narrower supports keep ω (the scale is
/// capped at 1: ω stays within the range the scene validated).
pub(crate) fn signed_sweep_relaxation<K: sph_kernels::Kernel, G: sph_kernels::Kernel>(
    density_kernel: &K,
    gradient_kernel: &G,
    mass: f32,
    rest: f32,
    omega: f32,
) -> f32 {
    if omega <= 0.0 {
        return 0.0;
    }
    // m = ρ0 / Σ W(s): a fixed point of s ← s (m Σ W(s) / ρ0)^⅓, which moves slowly (Σ W s³ is
    // nearly constant).
    let mut spacing = (mass / rest).cbrt();
    for _ in 0..20 {
        let sum = lattice_sums(density_kernel, spacing).value;
        let factor = ((mass as f64 * sum / rest as f64) as f32).cbrt();
        spacing *= factor;
        if (factor - 1.0).abs() < 1e-7 {
            break;
        }
    }
    let reference = worst_jacobi_mode(gradient_kernel, 0.5 * gradient_kernel.support());
    let here = worst_jacobi_mode(gradient_kernel, spacing);
    if !(reference > 0.0 && here > 0.0) {
        return omega;
    }
    let scale = (reference / here).min(1.0);
    // A support of two spacings recovered through f32 round-off keeps ω exactly.
    if (scale - 1.0).abs() < 1e-3 {
        return omega;
    }
    (omega as f64 * scale) as f32
}

/// `max_k μ(k)` of [`signed_sweep_relaxation`] over a grid of wave vectors in `[0, π/s]³`
/// (the cubic lattice's symmetry: `k_x ≥ k_y ≥ k_z` suffices).
fn worst_jacobi_mode<K: sph_kernels::Kernel>(kernel: &K, spacing: f32) -> f64 {
    let n = (kernel.support() / spacing).ceil() as i32 + 1;
    let mut stencil: Vec<([f64; 3], [f64; 3])> = Vec::new();
    let mut diagonal = 0.0;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let r = glam::Vec3::new(i as f32, j as f32, k as f32) * spacing;
                let g = kernel.gradient(r);
                if g != glam::Vec3::ZERO {
                    stencil.push(([i as f64, j as f64, k as f64], g.as_dvec3().to_array()));
                    diagonal += g.as_dvec3().length_squared();
                }
            }
        }
    }
    if diagonal == 0.0 {
        return 0.0;
    }
    const STEPS: usize = 24;
    let wave = |a: usize| std::f64::consts::PI * a as f64 / STEPS as f64;
    let mut worst: f64 = 0.0;
    for a in 0..=STEPS {
        for b in 0..=a {
            for c in 0..=b {
                let k = [wave(a), wave(b), wave(c)];
                let mut sum = [0.0; 3];
                for (r, g) in &stencil {
                    let s = (k[0] * r[0] + k[1] * r[1] + k[2] * r[2]).sin();
                    sum[0] += g[0] * s;
                    sum[1] += g[1] * s;
                    sum[2] += g[2] * s;
                }
                worst = worst.max(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]);
            }
        }
    }
    worst / diagonal
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_kernels::Kernel;

    #[test]
    fn the_sweeps_worst_mode_matches_the_measured_stability_of_the_signed_sweep() {
        // μ_max of poly6's gradient at h = 2 spacings: 3.76 (an independent scan in Python
        // over 25³ wave vectors gave 3.76 at k = (0, 0, π/2s)); at 3.9 spacings 24.5.
        let spacing = 0.05;
        let two = sph_kernels::Poly6::new(2.0 * spacing);
        let paper = sph_kernels::Poly6::new(3.9 * spacing);
        let at_two = worst_jacobi_mode(&two, spacing);
        let at_paper = worst_jacobi_mode(&paper, spacing);
        assert!((at_two - 3.76).abs() < 0.05, "{at_two}");
        assert!((at_paper - 24.5).abs() < 0.3, "{at_paper}");
        // At two spacings ω passes unchanged; at the paper's h it is scaled to the same gain.
        // The spacing is recovered from the mass `rest_mass` gives (1 % off ρ0 s³ for poly6).
        let relaxation = |kernel: &sph_kernels::Poly6, omega| {
            let mass = rest_mass(KernelFamily::Mueller, 1000.0, spacing, kernel.support());
            // Mueller's density kernel is poly6: the same kernel for the mass and the sweep.
            signed_sweep_relaxation(kernel, kernel, mass, 1000.0, omega)
        };
        assert_eq!(relaxation(&two, 0.3), 0.3);
        let scaled = relaxation(&paper, 0.3);
        assert!(
            (scaled as f64 * at_paper - 0.3 * at_two).abs() < 2e-3,
            "{scaled}"
        );
        assert_eq!(relaxation(&paper, 0.0), 0.0);
    }

    #[test]
    fn every_kernel_family_at_two_spacings_keeps_the_scenes_omega_exactly() {
        // The bundled scenes (h = 2 spacings) and every measurement of the sweeps were made
        // with ω itself: the scaling must not move them by a unit in the last place.
        for spacing in [0.01, 0.02, 0.04, 0.05] {
            let h = 2.0 * spacing;
            for family in [
                KernelFamily::Mueller,
                KernelFamily::CubicSpline,
                KernelFamily::WendlandC2,
            ] {
                let mass = rest_mass(family, 1000.0, spacing, h);
                let dfsph = with_kernels!(family, h, |density, gradient| {
                    signed_sweep_relaxation(&density, &gradient, mass, 1000.0, 0.3)
                });
                let pbf = with_consistent_kernels!(family, h, |density, gradient| {
                    signed_sweep_relaxation(&density, &gradient, mass, 1000.0, 0.3)
                });
                assert_eq!((dfsph, pbf), (0.3, 0.3), "{family:?} at {spacing}");
            }
        }
    }
}
