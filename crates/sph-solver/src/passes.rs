//! The passes every method shares: density summation, forces, reductions.
//!
//! Each pass is a rayon-parallel loop over particles that reads the neighbour lists built once
//! per step and writes only its own particle's entry, so results do not depend on the number of
//! threads or on scheduling.

use glam::{DVec3, Vec3, Vec3A, Vec4};
use rayon::prelude::*;
use sph_kernels::{Kernel, KernelLaplacian, ViscosityKernel};
use sph_neighbors::NeighborLists;

/// Smallest number of particles a parallel task handles (below it, splitting costs more).
pub(crate) const MIN_PARTICLES_PER_TASK: usize = 256;
/// Particles per chunk of a deterministic reduction.
const REDUCTION_CHUNK: usize = 4096;

/// `ρ_i = Σ_j m W(|x_i − x_j|)`, self-contribution included (Müller et al. 2003, eq. 3;
/// the seed's eq. 4), for any kernel (WCSPH uses [`sph_kernels::Poly6`]), plus the walls'
/// density map `ρ_b(x_i)` when there are density-map walls (see [`crate::WallBoundary`]).
pub fn compute_densities<K: Kernel>(
    positions: &[Vec3],
    neighbors: &NeighborLists,
    kernel: &K,
    mass: f32,
    walls: Option<&crate::WallBoundary>,
    densities: &mut [f32],
) {
    let self_weight = kernel.value_r2(0.0);
    densities
        .par_iter_mut()
        .enumerate()
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|(i, density)| {
            let x_i = positions[i];
            let mut sum = self_weight;
            for &j in neighbors.neighbors(i) {
                sum += kernel.value_r2((x_i - positions[j as usize]).length_squared());
            }
            *density = mass * sum + walls.map_or(0.0, |w| w.density(x_i));
        });
}

/// The same density summation as [`compute_densities`] (no walls), read from the squared
/// distances the neighbour search stored: valid only while the positions are the ones the lists
/// were built from. It streams `r²` contiguously instead of gathering each neighbour's
/// position, in eight independent partial sums (a fixed order, so the result is deterministic;
/// it differs from [`compute_densities`] in the last bits, by the order of the additions).
pub fn compute_densities_from_lists<K: Kernel>(
    neighbors: &NeighborLists,
    kernel: &K,
    mass: f32,
    densities: &mut [f32],
) {
    const LANES: usize = 8;
    let self_weight = kernel.value_r2(0.0);
    densities
        .par_iter_mut()
        .enumerate()
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|(i, density)| {
            let r2 = neighbors.distances_squared(i);
            let mut partial = [0.0f32; LANES];
            let mut blocks = r2.chunks_exact(LANES);
            for block in &mut blocks {
                for (sum, &r2) in partial.iter_mut().zip(block) {
                    *sum += kernel.value_r2(r2);
                }
            }
            let mut sum = self_weight;
            for &r2 in blocks.remainder() {
                sum += kernel.value_r2(r2);
            }
            let pairs = [
                partial[0] + partial[4],
                partial[1] + partial[5],
                partial[2] + partial[6],
                partial[3] + partial[7],
            ];
            sum += (pairs[0] + pairs[2]) + (pairs[1] + pairs[3]);
            *density = mass * sum;
        });
}

/// Inputs of the WCSPH force pass, with `G` the pressure-gradient kernel.
pub struct ForceInputs<'a, G: Kernel> {
    /// Positions.
    pub positions: &'a [Vec3],
    /// Velocities (used by viscosity).
    pub velocities: &'a [Vec3],
    /// Densities.
    pub densities: &'a [f32],
    /// `p_i / ρ_i²` per particle.
    pub pressure_terms: &'a [f32],
    /// Neighbour lists of this step.
    pub neighbors: &'a NeighborLists,
    /// The pressure-gradient kernel (the density kernel's own gradient for an
    /// energy-consistent scheme, see [`crate::KernelFamily`]).
    pub gradient_kernel: G,
    /// The viscosity kernel (its Laplacian).
    pub viscosity_kernel: ViscosityKernel,
    /// Particle mass.
    pub mass: f32,
    /// Dynamic viscosity μ.
    pub viscosity: f32,
    /// Gravity.
    pub gravity: Vec3,
}

/// Reused buffers of the WCSPH force pass: what it reads of each neighbour, packed into two
/// 16-byte records (`[x, y, z, p/ρ²]` and `[v_x, v_y, v_z, 1/ρ]`), so that a neighbour costs two
/// aligned loads instead of four scattered ones, and `1/ρ_j` a multiplication, not a division.
#[derive(Debug, Default, Clone)]
pub struct ForceScratch {
    position_term: Vec<Vec4>,
    velocity_inv_density: Vec<Vec4>,
}

impl ForceScratch {
    /// Bytes held on the heap.
    pub fn heap_bytes(&self) -> usize {
        (self.position_term.capacity() + self.velocity_inv_density.capacity()) * 16
    }
}

/// Pressure, viscosity and gravity accelerations of every particle.
///
/// Pressure, the symmetric form of Monaghan 1992 (the seed's eq. 5 divided by `m_i`):
/// `a_i^p = −Σ_j m (p_i/ρ_i² + p_j/ρ_j²) ∇W(x_ij)`, with the gradient kernel of the scene's
/// [`crate::KernelFamily`] (spiky in the seed's Müller pair).
///
/// Viscosity, Müller et al. 2003 eq. 14 divided by `ρ_i` (their eq. 8 gives `a = f/ρ`):
/// `a_i^v = (μ/ρ_i) Σ_j m (v_j − v_i)/ρ_j ∇²W_visc(r_ij)`.
///
/// Both pair terms are antisymmetric in `i, j`, so total momentum is conserved. The seed's eq. 6
/// has a leading minus sign: with `∇²W_visc ≥ 0` that would *accelerate* relative motion and
/// create energy; the sign here makes every pair's relative velocity decay. The seed's eq. 3
/// (`a = f/ρ`) applies to force densities like eq. 14, not to the force of its eq. 5 (`a = F/m`).
pub fn wcsph_accelerations<G: Kernel>(
    inputs: &ForceInputs<'_, G>,
    scratch: &mut ForceScratch,
    accelerations: &mut [Vec3],
) {
    let n = inputs.positions.len();
    scratch.position_term.resize(n, Vec4::ZERO);
    scratch.velocity_inv_density.resize(n, Vec4::ZERO);
    scratch
        .position_term
        .par_iter_mut()
        .zip(scratch.velocity_inv_density.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|(i, (a, b))| {
            *a = inputs.positions[i].extend(inputs.pressure_terms[i]);
            *b = inputs.velocities[i].extend(1.0 / inputs.densities[i]);
        });
    if inputs.viscosity != 0.0 {
        accelerations_impl::<true, G>(inputs, scratch, accelerations);
    } else {
        accelerations_impl::<false, G>(inputs, scratch, accelerations);
    }
}

fn accelerations_impl<const VISCOSITY: bool, G: Kernel>(
    inputs: &ForceInputs<'_, G>,
    scratch: &ForceScratch,
    accelerations: &mut [Vec3],
) {
    let ForceInputs {
        neighbors,
        gradient_kernel,
        viscosity_kernel: visc,
        mass,
        viscosity,
        gravity,
        ..
    } = *inputs;
    let (position_term, velocity_inv_density) =
        (&scratch.position_term, &scratch.velocity_inv_density);
    let h = gradient_kernel.support();
    accelerations
        .par_iter_mut()
        .enumerate()
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|(i, acceleration)| {
            let own = position_term[i];
            let x_i = Vec3A::from_vec4(own);
            let term_i = own.w;
            let own_velocity = velocity_inv_density[i];
            let v_i = Vec3A::from_vec4(own_velocity);
            let mut pressure = Vec3A::ZERO;
            let mut friction = Vec3A::ZERO;
            for &j in neighbors.neighbors(i) {
                let j = j as usize;
                let other = position_term[j];
                let x_ij = x_i - Vec3A::from_vec4(other);
                let r = x_ij.length();
                if r <= 0.0 || r >= h {
                    continue; // coincident particles exert no pressure force (direction undefined)
                }
                pressure += x_ij * ((term_i + other.w) * (gradient_kernel.derivative(r) / r));
                if VISCOSITY {
                    let v_j = velocity_inv_density[j];
                    friction += (Vec3A::from_vec4(v_j) - v_i) * (visc.laplacian(r) * v_j.w);
                }
            }
            let mut a = Vec3A::from(gravity) - pressure * mass;
            if VISCOSITY {
                a += friction * (viscosity * mass * own_velocity.w);
            }
            *acceleration = a.into();
        });
}

/// A sum of `f64` terms that is exact in fixed point, so that its value does not depend on the
/// order of the terms: not on the thread count, the storage order of the particles, nor on how
/// they are split between ranks of a distributed run (whose partial sums add up to the same
/// bits). Each term is truncated once to a multiple of 2⁻⁶⁴ and held in an `i128`: the sum is
/// exact while its magnitude stays below 2⁶³ ≈ 9.2·10¹⁸ (10⁸ particles at 10⁴ each would be
/// 10¹²), with a resolution of 5·10⁻²⁰ per term. Terms must be below 2³¹ ≈ 2.1·10⁹ in magnitude
/// (a kinetic-energy term |v|² that large is a blow-up's 46 km/s); a non-finite or larger term,
/// or an overflow, makes the sum invalid: its value is then NaN.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FixedSum {
    units: i128,
    invalid: bool,
}

impl FixedSum {
    /// 2⁶⁴: units per 1.
    const SCALE: f64 = 18_446_744_073_709_551_616.0;

    /// The sum of the single term `x`.
    #[inline]
    pub fn of(x: f64) -> Self {
        let (units, fits) = units(x);
        Self {
            units,
            invalid: !fits,
        }
    }

    /// The sum of the single whole-number term `count`, exactly.
    pub fn of_count(count: u64) -> Self {
        Self {
            units: (count as i128) << 64,
            invalid: false,
        }
    }

    /// The value of the sum (NaN when invalid).
    pub fn value(self) -> f64 {
        if self.invalid {
            f64::NAN
        } else {
            self.units as f64 / Self::SCALE
        }
    }

    /// The sum as 17 bytes (little-endian units, then the invalid flag), for exchanging partial
    /// sums between processes.
    pub fn to_bytes(self) -> [u8; 17] {
        let mut bytes = [0u8; 17];
        bytes[..16].copy_from_slice(&self.units.to_le_bytes());
        bytes[16] = self.invalid as u8;
        bytes
    }

    /// The sum [`FixedSum::to_bytes`] wrote.
    pub fn from_bytes(bytes: [u8; 17]) -> Self {
        let mut units = [0u8; 16];
        units.copy_from_slice(&bytes[..16]);
        Self {
            units: i128::from_le_bytes(units),
            invalid: bytes[16] != 0,
        }
    }
}

/// `x·2⁶⁴` truncated (as two 32-bit halves, each with a native f64 → i64 conversion: a direct
/// f64 → i128 conversion is a software routine, measured at 3× the cost of the whole statistics
/// pass; `scaled − whole` is exact), and whether `x` is in range, |x| < 2³¹. In range, 2³² terms
/// add up to less than 2¹²⁷: a sum of fewer terms cannot overflow.
#[inline(always)]
fn units(x: f64) -> (i128, bool) {
    const TWO_32: f64 = 4_294_967_296.0;
    let scaled = x * TWO_32;
    if scaled.abs() < 2_147_483_648.0 * TWO_32 {
        let whole = scaled as i64;
        let fraction = ((scaled - whole as f64) * TWO_32) as i64;
        (((whole as i128) << 32) + fraction as i128, true)
    } else {
        (0, false) // NaN lands here too
    }
}

impl std::ops::Add for FixedSum {
    type Output = FixedSum;
    #[inline]
    fn add(self, other: FixedSum) -> FixedSum {
        let (units, overflow) = self.units.overflowing_add(other.units);
        FixedSum {
            units,
            invalid: self.invalid || other.invalid || overflow,
        }
    }
}

impl std::iter::Sum for FixedSum {
    fn sum<I: Iterator<Item = FixedSum>>(iter: I) -> FixedSum {
        iter.fold(FixedSum::default(), |a, b| a + b)
    }
}

/// `Σ f(i)` for `i` in `0..n` as [`FixedSum`]s, `K` sums at once, in parallel: the same bits for
/// any thread count and any order.
pub fn fixed_sums<const K: usize, F>(n: usize, f: F) -> [FixedSum; K]
where
    F: Fn(usize) -> [f64; K] + Sync,
{
    // Plain i128 additions (no overflow can occur below 2³² in-range terms, see `units`), in a
    // local accumulator per chunk (a rayon `fold` moving the accumulator per element measured
    // 4× slower).
    let (units, fits) = (0..n.div_ceil(REDUCTION_CHUNK))
        .into_par_iter()
        .map(|chunk| {
            let mut sums = [0i128; K];
            let mut fits = true;
            for i in chunk * REDUCTION_CHUNK..((chunk + 1) * REDUCTION_CHUNK).min(n) {
                let terms = f(i);
                for k in 0..K {
                    let (u, ok) = units(terms[k]);
                    sums[k] += u;
                    fits &= ok;
                }
            }
            (sums, fits)
        })
        .reduce(
            || ([0i128; K], true),
            |(a, fa), (b, fb)| (std::array::from_fn(|k| a[k] + b[k]), fa && fb),
        );
    debug_assert!(n < 1 << 32);
    units.map(|units| FixedSum {
        units,
        invalid: !fits,
    })
}

/// Kinetic energy, potential energy and momentum of particles of equal mass as exact sums
/// ([`FixedSum`]), so that the partial sums of several parts of a fluid add up to the same bits
/// as one sum over all of it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EnergySums {
    /// `Σ |v|²`, `Σ −g·x`, `Σ v` (x, y, z).
    pub sums: [FixedSum; 5],
}

impl EnergySums {
    /// The sums over `positions` and `velocities`.
    pub fn of(positions: &[Vec3], velocities: &[Vec3], gravity: Vec3) -> Self {
        let g = gravity.as_dvec3();
        Self {
            sums: fixed_sums(positions.len(), |i| {
                let v = velocities[i].as_dvec3();
                [
                    v.length_squared(),
                    -g.dot(positions[i].as_dvec3()),
                    v.x,
                    v.y,
                    v.z,
                ]
            }),
        }
    }

    /// Kinetic energy, potential energy and momentum for particles of `mass`.
    pub fn finish(&self, mass: f32) -> (f64, f64, DVec3) {
        let [speed2, height, px, py, pz] = self.sums.map(FixedSum::value);
        let m = mass as f64;
        (0.5 * m * speed2, m * height, m * DVec3::new(px, py, pz))
    }
}

/// Viscosity (Müller et al. 2003, eq. 14, as in [`wcsph_accelerations`]) plus gravity: the
/// accelerations every pressure-projection method applies before solving for pressure.
///
/// The pair distances come from the lists' stored r² (the kernel needs only `r`, not the
/// direction), so the particles must still be at the positions the lists were built from.
#[allow(clippy::too_many_arguments)]
pub fn non_pressure_accelerations(
    velocities: &[Vec3],
    densities: &[f32],
    neighbors: &NeighborLists,
    kernel: &ViscosityKernel,
    mass: f32,
    viscosity: f32,
    gravity: Vec3,
    accelerations: &mut [Vec3],
) {
    if viscosity == 0.0 {
        accelerations.par_iter_mut().for_each(|a| *a = gravity);
        return;
    }
    accelerations
        .par_iter_mut()
        .enumerate()
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|(i, acceleration)| {
            let v_i = velocities[i];
            let mut friction = Vec3::ZERO;
            for (&j, &r2) in neighbors
                .neighbors(i)
                .iter()
                .zip(neighbors.distances_squared(i))
            {
                let j = j as usize;
                let r = r2.sqrt();
                friction += (velocities[j] - v_i) * (kernel.laplacian(r) / densities[j]);
            }
            *acceleration = gravity + friction * (viscosity * mass / densities[i]);
        });
}

/// Adds the viscosity of `config.viscosity_model` when it is not
/// [`crate::ViscosityModel::MuellerLaplacian`]
/// (which the force passes fuse into their own loops): Morris et al. 1997's laminar term or
/// Monaghan 1992's artificial viscosity (see [`crate::ViscosityModel`]), with `gradient_kernel`
/// for `∇W_ij` and the pair distances from `positions` (so PBF can call it after its
/// projection has moved the particles off the positions the lists were built from). Every pair
/// term is antisymmetric in `i, j` and removes relative velocity along the pair, so momentum is
/// conserved and energy only lost.
/// The scene's μ, particle mass and (for the artificial term) the equation of state's speed of
/// sound come from `config`.
pub fn add_viscosity<G: Kernel>(
    config: &crate::SolverConfig,
    positions: &[Vec3],
    velocities: &[Vec3],
    densities: &[f32],
    neighbors: &NeighborLists,
    gradient_kernel: &G,
    accelerations: &mut [Vec3],
) {
    let (model, mass, viscosity) = (
        config.viscosity_model,
        config.particle_mass,
        config.viscosity,
    );
    let sound_speed = config.eos.sound_speed(config.rest_density);
    let smoothing = 0.5 * gradient_kernel.support();
    let eta2 = 0.01 * smoothing * smoothing;
    let pair = match model {
        crate::ViscosityModel::MuellerLaplacian => return,
        crate::ViscosityModel::Laminar if viscosity == 0.0 => return,
        // (μ_i + μ_j) = 2μ; the sum is over m (x_ij·∇W)/(ρ_i ρ_j (r² + η²)) v_ij.
        crate::ViscosityModel::Laminar => 2.0 * viscosity,
        // α c h_s: Π_ij = −(α c h_s) (v_ij·x_ij) / (ρ̄ (r² + η²)).
        crate::ViscosityModel::Artificial { alpha } => alpha * sound_speed * smoothing,
    };
    let laminar = matches!(model, crate::ViscosityModel::Laminar);
    accelerations
        .par_iter_mut()
        .enumerate()
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|(i, acceleration)| {
            let (x_i, v_i, rho_i) = (positions[i], velocities[i], densities[i]);
            let mut sum = Vec3::ZERO;
            for &j in neighbors.neighbors(i) {
                let j = j as usize;
                let x_ij = x_i - positions[j];
                let r2 = x_ij.length_squared();
                let v_ij = v_i - velocities[j];
                let r = r2.sqrt();
                if r <= 0.0 {
                    continue;
                }
                // ∇W_ij = W'(r) x_ij / r.
                let slope = gradient_kernel.derivative(r) / r;
                if laminar {
                    // m (μ_i + μ_j)/(ρ_i ρ_j) (x_ij·∇W_ij)/(r² + η²) v_ij, x_ij·∇W = W' r.
                    sum += v_ij * (slope * r2 / (rho_i * densities[j] * (r2 + eta2)));
                } else {
                    let approach = v_ij.dot(x_ij);
                    if approach < 0.0 {
                        // −m Π_ij ∇W_ij with Π_ij = −(α c h_s) approach / (ρ̄ (r² + η²)).
                        let mean_density = 0.5 * (rho_i + densities[j]);
                        sum += x_ij * (slope * approach / (mean_density * (r2 + eta2)));
                    }
                }
            }
            *acceleration += sum * (mass * pair);
        });
}

/// Symmetric pressure accelerations `a_i = −Σ_j m (p_i/ρ_i² + p_j/ρ_j²) ∇W_ij` from the
/// per-particle terms `p/ρ²` (Monaghan 1992), for any gradient kernel.
pub fn pressure_accelerations<K: Kernel>(
    positions: &[Vec3],
    pressure_terms: &[f32],
    neighbors: &NeighborLists,
    kernel: &K,
    mass: f32,
    accelerations: &mut [Vec3],
) {
    accelerations
        .par_iter_mut()
        .enumerate()
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|(i, acceleration)| {
            let x_i = positions[i];
            let term_i = pressure_terms[i];
            let mut sum = Vec3::ZERO;
            for &j in neighbors.neighbors(i) {
                let j = j as usize;
                sum += kernel.gradient(x_i - positions[j]) * (term_i + pressure_terms[j]);
            }
            *acceleration = -sum * mass;
        });
}

/// Adds the walls' density `ρ_b(x_i)` to every particle's density and keeps the walls'
/// [`crate::WallSample`] at `x_i` (`∇ρ_b`, and the hydrostatic moment when the walls extrapolate
/// their pressure) in `samples`, for passes at the same positions (one boundary query per
/// particle and step).
pub fn add_wall_density(
    positions: &[Vec3],
    walls: &crate::WallBoundary,
    densities: &mut [f32],
    samples: &mut Vec<crate::WallSample>,
) {
    samples.resize(positions.len(), crate::WallSample::default());
    densities
        .par_iter_mut()
        .zip(samples.par_iter_mut())
        .zip(positions.par_iter())
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|((rho, sample), &x)| {
            *sample = walls.sample(x);
            *rho += sample.density;
        });
}

/// Adds the walls' pressure force ([`crate::WallBoundary::pressure_acceleration`]) from the
/// samples kept by [`add_wall_density`] at the current positions.
pub fn add_kept_wall_pressure(
    walls: &crate::WallBoundary,
    samples: &[crate::WallSample],
    pressures: &[f32],
    densities: &[f32],
    accelerations: &mut [Vec3],
) {
    accelerations
        .par_iter_mut()
        .zip(samples.par_iter())
        .zip(pressures.par_iter().zip(densities.par_iter()))
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|((a, sample), (&p, &rho))| {
            if p != 0.0 {
                *a += walls.pressure_acceleration(sample, p, rho);
            }
        });
}

/// Adds the walls' pressure force ([`crate::WallBoundary::pressure_acceleration`], Akinci et
/// al. 2012, eq. 10, or Adami et al. 2012's extrapolated form, with the boundary particles
/// integrated out) to every particle's acceleration, every particle's density taken as
/// `density` (PCISPH's ρ0 in the denominators).
pub fn add_wall_pressure(
    positions: &[Vec3],
    pressures: &[f32],
    density: f32,
    walls: &crate::WallBoundary,
    accelerations: &mut [Vec3],
) {
    accelerations
        .par_iter_mut()
        .zip(positions.par_iter())
        .zip(pressures.par_iter())
        .with_min_len(MIN_PARTICLES_PER_TASK)
        .for_each(|((a, &x), &p)| {
            if p != 0.0 {
                *a += walls.pressure_acceleration(&walls.sample(x), p, density);
            }
        });
}

#[cfg(test)]
mod tests {
    use super::FixedSum;

    fn terms() -> Vec<f64> {
        // Magnitudes from 1e-12 to 1e9, both signs.
        (0..5000)
            .map(|i| {
                let t = i as f64 * 0.618_033_988_75;
                (t.sin() * 10f64.powi(i % 22 - 12)) * if i % 3 == 0 { -1.0 } else { 1.0 }
            })
            .collect()
    }

    #[test]
    fn fixed_sums_do_not_depend_on_order_or_grouping() {
        let terms = terms();
        let forward: FixedSum = terms.iter().map(|&x| FixedSum::of(x)).sum();
        let backward: FixedSum = terms.iter().rev().map(|&x| FixedSum::of(x)).sum();
        let halves = terms[..1234]
            .iter()
            .map(|&x| FixedSum::of(x))
            .sum::<FixedSum>()
            + terms[1234..]
                .iter()
                .map(|&x| FixedSum::of(x))
                .sum::<FixedSum>();
        assert_eq!(forward, backward);
        assert_eq!(forward, halves);
        assert_eq!(FixedSum::from_bytes(forward.to_bytes()), forward);
        // A plain f64 sum in the two orders differs in the last bits; the fixed sum is within
        // the f64 sum's own rounding of both.
        let plain: f64 = terms.iter().sum();
        assert!((forward.value() - plain).abs() <= 1e-6 * plain.abs());
    }

    #[test]
    fn fixed_sums_are_exact_to_their_resolution_and_refuse_what_does_not_fit() {
        for x in [0.0, 1.0, -1.0, 0.1, -2.5e-7, 12345.678, -2.0e9] {
            let err = (FixedSum::of(x).value() - x).abs();
            assert!(err <= x.abs() * 1e-15 + 1e-18, "{x}: off by {err}");
        }
        assert_eq!(FixedSum::of_count(7).value(), 7.0);
        assert!(FixedSum::of(f64::NAN).value().is_nan());
        assert!(FixedSum::of(f64::INFINITY).value().is_nan());
        assert!(FixedSum::of(3.0e9).value().is_nan(), "beyond 2³¹");
        assert!(
            super::fixed_sums(3, |i| [1.0, if i == 1 { 1e10 } else { 0.0 }])[1]
                .value()
                .is_nan()
        );
        assert_eq!(super::fixed_sums(3, |i| [i as f64])[0].value(), 3.0);
    }
}
