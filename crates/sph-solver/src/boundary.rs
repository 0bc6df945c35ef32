//! Solid boundaries: the contribution of the box's walls and of obstacles to every nearby
//! particle's density and pressure force. [`WallBoundary`] combines the walls' density maps
//! (this file) and boundary particles ([`crate::BoundaryParticles`], for obstacles and for
//! walls made of particles); every method sees only its [`WallBoundary::at`].
//!
//! The density maps compute the walls' contribution analytically instead of with particles.
//!
//! A wall filled with material at rest contributes to a nearby particle's density a function
//! `Φ(d)` of its distance `d` to the wall only (see `wall_sums` for the exact definition: Akinci
//! et al. 2012's boundary particles on the fluid's rest lattice, summed in the wall's plane).
//! This is the idea of Koschier & Bender 2017's density maps, exact for planar walls and cheap:
//! a particle next to a wall sees a full neighbourhood, so it is neither under-dense (sucked to
//! the wall or piled against it) nor needs projecting. Its gradient gives the wall's pressure
//! force `a_i = −(p_i/ρ_i²) ∇ρ_b(x_i)` (Akinci et al. 2012, eq. 10). Both are tabulated once per
//! kernel (512 samples, linear interpolation); edges and corners combine the walls as described
//! on `DensityMaps::at`. The projection of [`crate::BoxContainer`] stays as the last line of
//! defence.

use crate::boundary_particles::{Samples, sample_obstacle, sample_walls};
use crate::{BoundaryParticles, BoxContainer, SolverConfig, WallModel};
use glam::Vec3;
use sph_kernels::Kernel;

const SAMPLES: usize = 512;

/// Everything solid that acts on the fluid besides the projection: the box's walls (as density
/// maps or as particles) and the obstacles (as particles).
#[derive(Clone, Debug, PartialEq)]
pub struct WallBoundary {
    maps: Option<DensityMaps>,
    particles: Option<BoundaryParticles>,
}

/// The six walls of a box as density and density-gradient maps.
#[derive(Clone, Debug, PartialEq)]
struct DensityMaps {
    min: Vec3,
    max: Vec3,
    support: f32,
    rest_density: f32,
    inv_step: f32,
    /// Φ of the density kernel at d = k h / SAMPLES.
    density: Vec<f32>,
    /// Φ' of the gradient kernel at the same distances (≤ 0).
    slope: Vec<f32>,
    /// Which walls' share of the gradient [`DensityMaps::at`] returns, in [`Face`] order (all
    /// six for the solver; one for a force probe on one wall).
    faces: [bool; 6],
}

/// One of the six walls of the container box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// The wall at `min.x`.
    MinX,
    /// The wall at `max.x`.
    MaxX,
    /// The wall at `min.y`.
    MinY,
    /// The wall at `max.y`.
    MaxY,
    /// The wall at `min.z`.
    MinZ,
    /// The wall at `max.z`.
    MaxZ,
}

impl Face {
    /// All six, in the order of their index.
    pub const ALL: [Face; 6] = [
        Face::MinX,
        Face::MaxX,
        Face::MinY,
        Face::MaxY,
        Face::MinZ,
        Face::MaxZ,
    ];

    /// The axis the wall is normal to (0, 1, 2 for x, y, z).
    pub fn axis(self) -> usize {
        self.index() / 2
    }

    /// True for the wall at the box's upper corner on its axis.
    pub fn is_upper(self) -> bool {
        self.index() % 2 == 1
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// A solid the fluid pushes on: one obstacle (by its index in the container's list) or one wall.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solid {
    /// `container.obstacles[k]`.
    Obstacle(usize),
    /// One wall of the container box.
    Wall(Face),
}

/// `(Φ(d), Φ'(d))`: the density the wall gives a particle at distance `d` from it, and its
/// derivative along the wall normal computed with `kernel` (≤ 0: density grows towards the wall).
///
/// The wall is taken as filled with particles of mass `m` on the fluid's rest lattice of spacing
/// `s = (m/ρ0)^(1/3)`, its first layer `s/2` beyond the wall and aligned with the particle in the
/// wall's plane: `Φ(d) = m Σ_{k ≥ 0} Σ_{j,l} W(|(d + s/2 + k s, j s, l s)|)`. This is the
/// continuous-in-`d` sum of Akinci et al. 2012's boundary particles (Ψ_b = ρ0 s³ = m), and at
/// the fluid's own layers (`d = s/2, 3s/2, …`) it is exactly the part of a full lattice that the
/// wall cuts off, so a block sampled at rest density starts at rest density next to the walls
/// too. (The continuum integral `ρ0 ∫ W` over the half-space differs from the lattice sum by a
/// few percent for h = 2 s, enough to kick an incompressible solver on its first step.)
fn wall_sums<K: Kernel>(kernel: &K, mass: f32, spacing: f32, d: f32) -> (f64, f64) {
    let h = kernel.support();
    let lateral = (h / spacing).ceil() as i32;
    let mut phi = 0.0f64;
    let mut slope = 0.0f64;
    let mut k = 0;
    loop {
        let x = d + spacing * (0.5 + k as f32);
        if x >= h {
            break;
        }
        for j in -lateral..=lateral {
            for l in -lateral..=lateral {
                let offset = Vec3::new(x, j as f32 * spacing, l as f32 * spacing);
                phi += kernel.value(offset.length()) as f64;
                slope += kernel.gradient(offset).x as f64;
            }
        }
        k += 1;
    }
    (mass as f64 * phi, mass as f64 * slope)
}

/// Layers of boundary particles behind a face: as deep as the kernel reaches, on the lattice of
/// spacing `(m/ρ0)^(1/3)`.
fn lattice(config: &SolverConfig) -> (f32, i32) {
    let spacing = (config.particle_mass / config.rest_density).cbrt();
    let layers = (config.support_radius / spacing).ceil().max(1.0) as i32;
    (spacing, layers)
}

/// The boundary particles `config` asks for — the walls when [`WallModel::Particles`], and
/// every obstacle — as `(position, volume)` pairs (empty when there are none). Also for writers
/// that want to show the solids.
pub fn boundary_samples(config: &SolverConfig) -> Samples {
    let Some(container) = &config.container else {
        return Vec::new();
    };
    let (spacing, layers) = lattice(config);
    let mut samples = Vec::new();
    if config.wall_model == WallModel::Particles {
        samples.extend(sample_walls(container, spacing, layers));
    }
    for obstacle in &container.obstacles {
        samples.extend(sample_obstacle(obstacle, spacing, layers));
    }
    samples
}

impl WallBoundary {
    /// The boundary a method needs for `config` (density from `density_kernel`, pressure force
    /// from `gradient_kernel`), or `None` when nothing but the projection acts.
    pub fn for_config<D: Kernel, G: Kernel>(
        config: &SolverConfig,
        density_kernel: &D,
        gradient_kernel: &G,
    ) -> Option<Self> {
        let container = config.container.as_ref()?;
        let maps = (config.wall_model == WallModel::DensityMap).then(|| {
            DensityMaps::new(
                container,
                density_kernel,
                gradient_kernel,
                config.rest_density,
                config.particle_mass,
            )
        });
        let samples = boundary_samples(config);
        let particles = (!samples.is_empty()).then(|| {
            BoundaryParticles::new(
                &samples,
                density_kernel,
                gradient_kernel,
                config.rest_density,
            )
        });
        (maps.is_some() || particles.is_some()).then_some(Self { maps, particles })
    }

    /// The boundary the scene's pressure solver uses: [`WallBoundary::for_config`] with the
    /// density kernel of `config.kernel` for both density and gradient (as every method builds
    /// it), for tools that read the walls' action from outside the solver.
    pub fn for_solver(config: &SolverConfig) -> Option<Self> {
        crate::methods::with_kernels!(config.kernel, config.support_radius, |density, _g| {
            Self::for_config(config, &density, &density)
        })
    }

    /// The part of the boundary the scene's solver uses (see [`WallBoundary::for_solver`]) that
    /// belongs to one `solid`, for measuring the force on it: `Σ_i m (p_i/ρ_i²) ∇ρ_S(x_i)` with
    /// this boundary's gradient is the pressure force on that solid alone, and the forces on all
    /// solids add up to the whole boundary's. Boundary particles of a wall are those beyond its
    /// plane (the edges' and corners' particles count for each wall they lie beyond); a density
    /// map wall gives its share of the product-rule gradient of the density maps (`DensityMaps::at`).
    ///
    /// `None` when the solid does not exist or exerts no pressure force (walls that only
    /// project).
    pub fn for_solid(config: &SolverConfig, solid: Solid) -> Option<Self> {
        let container = config.container.as_ref()?;
        let (spacing, layers) = lattice(config);
        crate::methods::with_kernels!(config.kernel, config.support_radius, |density, _g| {
            let particles = |samples: Samples| {
                (!samples.is_empty()).then(|| {
                    BoundaryParticles::new(&samples, &density, &density, config.rest_density)
                })
            };
            match solid {
                Solid::Obstacle(k) => {
                    let obstacle = container.obstacles.get(k)?;
                    let particles = particles(sample_obstacle(obstacle, spacing, layers))?;
                    Some(Self {
                        maps: None,
                        particles: Some(particles),
                    })
                }
                Solid::Wall(face) => match config.wall_model {
                    WallModel::Projection => None,
                    WallModel::Particles => {
                        let (axis, upper) = (face.axis(), face.is_upper());
                        let beyond: Samples = sample_walls(container, spacing, layers)
                            .into_iter()
                            .filter(|(p, _)| {
                                if upper {
                                    p[axis] > container.max[axis]
                                } else {
                                    p[axis] < container.min[axis]
                                }
                            })
                            .collect();
                        Some(Self {
                            maps: None,
                            particles: Some(particles(beyond)?),
                        })
                    }
                    WallModel::DensityMap => {
                        let mut maps = DensityMaps::new(
                            container,
                            &density,
                            &density,
                            config.rest_density,
                            config.particle_mass,
                        );
                        maps.faces = std::array::from_fn(|k| k == face.index());
                        Some(Self {
                            maps: Some(maps),
                            particles: None,
                        })
                    }
                },
            }
        })
    }

    /// Density maps for the walls of `container` (no particles): density from
    /// `density_kernel`, pressure force from `gradient_kernel` (the pair a method uses for
    /// fluid–fluid interactions).
    pub fn new<D: Kernel, G: Kernel>(
        container: &BoxContainer,
        density_kernel: &D,
        gradient_kernel: &G,
        rest_density: f32,
        mass: f32,
    ) -> Self {
        Self {
            maps: Some(DensityMaps::new(
                container,
                density_kernel,
                gradient_kernel,
                rest_density,
                mass,
            )),
            particles: None,
        }
    }

    /// The boundary particles, if any.
    pub fn particles(&self) -> Option<&BoundaryParticles> {
        self.particles.as_ref()
    }

    /// The solids' density contribution `ρ_b(x)` and its gradient `∇ρ_b(x)` (pointing into the
    /// solids) at `x`: the walls' maps plus the boundary particles.
    #[inline]
    pub fn at(&self, x: Vec3) -> (f32, Vec3) {
        let (mut density, mut gradient) = match &self.maps {
            Some(maps) => maps.at(x),
            None => (0.0, Vec3::ZERO),
        };
        if let Some(particles) = &self.particles {
            let (d, g) = particles.at(x);
            density += d;
            gradient += g;
        }
        (density, gradient)
    }

    /// The solids' density contribution alone.
    #[inline]
    pub fn density(&self, x: Vec3) -> f32 {
        self.at(x).0
    }

    /// Bytes held on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.maps
            .as_ref()
            .map_or(0, |m| (m.density.capacity() + m.slope.capacity()) * 4)
            + self.particles.as_ref().map_or(0, |p| p.heap_bytes())
    }
}

impl DensityMaps {
    fn new<D: Kernel, G: Kernel>(
        container: &BoxContainer,
        density_kernel: &D,
        gradient_kernel: &G,
        rest_density: f32,
        mass: f32,
    ) -> Self {
        let h = density_kernel.support();
        let spacing = (mass / rest_density).cbrt();
        let mut density = Vec::with_capacity(SAMPLES + 2);
        let mut slope = Vec::with_capacity(SAMPLES + 2);
        for k in 0..=SAMPLES + 1 {
            let d = (k as f32 * h / SAMPLES as f32).min(h);
            density.push(wall_sums(density_kernel, mass, spacing, d).0 as f32);
            slope.push(wall_sums(gradient_kernel, mass, spacing, d).1 as f32);
        }
        Self {
            min: container.min,
            max: container.max,
            support: h,
            rest_density,
            inv_step: SAMPLES as f32 / h,
            density,
            slope,
            faces: [true; 6],
        }
    }

    #[inline]
    fn lookup(&self, d: f32) -> (f32, f32) {
        let t = d.max(0.0) * self.inv_step;
        let k = (t as usize).min(SAMPLES);
        let f = t - k as f32;
        let lerp = |table: &[f32]| table[k] + (table[k + 1] - table[k]) * f;
        (lerp(&self.density), lerp(&self.slope))
    }

    /// The walls' density contribution `ρ_b(x)` and its gradient `∇ρ_b(x)` (pointing into the
    /// walls) at `x`.
    ///
    /// Per axis, `f_a` is the fraction of the kernel beyond that axis's walls (exact, from the
    /// tables). Near an edge or a corner the regions beyond two or three walls overlap; they are
    /// combined as `ρ_b = ρ0 (1 − Π_a (1 − f_a))`, which is exact for one wall, exact at an edge
    /// or corner itself (where the overlaps are a quarter and an eighth of the kernel by
    /// symmetry), and a close approximation in between (it would be exact everywhere for a
    /// kernel that factors over the axes). The gradient takes the same product form; with some
    /// of `faces` off it is the share of the others (the density is always that of all six).
    #[inline]
    fn at(&self, x: Vec3) -> (f32, Vec3) {
        let mut outside = [0.0f32; 3]; // f_a
        let mut slope = [0.0f32; 3]; // ∂(ρ0 f_a)/∂x_a with the gradient kernel
        let mut any = false;
        for axis in 0..3 {
            let lower = x[axis] - self.min[axis];
            if lower < self.support {
                let (phi, s) = self.lookup(lower);
                outside[axis] += phi;
                if self.faces[2 * axis] {
                    slope[axis] += s;
                }
                any = true;
            }
            let upper = self.max[axis] - x[axis];
            if upper < self.support {
                let (phi, s) = self.lookup(upper);
                outside[axis] += phi;
                if self.faces[2 * axis + 1] {
                    slope[axis] -= s;
                }
                any = true;
            }
        }
        if !any {
            return (0.0, Vec3::ZERO);
        }
        let inv_rest = 1.0 / self.rest_density;
        let inside = [0, 1, 2].map(|a| (1.0 - outside[a] * inv_rest).max(0.0));
        let density = self.rest_density * (1.0 - inside[0] * inside[1] * inside[2]);
        let gradient = Vec3::new(
            slope[0] * inside[1] * inside[2],
            slope[1] * inside[0] * inside[2],
            slope[2] * inside[0] * inside[1],
        );
        (density, gradient)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_kernels::{CubicSpline, Poly6, Spiky};

    fn unit_box() -> BoxContainer {
        BoxContainer::new(Vec3::ZERO, Vec3::ONE)
    }

    #[test]
    fn a_wall_at_the_particle_is_about_half_a_neighbourhood() {
        for h in [0.1f32, 0.25] {
            let s = h / 2.0;
            let walls = WallBoundary::new(
                &unit_box(),
                &CubicSpline::new(h),
                &CubicSpline::new(h),
                1000.0,
                1000.0 * s.powi(3),
            );
            let (rho, grad) = walls.at(Vec3::new(0.0, 0.5, 0.5));
            // Boundary layers at s/2, 3s/2 beyond: the half of a lattice shifted by half a step.
            assert!((rho / 1000.0 - 0.5).abs() < 0.05, "ρ_b at the wall = {rho}");
            assert!(
                grad.x < 0.0 && grad.y == 0.0 && grad.z == 0.0,
                "points into the wall: {grad}"
            );
            assert_eq!(
                walls.at(Vec3::splat(0.5)),
                (0.0, Vec3::ZERO),
                "nothing beyond the support"
            );
        }
    }

    #[test]
    fn wall_density_plus_a_half_lattice_makes_a_full_one() {
        // A particle at s/2 from the wall with the fluid lattice on one side: fluid sum + wall
        // map ≈ the density of a particle in the bulk.
        let s = 0.05f32;
        let kernel = CubicSpline::new(2.0 * s);
        let walls = WallBoundary::new(&unit_box(), &kernel, &kernel, 1.0 / s.powi(3), 1.0);
        let x = Vec3::new(0.5 * s, 0.5, 0.5);
        let mut fluid = 0.0;
        let mut bulk = 0.0;
        for i in -4..=4 {
            for j in -4..=4 {
                for k in -4..=4 {
                    let p = Vec3::new((i as f32 + 0.5) * s, 0.5 + j as f32 * s, 0.5 + k as f32 * s);
                    let w = kernel.value((x - p).length());
                    bulk += w;
                    if p.x > 0.0 {
                        fluid += w;
                    }
                }
            }
        }
        // With ρ0 = 1/s³ the map is in the same units as Σ_j W.
        let combined = fluid + walls.density(x);
        assert!(
            (combined / bulk - 1.0).abs() < 1e-4,
            "fluid {fluid} + wall {} vs bulk {bulk}",
            walls.density(x)
        );
    }

    #[test]
    fn the_slope_is_the_derivative_of_the_density_map_for_one_kernel() {
        let h = 0.2;
        let poly6 = Poly6::new(h);
        let walls = WallBoundary::new(&unit_box(), &poly6, &poly6, 1000.0, 1000.0 * 0.1f32.powi(3));
        for k in 1..19 {
            let d = h * k as f32 / 20.0;
            let e = 1e-3 * h;
            let numeric = (walls.density(Vec3::new(d + e, 0.5, 0.5))
                - walls.density(Vec3::new(d - e, 0.5, 0.5)))
                / (2.0 * e);
            let (_, g) = walls.at(Vec3::new(d, 0.5, 0.5));
            assert!(
                (numeric - g.x).abs() < 1e-2 * g.x.abs().max(100.0),
                "d = {d}: {numeric} vs {}",
                g.x
            );
        }
        // A different gradient kernel gives a different (but same-signed) slope.
        let mixed = WallBoundary::new(
            &unit_box(),
            &poly6,
            &Spiky::new(h),
            1000.0,
            1000.0 * 0.1f32.powi(3),
        );
        assert!(mixed.at(Vec3::new(0.05, 0.5, 0.5)).1.x < 0.0);
    }
}
