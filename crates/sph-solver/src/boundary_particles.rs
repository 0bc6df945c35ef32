//! Boundaries made of particles (Akinci et al. 2012): solids sampled by static particles, each
//! with a boundary volume, that add density and pressure force to the fluid next to them.
//!
//! Akinci et al. 2012 give a boundary particle `b` the "mass" `Ψ_b = ρ0 V_b` (eq. 5) and add
//! `Σ_b Ψ_b W(x_i − x_b)` to a fluid particle's density (eq. 6) and `−Σ_b Ψ_b (p_i/ρ_i²) ∇W`
//! to its acceleration (eq. 10). Their `V_b = 1 / Σ_k W_bk` (eq. 4) corrects an irregular,
//! single-layer sampling of a surface for its own unevenness. We sample solids differently, on
//! the fluid's rest lattice and as deep as the kernel reaches (`⌈h/s⌉` layers behind every
//! face), so that a solid looks to the fluid exactly like fluid at rest: eq. 4 is then taken
//! over the *whole* lattice the solid's particles lie on, `V_b = 1 / Σ_{k ∈ lattice} W(x_b −
//! x_k)` (the cell volume corrected for the kernel's lattice sum, the same correction as
//! [`crate::rest_mass`]), and a fluid block sampled at rest density starts at rest density next
//! to walls and obstacles too. (Eq. 4 over the sampled particles only would count the surface
//! layer of a thick solid twice.) Edges and corners are exact, unlike the density maps' product rule, at the
//! cost of a neighbour loop over boundary particles per query.
//!
//! The queries run against a static grid of cells of edge `h`; cells with no boundary particle
//! within reach are marked, so that a particle in the bulk pays one lookup.

use crate::{BoxContainer, Obstacle};
use glam::{IVec3, Vec3};
use sph_kernels::Kernel;

const TABLE_SAMPLES: usize = 1024;
/// Most grid cells: a larger bounding box gets coarser cells (still ≥ h, still correct).
const MAX_CELLS: usize = 1 << 24;

/// Static boundary particles with their volumes, and a grid to find them.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryParticles {
    /// Positions, sorted by grid cell.
    positions: Vec<Vec3>,
    /// `Ψ_b = ρ0 V_b` per particle, in the same order.
    psi: Vec<f32>,
    support: f32,
    origin: Vec3,
    inv_cell: f32,
    dims: IVec3,
    /// `cell_start[c]..cell_start[c + 1]` are the particles of cell `c`.
    cell_start: Vec<u32>,
    /// True where some boundary particle lies in the cell or one of its 26 neighbours.
    near: Vec<bool>,
    inv_table_step: f32,
    /// `W(r)` of the density kernel at `r = k h / TABLE_SAMPLES`.
    value_table: Vec<f32>,
    /// `W'(r)` (≤ 0) of the gradient kernel at the same radii.
    slope_table: Vec<f32>,
}

/// Samples of a solid on a lattice: `(position, lattice spacing per axis)` pairs.
pub type Samples = Vec<(Vec3, Vec3)>;

/// `Σ_k W(x_k)` over the lattice of spacings `cell` around a node (the node included).
fn lattice_sum<K: Kernel>(kernel: &K, cell: Vec3) -> f64 {
    let n = (kernel.support() / cell).ceil().as_ivec3() + 1;
    let mut sum = 0.0f64;
    for k in -n.z..=n.z {
        for j in -n.y..=n.y {
            for i in -n.x..=n.x {
                let offset = Vec3::new(i as f32, j as f32, k as f32) * cell;
                sum += kernel.value(offset.length()) as f64;
            }
        }
    }
    sum
}

/// Cells of `[lo, hi]` per axis for a spacing close to `spacing`: `(count, actual spacing)`.
fn axis_cells(lo: f32, hi: f32, spacing: f32) -> (i32, f32) {
    let n = ((hi - lo) / spacing).round().max(1.0) as i32;
    (n, (hi - lo) / n as f32)
}

/// The six walls of `container` as `layers` lattice layers of particles beyond each wall,
/// including the edges and corners. The lattice follows the box: its spacing per axis is the
/// box's extent divided by a whole number of cells close to `spacing`.
pub fn sample_walls(container: &BoxContainer, spacing: f32, layers: i32) -> Samples {
    let cells: [(i32, f32); 3] =
        [0, 1, 2].map(|a| axis_cells(container.min[a], container.max[a], spacing));
    let cell = Vec3::new(cells[0].1, cells[1].1, cells[2].1);
    let mut out = Vec::new();
    for k in -layers..cells[2].0 + layers {
        for j in -layers..cells[1].0 + layers {
            for i in -layers..cells[0].0 + layers {
                let index = [i, j, k];
                let inside = (0..3).all(|a| index[a] >= 0 && index[a] < cells[a].0);
                if !inside {
                    let p = Vec3::from_array(
                        [0, 1, 2].map(|a| container.min[a] + (index[a] as f32 + 0.5) * cells[a].1),
                    );
                    out.push((p, cell));
                }
            }
        }
    }
    out
}

/// A solid box as lattice particles inside it, down to `layers` layers below its faces (the
/// whole box when it is thinner than that).
pub fn sample_obstacle(obstacle: &Obstacle, spacing: f32, layers: i32) -> Samples {
    let cells: [(i32, f32); 3] =
        [0, 1, 2].map(|a| axis_cells(obstacle.min[a], obstacle.max[a], spacing));
    let cell = Vec3::new(cells[0].1, cells[1].1, cells[2].1);
    let mut out = Vec::new();
    for k in 0..cells[2].0 {
        for j in 0..cells[1].0 {
            for i in 0..cells[0].0 {
                let index = [i, j, k];
                let depth = (0..3)
                    .map(|a| index[a].min(cells[a].0 - 1 - index[a]))
                    .min()
                    .unwrap_or(0);
                if depth < layers {
                    let p = Vec3::from_array(
                        [0, 1, 2].map(|a| obstacle.min[a] + (index[a] as f32 + 0.5) * cells[a].1),
                    );
                    out.push((p, cell));
                }
            }
        }
    }
    out
}

impl BoundaryParticles {
    /// Boundary particles at the `samples`' positions with `Ψ_b = ρ0 V_b`, `V_b` from the
    /// lattice they lie on; densities from `density_kernel`, pressure forces from
    /// `gradient_kernel` (both of the same support).
    pub fn new<D: Kernel, G: Kernel>(
        samples: &[(Vec3, Vec3)],
        density_kernel: &D,
        gradient_kernel: &G,
        rest_density: f32,
    ) -> Self {
        let h = density_kernel.support();
        let (lo, hi) = samples.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)),
        );
        let (lo, hi) = if samples.is_empty() {
            (Vec3::ZERO, Vec3::ZERO)
        } else {
            (lo - Vec3::splat(h), hi + Vec3::splat(h))
        };
        let mut cell = h;
        let dims_for = |cell: f32| ((hi - lo) / cell).ceil().as_ivec3().max(IVec3::ONE);
        while dims_for(cell).as_i64vec3().element_product() as usize > MAX_CELLS {
            cell *= 1.25;
        }
        let dims = dims_for(cell);
        let cell_count = dims.as_i64vec3().element_product() as usize;
        let inv_cell = 1.0 / cell;
        let cell_of = |p: Vec3| -> usize {
            let c = ((p - lo) * inv_cell)
                .as_ivec3()
                .clamp(IVec3::ZERO, dims - 1);
            (c.x + dims.x * (c.y + dims.y * c.z)) as usize
        };

        // Counting sort by cell, stable: deterministic order within a cell.
        let mut cell_start = vec![0u32; cell_count + 1];
        for (p, _) in samples {
            cell_start[cell_of(*p) + 1] += 1;
        }
        for c in 0..cell_count {
            cell_start[c + 1] += cell_start[c];
        }
        let mut next = cell_start.clone();
        let mut positions = vec![Vec3::ZERO; samples.len()];
        let mut psi = vec![0.0; samples.len()];
        let mut last: Option<(Vec3, f32)> = None; // samples come in runs of one lattice
        for (p, cell) in samples {
            let psi_b = match last {
                Some((c, psi_b)) if c == *cell => psi_b,
                _ => {
                    let psi_b = (rest_density as f64 / lattice_sum(density_kernel, *cell)) as f32;
                    last = Some((*cell, psi_b));
                    psi_b
                }
            };
            let slot = &mut next[cell_of(*p)];
            positions[*slot as usize] = *p;
            psi[*slot as usize] = psi_b;
            *slot += 1;
        }

        let mut near = vec![false; cell_count];
        for z in 0..dims.z {
            for y in 0..dims.y {
                for x in 0..dims.x {
                    let c = (x + dims.x * (y + dims.y * z)) as usize;
                    if cell_start[c] == cell_start[c + 1] {
                        continue;
                    }
                    for dz in (z - 1).max(0)..=(z + 1).min(dims.z - 1) {
                        for dy in (y - 1).max(0)..=(y + 1).min(dims.y - 1) {
                            for dx in (x - 1).max(0)..=(x + 1).min(dims.x - 1) {
                                near[(dx + dims.x * (dy + dims.y * dz)) as usize] = true;
                            }
                        }
                    }
                }
            }
        }

        let radius = |k: usize| h * k as f32 / TABLE_SAMPLES as f32;
        let value_table = (0..=TABLE_SAMPLES + 1)
            .map(|k| density_kernel.value(radius(k).min(h)))
            .collect();
        let slope_table = (0..=TABLE_SAMPLES + 1)
            .map(|k| {
                // W'(r) from the gradient along x; at r = 0 take the limit from a small radius.
                let r = radius(k).clamp(1e-4 * h, h);
                gradient_kernel.gradient(Vec3::new(r, 0.0, 0.0)).x
            })
            .collect();
        Self {
            positions,
            psi,
            support: h,
            origin: lo,
            inv_cell,
            dims,
            cell_start,
            near,
            inv_table_step: TABLE_SAMPLES as f32 / h,
            value_table,
            slope_table,
        }
    }

    /// Number of boundary particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The boundary particles' positions (sorted by grid cell, not in sampling order).
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// `Ψ_b = ρ0 V_b` of each particle, in the order of [`BoundaryParticles::positions`].
    pub fn psi(&self) -> &[f32] {
        &self.psi
    }

    /// Bytes held on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.positions.capacity() * std::mem::size_of::<Vec3>()
            + (self.psi.capacity() + self.value_table.capacity() + self.slope_table.capacity()) * 4
            + self.cell_start.capacity() * 4
            + self.near.capacity()
    }

    /// `ρ_b(x) = Σ_b Ψ_b W(x − x_b)` and `∇ρ_b(x) = Σ_b Ψ_b ∇W(x − x_b)` (pointing into the
    /// solid), Akinci et al. 2012 eqs. 6 and 10.
    #[inline]
    pub fn at(&self, x: Vec3) -> (f32, Vec3) {
        let (density, gradient, _) = self.sums(x, None);
        (density, gradient)
    }

    /// [`BoundaryParticles::at`] and the hydrostatic moment `Σ_b Ψ_b (g·(x_b − x)) ∇W(x − x_b)`
    /// for `gravity` g: with it, wall pressures extrapolated as `p_b = p + ρ0 g·(x_b − x)` give
    /// the pressure force `−(2p ∇ρ_b + ρ0 moment)/ρ²` (Adami et al. 2012, see
    /// [`crate::WallPressure::Extrapolated`]).
    #[inline]
    pub fn with_moment(&self, x: Vec3, gravity: Vec3) -> (f32, Vec3, Vec3) {
        self.sums(x, Some(gravity))
    }

    #[inline]
    fn sums(&self, x: Vec3, gravity: Option<Vec3>) -> (f32, Vec3, Vec3) {
        let nothing = (0.0, Vec3::ZERO, Vec3::ZERO);
        let local = (x - self.origin) * self.inv_cell;
        let c = local.floor().as_ivec3();
        if c.cmplt(IVec3::ZERO).any() || c.cmpge(self.dims).any() {
            return nothing;
        }
        if !self.near[(c.x + self.dims.x * (c.y + self.dims.y * c.z)) as usize] {
            return nothing;
        }
        let h2 = self.support * self.support;
        let lo = (c - 1).max(IVec3::ZERO);
        let hi = (c + 1).min(self.dims - 1);
        let mut density = 0.0;
        let mut gradient = Vec3::ZERO;
        let mut moment = Vec3::ZERO;
        for z in lo.z..=hi.z {
            for y in lo.y..=hi.y {
                // The cells of one x-row are contiguous in storage.
                let row = self.dims.x * (y + self.dims.y * z);
                let start = self.cell_start[(row + lo.x) as usize] as usize;
                let end = self.cell_start[(row + hi.x + 1) as usize] as usize;
                for b in start..end {
                    let d = x - self.positions[b];
                    let r2 = d.length_squared();
                    if r2 >= h2 {
                        continue;
                    }
                    let r = r2.sqrt();
                    let t = r * self.inv_table_step;
                    let k = (t as usize).min(TABLE_SAMPLES);
                    let f = t - k as f32;
                    let lerp = |table: &[f32]| table[k] + (table[k + 1] - table[k]) * f;
                    let psi = self.psi[b];
                    density += psi * lerp(&self.value_table);
                    if r > 0.0 {
                        let term = d * (psi * lerp(&self.slope_table) / r);
                        gradient += term;
                        if let Some(g) = gravity {
                            // x_b − x = −d.
                            moment -= term * g.dot(d);
                        }
                    }
                }
            }
        }
        (density, gradient, moment)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_kernels::{CubicSpline, Poly6, Spiky};

    #[test]
    fn a_particle_wall_matches_the_full_lattice_it_continues() {
        // Fluid lattice inside a box + boundary particles outside = a full lattice everywhere:
        // at a corner, on an edge, next to a face and in the bulk.
        let s = 0.1f32;
        let kernel = CubicSpline::new(2.0 * s);
        let container = BoxContainer::new(Vec3::ZERO, Vec3::splat(1.0));
        let walls = sample_walls(&container, s, 2);
        // Fluid particles of mass m = ρ0 / Σ_lattice W, as the solver gives them.
        let rest_density = 1000.0;
        let boundary = BoundaryParticles::new(&walls, &kernel, &kernel, rest_density);
        let mass = rest_density as f64 / lattice_sum(&kernel, Vec3::splat(s));
        let lattice = |x: Vec3, only_inside: bool| {
            let mut sum = 0.0f64;
            for i in -3..13 {
                for j in -3..13 {
                    for k in -3..13 {
                        let p = (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * s;
                        if !only_inside || container.contains(p) {
                            sum += kernel.value((x - p).length()) as f64;
                        }
                    }
                }
            }
            sum * mass
        };
        for x in [
            Vec3::splat(0.05),
            Vec3::new(0.05, 0.05, 0.45),
            Vec3::new(0.05, 0.45, 0.45),
            Vec3::splat(0.45),
        ] {
            let full = lattice(x, false);
            let (rho_b, _) = boundary.at(x);
            let combined = lattice(x, true) + rho_b as f64;
            assert!(
                (combined / full - 1.0).abs() < 1e-4,
                "at {x}: fluid + boundary {combined} vs full lattice {full}"
            );
        }
        assert_eq!(
            boundary.at(Vec3::splat(0.5)).0,
            0.0,
            "bulk: nothing in reach"
        );
    }

    #[test]
    fn the_gradient_is_the_derivative_of_the_density_and_points_into_the_solid() {
        let s = 0.05f32;
        let h = 2.0 * s;
        let poly6 = Poly6::new(h);
        let obstacle = Obstacle {
            min: Vec3::new(0.4, 0.0, 0.4),
            max: Vec3::new(0.6, 0.2, 0.6),
        };
        let samples = sample_obstacle(&obstacle, s, 2);
        assert_eq!(samples.len(), 4 * 4 * 4, "a thin box is filled completely");
        let boundary = BoundaryParticles::new(&samples, &poly6, &poly6, 1000.0);
        for x in [Vec3::new(0.5, 0.23, 0.5), Vec3::new(0.37, 0.1, 0.52)] {
            let e = 1e-3f32;
            let (_, g) = boundary.at(x);
            for axis in 0..3 {
                let step = Vec3::AXES[axis] * e;
                let numeric = (boundary.at(x + step).0 - boundary.at(x - step).0) / (2.0 * e);
                assert!(
                    (numeric - g[axis]).abs() < 2e-2 * g.length(),
                    "at {x} axis {axis}: {numeric} vs {}",
                    g[axis]
                );
            }
            let towards = Vec3::new(0.5, 0.1, 0.5) - x;
            assert!(g.dot(towards) > 0.0, "∇ρ_b points into the solid: {g}");
        }
        // Spiky for the force: same direction, another magnitude.
        let mixed = BoundaryParticles::new(&samples, &poly6, &Spiky::new(h), 1000.0);
        assert!(mixed.at(Vec3::new(0.5, 0.23, 0.5)).1.y < 0.0);
    }

    #[test]
    fn thick_obstacles_keep_only_the_layers_the_kernel_reaches() {
        let obstacle = Obstacle {
            min: Vec3::ZERO,
            max: Vec3::splat(1.0),
        };
        let samples = sample_obstacle(&obstacle, 0.1, 2);
        assert_eq!(samples.len(), 1000 - 6 * 6 * 6);
        assert!(
            samples
                .iter()
                .all(|(_, cell)| (*cell - 0.1).abs().max_element() < 1e-6)
        );
        // 10 × 5 × 3 cells, one layer around them.
        let container = BoxContainer::new(Vec3::ZERO, Vec3::new(1.0, 0.5, 0.3));
        let walls = sample_walls(&container, 0.1, 1);
        assert_eq!(walls.len(), 12 * 7 * 5 - 10 * 5 * 3);
    }
}
