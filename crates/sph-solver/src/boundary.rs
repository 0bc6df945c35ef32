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
use crate::{BoundaryParticles, BoxContainer, SolverConfig, WallModel, WallPressure};
use glam::Vec3;
use sph_kernels::Kernel;

const SAMPLES: usize = 512;

/// Everything solid that acts on the fluid besides the projection: the box's walls (as density
/// maps or as particles) and the obstacles (as particles).
#[derive(Clone, Debug, PartialEq)]
pub struct WallBoundary {
    maps: Option<DensityMaps>,
    particles: Option<BoundaryParticles>,
    /// Set for [`WallPressure::Extrapolated`].
    extrapolation: Option<Extrapolation>,
}

/// What the extrapolated wall pressure (Adami et al. 2012) needs besides the geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Extrapolation {
    filter_time: f32,
    gravity: Vec3,
    rest_density: f32,
    /// `ρ0 |g| h`: below this pressure some `p_b = p_i + ρ0 g·(x_b − x_i)` within the kernel's
    /// reach would be negative, and the hydrostatic part is scaled down by `p_i / (ρ0 |g| h)`.
    full_pressure: f32,
}

/// The time-filtered pressure `p̄` per particle that [`WallBoundary::load_acceleration`] builds
/// the extrapolated wall pressure on: `p̄ += (Δt/τ)(p − p̄)` after every step (the first step
/// sets `p̄ = p`), τ the boundary's [`WallBoundary::filter_time`]. Each method that supports
/// the extrapolated wall pressure owns one, permutes it with the particles and keeps it in
/// checkpoints.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WallPressureFilter {
    values: Vec<f32>,
}

impl WallPressureFilter {
    /// `p̄` per particle (empty before the first update).
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// Moves `p̄` towards this step's `pressures` over `filter_time`.
    pub fn update(&mut self, pressures: &[f32], dt: f32, filter_time: f32) {
        if self.values.len() != pressures.len() {
            self.values = pressures.to_vec();
            return;
        }
        let rate = (dt / filter_time.max(f32::MIN_POSITIVE)).min(1.0);
        self.values
            .iter_mut()
            .zip(pressures)
            .for_each(|(filtered, &p)| *filtered += rate * (p - *filtered));
    }

    /// Applies the particles' storage permutation.
    pub fn permute(&mut self, order: &[u32]) {
        if self.values.len() == order.len() {
            crate::particles::permute_vec(&mut self.values, order);
        }
    }

    /// The state for a checkpoint (empty before the first step).
    pub fn save(&self) -> Vec<f32> {
        self.values.clone()
    }

    /// The state from a checkpoint.
    pub fn restore(&mut self, values: Vec<f32>) {
        self.values = values;
    }

    /// Adds `load_acceleration` for every particle (nothing unless `walls` extrapolate and
    /// the filter holds a value per particle).
    pub fn add_accelerations(
        &self,
        walls: &WallBoundary,
        samples: &[WallSample],
        densities: &[f32],
        accelerations: &mut [Vec3],
    ) {
        use rayon::prelude::*;
        if walls.extrapolation.is_none() || self.values.len() != accelerations.len() {
            return;
        }
        accelerations
            .par_iter_mut()
            .zip(samples.par_iter())
            .zip(self.values.par_iter().zip(densities.par_iter()))
            .with_min_len(crate::passes::MIN_PARTICLES_PER_TASK)
            .for_each(|((a, sample), (&filtered, &rho))| {
                if filtered > 0.0 {
                    *a += walls.load_acceleration(sample, filtered, rho);
                }
            });
    }
}

/// What the solids contribute at one point: density, its gradient and (for the extrapolated
/// wall pressure) the hydrostatic moment.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallSample {
    /// `ρ_b(x) = Σ_b Ψ_b W(x − x_b)` (kg/m³).
    pub density: f32,
    /// `∇ρ_b(x)`, pointing into the solids.
    pub gradient: Vec3,
    /// `Σ_b Ψ_b (g·(x_b − x)) ∇W(x − x_b)`: zero unless the boundary extrapolates the wall
    /// pressure.
    pub hydrostatic: Vec3,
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
    /// `A(d) = Σ_b Ψ_b ((x_b − x)·n) (∇W·n)` of the gradient kernel (≥ 0; n the wall's normal):
    /// the hydrostatic moment's part along the normal.
    normal_moment: Vec<f32>,
    /// `B(d) = Σ_b Ψ_b ((x_b − x)·t) (∇W·t)` for a direction t in the wall's plane (≥ 0).
    tangential_moment: Vec<f32>,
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

/// `Φ(d)`, `Φ'(d)`: the density the wall gives a particle at distance `d` from it, and its
/// derivative along the wall normal computed with `kernel` (≤ 0: density grows towards the wall);
/// and the two components of the hydrostatic moment `Σ_b Ψ_b (x_b − x) ⊗ ∇W`, which is
/// diagonal in the wall's frame (see [`DensityMaps`]).
///
/// The wall is taken as filled with particles of mass `m` on the fluid's rest lattice of spacing
/// `s = (m/ρ0)^(1/3)`, its first layer `s/2` beyond the wall and aligned with the particle in the
/// wall's plane: `Φ(d) = m Σ_{k ≥ 0} Σ_{j,l} W(|(d + s/2 + k s, j s, l s)|)`. This is the
/// continuous-in-`d` sum of Akinci et al. 2012's boundary particles (Ψ_b = ρ0 s³ = m), and at
/// the fluid's own layers (`d = s/2, 3s/2, …`) it is exactly the part of a full lattice that the
/// wall cuts off, so a block sampled at rest density starts at rest density next to the walls
/// too. (The continuum integral `ρ0 ∫ W` over the half-space differs from the lattice sum by a
/// few percent for h = 2 s, enough to kick an incompressible solver on its first step.)
fn wall_sums<K: Kernel>(kernel: &K, mass: f32, spacing: f32, d: f32) -> WallSums {
    let h = kernel.support();
    let lateral = (h / spacing).ceil() as i32;
    let mut sums = [0.0f64; 4];
    let mut k = 0;
    loop {
        let x = d + spacing * (0.5 + k as f32);
        if x >= h {
            break;
        }
        for j in -lateral..=lateral {
            for l in -lateral..=lateral {
                // x_i − x_b, with the wall's normal along +x.
                let offset = Vec3::new(x, j as f32 * spacing, l as f32 * spacing);
                let gradient = kernel.gradient(offset);
                sums[0] += kernel.value(offset.length()) as f64;
                sums[1] += gradient.x as f64;
                sums[2] -= (offset.x * gradient.x) as f64;
                sums[3] -= (offset.y * gradient.y) as f64;
            }
        }
        k += 1;
    }
    let [phi, slope, normal, tangential] = sums.map(|sum| mass as f64 * sum);
    WallSums {
        phi,
        slope,
        normal_moment: normal,
        tangential_moment: tangential,
    }
}

/// The sums of [`wall_sums`] at one distance.
struct WallSums {
    phi: f64,
    slope: f64,
    normal_moment: f64,
    tangential_moment: f64,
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
        (maps.is_some() || particles.is_some()).then_some(Self {
            maps,
            particles,
            extrapolation: Extrapolation::for_config(config),
        })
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
                        extrapolation: Extrapolation::for_config(config),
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
                            extrapolation: Extrapolation::for_config(config),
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
                            extrapolation: Extrapolation::for_config(config),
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
            extrapolation: None,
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
        let sample = self.sums(x, None);
        (sample.density, sample.gradient)
    }

    /// Everything the solids contribute at `x`, the hydrostatic moment included when the
    /// boundary extrapolates the wall pressure: what [`WallBoundary::pressure_acceleration`]
    /// needs.
    #[inline]
    pub fn sample(&self, x: Vec3) -> WallSample {
        self.sums(x, self.extrapolation.map(|e| e.gravity))
    }

    #[inline]
    fn sums(&self, x: Vec3, gravity: Option<Vec3>) -> WallSample {
        let mut sample = match &self.maps {
            Some(maps) => maps.at(x, gravity),
            None => WallSample::default(),
        };
        if let Some(particles) = &self.particles {
            let (density, gradient, moment) = match gravity {
                Some(g) => particles.with_moment(x, g),
                None => {
                    let (density, gradient) = particles.at(x);
                    (density, gradient, Vec3::ZERO)
                }
            };
            sample.density += density;
            sample.gradient += gradient;
            sample.hydrostatic += moment;
        }
        sample
    }

    /// True when the solids' pressure is extrapolated ([`WallPressure::Extrapolated`]).
    pub fn extrapolates(&self) -> bool {
        self.extrapolation.is_some()
    }

    /// The solids' pressure acceleration on a particle with `pressure` p and `density` ρ whose
    /// [`WallBoundary::sample`] is `sample`: Akinci et al. 2012, eq. 10, `−(p/ρ²) ∇ρ_b`, the
    /// exact gradient of the wall's share of the density (the term every method's solve uses).
    /// With [`WallPressure::Extrapolated`] the walls add [`WallBoundary::load_acceleration`].
    #[inline]
    pub fn pressure_acceleration(&self, sample: &WallSample, pressure: f32, density: f32) -> Vec3 {
        -sample.gradient * (pressure / (density * density))
    }

    /// The filter time of [`WallPressure::Extrapolated`] (s), `None` for Akinci's term alone.
    pub fn filter_time(&self) -> Option<f32> {
        self.extrapolation.map(|e| e.filter_time)
    }

    /// The wall-load part of the extrapolated wall pressure (Adami et al. 2012, eq. 27, with
    /// the boundary's Ψ_b): each boundary sample b is given `p_b = p̄ + ρ0 g·(x_b − x)` from the
    /// particle's time-filtered pressure p̄ ([`WallPressureFilter`]), and its share of
    /// `−Σ_b Ψ_b (p + p_b)/ρ² ∇W` beyond Akinci's `−(p/ρ²) ∇ρ_b` is
    /// `−(p̄ ∇ρ_b + s ρ0 M)/ρ²`, M the hydrostatic moment and `s = clamp(p̄/(ρ0 |g| h), 0, 1)`
    /// the scaling that keeps every `p_b` within the kernel's reach non-negative. Zero unless
    /// the boundary extrapolates.
    ///
    /// Why filtered: with the instantaneous pressure (`p_b = p + …`, the mirrored form) the
    /// extra term is not the gradient of any energy, and on the resting tank it pumped the
    /// column's acoustic mode until WCSPH blew up (any Δt), while PCISPH and DFSPH threw
    /// 10–15 m/s jets in the Martin & Moyce dam break. Filtered over a time much longer than
    /// the acoustic period, the wall carries the slowly varying load (the hydrostatic column,
    /// the mean impact pressure) and the fast part acts only through the energy-consistent term.
    #[inline]
    pub fn load_acceleration(&self, sample: &WallSample, filtered: f32, density: f32) -> Vec3 {
        match &self.extrapolation {
            None => Vec3::ZERO,
            Some(e) => {
                // Without gravity the moment is zero and the scale does not matter.
                let scale = (filtered / e.full_pressure.max(f32::MIN_POSITIVE)).clamp(0.0, 1.0);
                -(sample.gradient * filtered + sample.hydrostatic * (scale * e.rest_density))
                    / (density * density)
            }
        }
    }

    /// The solids' density contribution alone.
    #[inline]
    pub fn density(&self, x: Vec3) -> f32 {
        self.at(x).0
    }

    /// Bytes held on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.maps.as_ref().map_or(0, |m| {
            (m.density.capacity()
                + m.slope.capacity()
                + m.normal_moment.capacity()
                + m.tangential_moment.capacity())
                * 4
        }) + self.particles.as_ref().map_or(0, |p| p.heap_bytes())
    }
}

impl Extrapolation {
    fn for_config(config: &SolverConfig) -> Option<Self> {
        let full_pressure = config.rest_density * config.gravity.length() * config.support_radius;
        match config.wall_pressure {
            // PBF's walls act in its position constraint; it has no pressure force to extend.
            _ if config.method == crate::Method::Pbf => None,
            WallPressure::Akinci => None,
            WallPressure::Extrapolated { filter_time } => Some(Self {
                filter_time,
                gravity: config.gravity,
                rest_density: config.rest_density,
                full_pressure,
            }),
        }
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
        let mut normal_moment = Vec::with_capacity(SAMPLES + 2);
        let mut tangential_moment = Vec::with_capacity(SAMPLES + 2);
        for k in 0..=SAMPLES + 1 {
            let d = (k as f32 * h / SAMPLES as f32).min(h);
            density.push(wall_sums(density_kernel, mass, spacing, d).phi as f32);
            let sums = wall_sums(gradient_kernel, mass, spacing, d);
            slope.push(sums.slope as f32);
            normal_moment.push(sums.normal_moment as f32);
            tangential_moment.push(sums.tangential_moment as f32);
        }
        Self {
            min: container.min,
            max: container.max,
            support: h,
            rest_density,
            inv_step: SAMPLES as f32 / h,
            density,
            slope,
            normal_moment,
            tangential_moment,
            faces: [true; 6],
        }
    }

    #[inline]
    fn interpolate(&self, table: &[f32], d: f32) -> f32 {
        let t = d.max(0.0) * self.inv_step;
        let k = (t as usize).min(SAMPLES);
        let f = t - k as f32;
        table[k] + (table[k + 1] - table[k]) * f
    }

    /// The walls' density contribution `ρ_b(x)` and its gradient `∇ρ_b(x)` (pointing into the
    /// walls) at `x`, and with `gravity` the hydrostatic moment `Σ_b Ψ_b (g·(x_b − x)) ∇W`.
    ///
    /// Per axis, `f_a` is the fraction of the kernel beyond that axis's walls (exact, from the
    /// tables). Near an edge or a corner the regions beyond two or three walls overlap; they are
    /// combined as `ρ_b = ρ0 (1 − Π_a (1 − f_a))`, which is exact for one wall, exact at an edge
    /// or corner itself (where the overlaps are a quarter and an eighth of the kernel by
    /// symmetry), and a close approximation in between (it would be exact everywhere for a
    /// kernel that factors over the axes). The gradient takes the same product form, and so
    /// does the moment: each wall's `A (g·n) n + B (g − (g·n) n)`, weighted by the fraction
    /// of the kernel inside the other axes' walls. With some of `faces` off the gradient and
    /// the moment are the share of the others (the density is always that of all six).
    #[inline]
    fn at(&self, x: Vec3, gravity: Option<Vec3>) -> WallSample {
        let mut outside = [0.0f32; 3]; // f_a
        let mut slope = [0.0f32; 3]; // ∂(ρ0 f_a)/∂x_a with the gradient kernel
        let mut moment = [Vec3::ZERO; 3]; // the walls of axis a's share of the moment
        let mut any = false;
        for axis in 0..3 {
            for (face, distance) in [
                (2 * axis, x[axis] - self.min[axis]),
                (2 * axis + 1, self.max[axis] - x[axis]),
            ] {
                if distance >= self.support {
                    continue;
                }
                any = true;
                outside[axis] += self.interpolate(&self.density, distance);
                if !self.faces[face] {
                    continue;
                }
                let s = self.interpolate(&self.slope, distance);
                slope[axis] += if face % 2 == 0 { s } else { -s };
                if let Some(g) = gravity {
                    let along = Vec3::AXES[axis] * g[axis];
                    moment[axis] += along * self.interpolate(&self.normal_moment, distance)
                        + (g - along) * self.interpolate(&self.tangential_moment, distance);
                }
            }
        }
        if !any {
            return WallSample::default();
        }
        let inv_rest = 1.0 / self.rest_density;
        let inside = [0, 1, 2].map(|a| (1.0 - outside[a] * inv_rest).max(0.0));
        let density = self.rest_density * (1.0 - inside[0] * inside[1] * inside[2]);
        let others = [
            inside[1] * inside[2],
            inside[0] * inside[2],
            inside[0] * inside[1],
        ];
        WallSample {
            density,
            gradient: Vec3::new(
                slope[0] * others[0],
                slope[1] * others[1],
                slope[2] * others[2],
            ),
            hydrostatic: moment[0] * others[0] + moment[1] * others[1] + moment[2] * others[2],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::KernelFamily;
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

    /// The pressure acceleration on particle `x` of a fluid lattice filling the box below `top`
    /// (spacing `s`) at hydrostatic pressure `p = ρ0 g (top − y)`, densities ρ0: the symmetric
    /// fluid pair term plus the walls' terms (the load read with p̄ = p, as at rest).
    fn hydrostatic_pressure_acceleration(
        walls: &WallBoundary,
        kernel: &CubicSpline,
        mass: f32,
        s: f32,
        top: f32,
        x: Vec3,
    ) -> Vec3 {
        let (rho, g) = (1000.0f32, 9.81f32);
        let pressure = |y: f32| rho * g * (top - y);
        let p_i = pressure(x.y);
        let mut a = Vec3::ZERO;
        let reach = (kernel.support() / s).ceil() as i32 + 1;
        let base = (x / s - 0.5).round().as_ivec3();
        for i in -reach..=reach {
            for j in -reach..=reach {
                for k in -reach..=reach {
                    let node = base + glam::IVec3::new(i, j, k);
                    let p = (node.as_vec3() + 0.5) * s;
                    if p.cmplt(Vec3::ZERO).any() || p.y > top || p == x {
                        continue;
                    }
                    a -= kernel.gradient(x - p) * (mass * (p_i + pressure(p.y)) / (rho * rho));
                }
            }
        }
        let sample = walls.sample(x);
        a + walls.pressure_acceleration(&sample, p_i, rho)
            + walls.load_acceleration(&sample, p_i, rho)
    }

    #[test]
    fn the_extrapolated_wall_pressure_carries_a_resting_layer_and_akincis_alone_does_not() {
        // Zeroth-order consistency at a wall: in a hydrostatic pressure field the pressure
        // acceleration of every particle must be −g, next to the floor and next to a side wall
        // as in the bulk. Akinci's term alone lacks the missing half-neighbourhood's pressure
        // (the fluid pushes the bottom layer into the floor with ~p/(ρ h), many g).
        let s = 0.05f32;
        let kernel = CubicSpline::new(2.0 * s);
        let mass = crate::rest_mass(KernelFamily::CubicSpline, 1000.0, s, 2.0 * s);
        let container = BoxContainer::new(Vec3::ZERO, Vec3::ONE);
        let top = 0.8;
        for wall_model in [WallModel::DensityMap, WallModel::Particles] {
            let mut config = SolverConfig {
                support_radius: 2.0 * s,
                particle_mass: mass,
                rest_density: 1000.0,
                container: Some(container.clone()),
                wall_model,
                kernel: KernelFamily::CubicSpline,
                ..SolverConfig::paper()
            };
            config.wall_pressure = WallPressure::Extrapolated { filter_time: 0.2 };
            let extrapolated = WallBoundary::for_solver(&config).unwrap();
            config.wall_pressure = WallPressure::Akinci;
            let akinci = WallBoundary::for_solver(&config).unwrap();
            let centre = 0.5 + 0.5 * s; // a lattice node in x and z, far from the side walls
            let points = [
                ("bottom layer", Vec3::new(centre, 0.5 * s, centre)),
                ("second layer", Vec3::new(centre, 1.5 * s, centre)),
                (
                    "side wall, mid-depth",
                    Vec3::new(0.5 * s, 0.4 - 0.5 * s, centre),
                ),
                (
                    "edge of floor and wall",
                    Vec3::new(0.5 * s, 0.5 * s, centre),
                ),
            ];
            for (name, x) in points {
                let a = hydrostatic_pressure_acceleration(&extrapolated, &kernel, mass, s, top, x);
                let tolerance = if name.starts_with("edge") { 0.25 } else { 0.05 };
                assert!(
                    (a - Vec3::new(0.0, 9.81, 0.0)).length() < tolerance * 9.81,
                    "{wall_model:?}, {name}: pressure acceleration {a} with the extrapolated wall pressure"
                );
                // Measured: −72.5 m/s² on the bottom layer, −42.5 m/s² into the side wall.
                let a = hydrostatic_pressure_acceleration(&akinci, &kernel, mass, s, top, x);
                if name == "bottom layer" {
                    assert!(
                        a.y < -9.81,
                        "{wall_model:?}: Akinci's term alone should push the bottom layer down, got {a}"
                    );
                }
                if name.starts_with("side wall") {
                    assert!(
                        a.x < -9.81,
                        "{wall_model:?}: Akinci's term alone should push into the side wall, got {a}"
                    );
                }
            }
        }
    }
}
