//! Probes: what a gauge or a sensor in an experiment reads, measured on the particles.
//!
//! Every probe turns the particle state into one to three numbers, the way the field's codes
//! read their gauges, so that a run compares with an experiment:
//!
//! - [`ProbeKind::Pressure`]: the SPH interpolation of the fluid's pressure at a point with a
//!   Shepard correction, `p(x) = Σ_j V_j p_j W(x − x_j) / Σ_j V_j W(x − x_j)` (`V_j = m/ρ_j`;
//!   Monaghan 2005, §5.2): on a solid's face only the fluid side holds particles and the
//!   correction renormalises the kernel over it. 0 when no particle is within the support.
//! - [`ProbeKind::Velocity`]: the same interpolation of the velocity.
//! - [`ProbeKind::Height`]: the free-surface height along a line, as DualSPHysics' gauges read
//!   it (`GaugeSwl`): the fluid fraction `φ(x) = Σ_j V_j W(x − x_j) + ρ_b(x)/ρ0` (the solids
//!   count as the fluid at rest they model, so that a wet floor reads 0, not a half-empty kernel)
//!   is sampled every quarter spacing along the line, and the height is the highest point where
//!   it crosses 0.5 ([`SurfaceRule::Highest`]; or the first crossing going up,
//!   [`SurfaceRule::Connected`], as a wave probe's wire reads it), interpolated linearly,
//!   measured from the line's foot. The line stops one support short of its far end (where a
//!   wall would read as fluid).
//! - [`ProbeKind::Force`]: the fluid's force on one solid, `F = Σ_i m (p_i/ρ_i²) ∇ρ_S(x_i)`
//!   (the reaction of the boundary pressure term every method applies, Akinci et al. 2012
//!   eq. 10, restricted to that solid by [`WallBoundary::for_solid`]). The solids are free-slip
//!   (no method applies a viscous force between fluid and solid), so this is the whole force.
//!
//! Probes read the arrays the solver keeps: positions after the last step, densities and
//! pressures from that step's density pass (one step earlier, as in the frames written).
//! Every sum runs in original particle order (a [`Snapshot`]'s) in `f64`, so a probe reads the
//! same for the same run, however the particles are stored or split over processes.

use crate::{Simulation, Snapshot, Solid, SolverConfig, WallBoundary, WallModel};
use glam::{DVec3, Vec3};
use sph_kernels::Kernel;

/// The fluid fraction a [`ProbeKind::Height`] gauge puts the free surface at.
pub const SURFACE_FRACTION: f64 = 0.5;

/// What a probe measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProbeKind {
    /// Pressure (Pa) at a point.
    Pressure {
        /// The point (m).
        at: Vec3,
    },
    /// Free-surface height (m) along the line from `foot` along `+axis` (0, 1, 2 for x, y, z),
    /// up to `length`.
    Height {
        /// The line's lower end (m), where the height is 0.
        foot: Vec3,
        /// The line's direction: the positive `axis` (0, 1, 2).
        axis: usize,
        /// How far the line reaches (m).
        length: f32,
        /// Which crossing of the fluid fraction is the surface.
        surface: SurfaceRule,
    },
    /// Velocity (m/s, three components) at a point.
    Velocity {
        /// The point (m).
        at: Vec3,
    },
    /// Force (N, three components) of the fluid on a solid.
    Force {
        /// The solid.
        solid: Solid,
    },
}

/// Which crossing of the fluid fraction along a height gauge's line is the free surface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SurfaceRule {
    /// The highest crossing (DualSPHysics' `GaugeSwl`): a jet or a sheet of spray passing above
    /// the water reads as the surface.
    #[default]
    Highest,
    /// The top of the water connected to the line's foot: the first crossing going up, as a
    /// wave probe's wire (wetted from the bottom) reads it; water detached above does not count.
    Connected,
}

/// A named probe.
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    /// Its name: the column names start with it.
    pub name: String,
    /// What it measures.
    pub kind: ProbeKind,
}

impl Probe {
    /// The names of the probe's columns, with their units: `P1_Pa`, `H1_m`, `V_x_m_s`…,
    /// `F_x_N`….
    pub fn columns(&self) -> Vec<String> {
        let name = &self.name;
        match self.kind {
            ProbeKind::Pressure { .. } => vec![format!("{name}_Pa")],
            ProbeKind::Height { .. } => vec![format!("{name}_m")],
            ProbeKind::Velocity { .. } => {
                ["x", "y", "z"].map(|c| format!("{name}_{c}_m_s")).to_vec()
            }
            ProbeKind::Force { .. } => ["x", "y", "z"].map(|c| format!("{name}_{c}_N")).to_vec(),
        }
    }
}

/// When probes are read: at the end of the first step that reaches each multiple of `every`
/// simulated seconds (the first multiple being 0: the first step). One rule for `sph run` and
/// every tool, so that their series have the same rows, and for a resumed run, which continues
/// the schedule from the checkpoint's time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeSchedule {
    every: f64,
    /// The next multiple of `every` to sample at.
    next: u64,
}

impl ProbeSchedule {
    /// A schedule from the start of a run.
    pub fn new(every: f64) -> Self {
        Self { every, next: 0 }
    }

    /// The schedule of a run resumed at `time` (which was, or was not, a sampling time).
    pub fn resumed(every: f64, time: f64) -> Self {
        Self {
            every,
            next: Self::after(time, every),
        }
    }

    /// The index of the first multiple of `every` after a sample taken at `time`.
    fn after(time: f64, every: f64) -> u64 {
        (time / every * (1.0 + 1e-9)).floor() as u64 + 1
    }

    /// Whether a step that ended at `time` is read; when it is, the schedule moves on.
    pub fn due(&mut self, time: f64) -> bool {
        let due = time >= self.next as f64 * self.every * (1.0 - 1e-9);
        if due {
            self.next = Self::after(time, self.every);
        }
        due
    }
}

/// Why a probe cannot be set up.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ProbeError {
    /// A force probe on an obstacle the container does not have.
    #[error("probe `{name}`: there is no obstacle {index} (the scene has {count})")]
    NoSuchObstacle {
        /// The probe.
        name: String,
        /// The index asked for.
        index: usize,
        /// Obstacles in the scene.
        count: usize,
    },
    /// A force probe on walls that exert no pressure force.
    #[error(
        "probe `{name}`: the walls only project particles back (walls: Projection) and exert no pressure force to measure"
    )]
    NoWallForce {
        /// The probe.
        name: String,
    },
    /// A force probe without a container.
    #[error("probe `{name}`: the scene has no domain, so no solid to measure a force on")]
    NoContainer {
        /// The probe.
        name: String,
    },
}

/// Probes ready to read a simulation of one configuration.
#[derive(Clone, Debug)]
pub struct ProbeSet {
    probes: Vec<Probe>,
    /// Per probe: the boundary of its solid (force probes only).
    solids: Vec<Option<WallBoundary>>,
    /// All solids, for the fluid fraction of height gauges.
    walls: Option<WallBoundary>,
}

impl ProbeSet {
    /// Prepares `probes` for simulations of `config` (builds the boundary of every solid a force
    /// probe measures).
    pub fn new(config: &SolverConfig, probes: Vec<Probe>) -> Result<Self, ProbeError> {
        let mut solids = Vec::with_capacity(probes.len());
        for probe in &probes {
            let solid = match probe.kind {
                ProbeKind::Force { solid } => {
                    let name = probe.name.clone();
                    let Some(container) = &config.container else {
                        return Err(ProbeError::NoContainer { name });
                    };
                    match solid {
                        Solid::Obstacle(index) if index >= container.obstacles.len() => {
                            return Err(ProbeError::NoSuchObstacle {
                                name,
                                index,
                                count: container.obstacles.len(),
                            });
                        }
                        Solid::Wall(_) if config.wall_model == WallModel::Projection => {
                            return Err(ProbeError::NoWallForce { name });
                        }
                        _ => {}
                    }
                    WallBoundary::for_solid(config, solid)
                }
                _ => None,
            };
            solids.push(solid);
        }
        let walls = probes
            .iter()
            .any(|p| matches!(p.kind, ProbeKind::Height { .. }))
            .then(|| WallBoundary::for_solver(config))
            .flatten();
        Ok(Self {
            probes,
            solids,
            walls,
        })
    }

    /// The probes.
    pub fn probes(&self) -> &[Probe] {
        &self.probes
    }

    /// The column names of all probes, in order (see [`Probe::columns`]).
    pub fn columns(&self) -> Vec<String> {
        self.probes.iter().flat_map(Probe::columns).collect()
    }

    /// Every probe's reading of `simulation`'s present state, in the order of
    /// [`ProbeSet::columns`] (of one process's simulation: a part of a distributed one reads
    /// its [`Simulation::gathered_snapshot`] with [`ProbeSet::read_snapshot`]).
    pub fn read(&self, simulation: &Simulation) -> Vec<f64> {
        self.read_snapshot(simulation.config(), &simulation.snapshot())
    }

    /// Every probe's reading of the fluid in `snapshot` (in original particle order, which is
    /// the order of every sum, so that the reading does not depend on how the particles were
    /// stored or split), simulated with `config`.
    pub fn read_snapshot(&self, config: &SolverConfig, snapshot: &Snapshot) -> Vec<f64> {
        let force_densities = crate::diagnostics::pressure_force_densities(
            config.method,
            config.rest_density,
            &snapshot.densities,
        );
        let state = State {
            positions: &snapshot.positions,
            velocities: &snapshot.velocities,
            densities: &snapshot.densities,
            force_densities: &force_densities,
            pressures: &snapshot.pressures,
            filtered: snapshot.wall_pressures.as_deref(),
            mass: config.particle_mass,
            rest_density: config.rest_density,
        };
        crate::methods::with_kernels!(config.kernel, config.support_radius, |density, _g| {
            self.read_with(&density, &state)
        })
    }

    fn read_with<K: Kernel>(&self, kernel: &K, state: &State) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.probes.len() * 3);
        for (probe, solid) in self.probes.iter().zip(&self.solids) {
            match probe.kind {
                ProbeKind::Pressure { at } => {
                    out.push(shepard(kernel, state, at, |j| state.pressures[j] as f64))
                }
                ProbeKind::Velocity { at } => {
                    let v = [0, 1, 2]
                        .map(|c| shepard(kernel, state, at, |j| state.velocities[j][c] as f64));
                    out.extend(v);
                }
                ProbeKind::Height {
                    foot,
                    axis,
                    length,
                    surface,
                } => out.push(height(
                    kernel,
                    state,
                    self.walls.as_ref(),
                    (foot, axis, length),
                    surface,
                )),
                ProbeKind::Force { .. } => {
                    let force = solid
                        .as_ref()
                        .map_or(DVec3::ZERO, |solid| force_on(state, solid));
                    out.extend(force.to_array());
                }
            }
        }
        out
    }
}

/// The particle arrays a probe reads.
struct State<'a> {
    positions: &'a [Vec3],
    velocities: &'a [Vec3],
    densities: &'a [f32],
    /// The densities the method's pressure force divides by
    /// ([`crate::diagnostics::pressure_force_densities`]): `densities`, or ρ0 for every particle.
    force_densities: &'a [f32],
    pressures: &'a [f32],
    /// The walls' filtered pressure ([`Simulation::filtered_wall_pressures`]), if any.
    filtered: Option<&'a [f32]>,
    mass: f32,
    rest_density: f32,
}

impl State<'_> {
    fn volume(&self, j: usize) -> f64 {
        let rho = self.densities[j];
        if rho > 0.0 {
            self.mass as f64 / rho as f64
        } else {
            self.mass as f64 / self.rest_density as f64
        }
    }
}

/// `Σ_j V_j f_j W / Σ_j V_j W` at `at`; 0 with no particle in reach.
fn shepard<K: Kernel>(kernel: &K, state: &State, at: Vec3, f: impl Fn(usize) -> f64) -> f64 {
    let h2 = kernel.support() * kernel.support();
    let (mut weighted, mut weights) = (0.0f64, 0.0f64);
    for (j, x) in state.positions.iter().enumerate() {
        let r2 = (at - *x).length_squared();
        if r2 < h2 {
            let w = state.volume(j) * kernel.value(r2.sqrt()) as f64;
            weighted += w * f(j);
            weights += w;
        }
    }
    if weights > 0.0 {
        weighted / weights
    } else {
        0.0
    }
}

/// The free-surface height along the gauge line `(foot, axis, length)` (see the module doc).
fn height<K: Kernel>(
    kernel: &K,
    state: &State,
    walls: Option<&WallBoundary>,
    (foot, axis, length): (Vec3, usize, f32),
    surface: SurfaceRule,
) -> f64 {
    let h = kernel.support();
    let spacing = (state.mass / state.rest_density).cbrt();
    // The line stops a support short of its far end: a wall there (a tank's lid) would count as
    // fluid in `φ` and put the surface on it. A gauge reads at most `length − h`.
    let length = (length - h).max(0.0);
    // The particles within h of the line, with their coordinate along it.
    let near: Vec<(usize, f32)> = state
        .positions
        .iter()
        .enumerate()
        .filter_map(|(j, x)| {
            let d = *x - foot;
            let along = d[axis];
            let across2 = d.length_squared() - along * along;
            (across2 < h * h && along > -h && along < length + h).then_some((j, along))
        })
        .collect();
    let step = spacing / 4.0;
    let samples = (length / step).ceil().max(1.0) as usize;
    let mut direction = Vec3::ZERO;
    direction[axis] = 1.0;
    let at = |k: usize| (k as f32 * step).min(length);
    let phi: Vec<f64> = (0..=samples)
        .map(|k| {
            let x = foot + direction * at(k);
            let mut phi = walls.map_or(0.0, |w| w.density(x) as f64 / state.rest_density as f64);
            for &(j, along) in &near {
                if (along - at(k)).abs() < h {
                    let r = (x - state.positions[j]).length();
                    if r < h {
                        phi += state.volume(j) * kernel.value(r) as f64;
                    }
                }
            }
            phi
        })
        .collect();
    // The crossing between samples k (wet) and k + 1 (dry), interpolated linearly.
    let crossing = |k: usize| {
        let (t0, t1) = (at(k) as f64, at(k + 1) as f64);
        t0 + (phi[k] - SURFACE_FRACTION) / (phi[k] - phi[k + 1]) * (t1 - t0)
    };
    let wet = |k: usize| phi[k] >= SURFACE_FRACTION;
    match surface {
        SurfaceRule::Highest => {
            if wet(samples) {
                return length as f64;
            }
            (0..samples).rev().find(|&k| wet(k)).map_or(0.0, crossing)
        }
        SurfaceRule::Connected => {
            if !wet(0) {
                return 0.0;
            }
            (0..samples)
                .find(|&k| !wet(k + 1))
                .map_or(length as f64, crossing)
        }
    }
}

/// `Σ_i m (p_i/ρ_i²) ∇ρ_S(x_i)`: the pressure force of the fluid on the solid `S` (ρ0 for ρ_i
/// where the method's force divides by it).
fn force_on(state: &State, solid: &WallBoundary) -> DVec3 {
    crate::diagnostics::wall_pressure_force(
        state.positions,
        state.pressures,
        state.filtered,
        state.force_densities,
        state.mass,
        solid,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BoxContainer, Face, KernelFamily};

    fn lattice_block(lo: Vec3, counts: [u32; 3], s: f32) -> Vec<Vec3> {
        let mut out = Vec::new();
        for k in 0..counts[2] {
            for j in 0..counts[1] {
                for i in 0..counts[0] {
                    out.push(lo + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * s);
                }
            }
        }
        out
    }

    fn resting_config(s: f32) -> SolverConfig {
        let mut config = SolverConfig::paper();
        config.kernel = KernelFamily::CubicSpline;
        config.support_radius = 2.0 * s;
        config.rest_density = 1000.0;
        config.particle_mass =
            crate::rest_mass(KernelFamily::CubicSpline, 1000.0, s, config.support_radius);
        config.container = Some(BoxContainer::new(Vec3::ZERO, Vec3::new(0.5, 1.0, 0.5)));
        config.wall_model = WallModel::DensityMap;
        config
    }

    #[test]
    fn a_height_gauge_finds_the_top_of_a_lattice_block() {
        let s = 0.05;
        let config = resting_config(s);
        // 0.5 × 0.4 × 0.5 m of fluid: its surface at y = 0.4.
        let positions = lattice_block(Vec3::ZERO, [10, 8, 10], s);
        let sim =
            Simulation::new(config.clone(), positions.clone(), vec![Vec3::ZERO; 800]).unwrap();
        let probes = ProbeSet::new(
            &config,
            vec![Probe {
                name: "H".into(),
                kind: ProbeKind::Height {
                    foot: Vec3::new(0.25, 0.0, 0.25),
                    axis: 1,
                    length: 1.0,
                    surface: SurfaceRule::Highest,
                },
            }],
        )
        .unwrap();
        let height = probes.read(&sim)[0];
        assert!((height - 0.4).abs() < 0.5 * s as f64, "height {height}");
    }

    #[test]
    fn a_height_gauge_on_a_dry_floor_under_a_lid_reads_zero() {
        let s = 0.05;
        for model in [WallModel::DensityMap, WallModel::Particles] {
            let mut config = resting_config(s);
            config.wall_model = model;
            // Water in x < 0.25 only; the gauge at x = 0.4 stands on the dry floor, its line
            // running up to the closed box's lid.
            let positions = lattice_block(Vec3::ZERO, [5, 8, 10], s);
            let n = positions.len();
            let sim = Simulation::new(config.clone(), positions, vec![Vec3::ZERO; n]).unwrap();
            let gauge = |x: f32| Probe {
                name: format!("H{x}"),
                kind: ProbeKind::Height {
                    foot: Vec3::new(x, 0.0, 0.25),
                    axis: 1,
                    length: 1.0,
                    surface: SurfaceRule::Highest,
                },
            };
            let probes = ProbeSet::new(&config, vec![gauge(0.4), gauge(0.1)]).unwrap();
            let heights = probes.read(&sim);
            assert!(
                heights[0] < 0.5 * s as f64,
                "{model:?}: dry floor reads {}",
                heights[0]
            );
            assert!(
                (heights[1] - 0.4).abs() < 0.5 * s as f64,
                "{model:?}: {}",
                heights[1]
            );
        }
    }

    #[test]
    fn a_connected_gauge_ignores_water_above_that_does_not_touch_the_water_below() {
        let s = 0.05;
        let config = resting_config(s);
        // A 0.2 m layer on the floor and a 0.1 m slab floating from 0.5 to 0.6 m.
        let mut positions = lattice_block(Vec3::ZERO, [10, 4, 10], s);
        positions.extend(lattice_block(Vec3::new(0.0, 0.5, 0.0), [10, 2, 10], s));
        let n = positions.len();
        let sim = Simulation::new(config.clone(), positions, vec![Vec3::ZERO; n]).unwrap();
        let gauge = |name: &str, surface| Probe {
            name: name.into(),
            kind: ProbeKind::Height {
                foot: Vec3::new(0.25, 0.0, 0.25),
                axis: 1,
                length: 1.0,
                surface,
            },
        };
        let probes = ProbeSet::new(
            &config,
            vec![
                gauge("highest", SurfaceRule::Highest),
                gauge("connected", SurfaceRule::Connected),
            ],
        )
        .unwrap();
        let h = probes.read(&sim);
        assert!((h[0] - 0.6).abs() < 0.5 * s as f64, "highest: {}", h[0]);
        assert!((h[1] - 0.2).abs() < 0.5 * s as f64, "connected: {}", h[1]);
    }

    #[test]
    fn the_schedule_reads_each_interval_once_and_resumes_where_it_was() {
        let mut schedule = ProbeSchedule::new(0.01);
        let dt = 0.0015;
        let due: Vec<u32> = (1..=20).filter(|&k| schedule.due(k as f64 * dt)).collect();
        // After the first step, then the first step past 0.01, 0.02, ...
        assert_eq!(due, vec![1, 7, 14, 20]);
        // A run resumed at step 10 (t = 0.015) reads at the same steps as the whole run.
        let mut resumed = ProbeSchedule::resumed(0.01, 10.0 * dt);
        let due: Vec<u32> = (11..=20).filter(|&k| resumed.due(k as f64 * dt)).collect();
        assert_eq!(due, vec![14, 20]);
    }

    #[test]
    fn shepard_reproduces_a_linear_field_in_the_bulk() {
        let s = 0.05;
        let config = resting_config(s);
        let positions = lattice_block(Vec3::ZERO, [10, 10, 10], s);
        let n = positions.len();
        let state = State {
            positions: &positions,
            velocities: &vec![Vec3::ZERO; n],
            densities: &vec![1000.0; n],
            force_densities: &vec![1000.0; n],
            pressures: &positions.iter().map(|p| 100.0 * p.y).collect::<Vec<_>>(),
            filtered: None,
            mass: config.particle_mass,
            rest_density: 1000.0,
        };
        let kernel = sph_kernels::CubicSpline::new(config.support_radius);
        let at = Vec3::new(0.25, 0.27, 0.25);
        let p = shepard(&kernel, &state, at, |j| state.pressures[j] as f64);
        assert!((p - 27.0).abs() < 0.05, "p = {p}");
        assert_eq!(
            shepard(&kernel, &state, Vec3::splat(5.0), |_| 1.0),
            0.0,
            "nothing in reach"
        );
    }

    #[test]
    fn force_probes_need_a_solid_that_pushes() {
        let mut config = resting_config(0.05);
        let floor = |name: &str| Probe {
            name: name.into(),
            kind: ProbeKind::Force {
                solid: Solid::Wall(Face::MinY),
            },
        };
        assert!(ProbeSet::new(&config, vec![floor("F")]).is_ok());
        let missing = Probe {
            name: "box".into(),
            kind: ProbeKind::Force {
                solid: Solid::Obstacle(0),
            },
        };
        assert!(matches!(
            ProbeSet::new(&config, vec![missing]),
            Err(ProbeError::NoSuchObstacle { index: 0, .. })
        ));
        config.wall_model = WallModel::Projection;
        assert!(matches!(
            ProbeSet::new(&config, vec![floor("F")]),
            Err(ProbeError::NoWallForce { .. })
        ));
    }

    #[test]
    fn the_walls_forces_add_up_to_the_whole_boundarys() {
        let pressures_models = [
            crate::WallPressure::Akinci,
            crate::WallPressure::Extrapolated { filter_time: 0.2 },
        ];
        for (model, wall_pressure) in [WallModel::DensityMap, WallModel::Particles]
            .into_iter()
            .flat_map(|m| pressures_models.map(|p| (m, p)))
        {
            let s = 0.05;
            let mut config = resting_config(s);
            config.wall_model = model;
            config.wall_pressure = wall_pressure;
            // Particles near the floor, a side wall and a corner, with pressures.
            let positions = vec![
                Vec3::new(0.25, 0.02, 0.25),
                Vec3::new(0.03, 0.5, 0.25),
                Vec3::new(0.02, 0.03, 0.04),
            ];
            let pressures = [500.0f32, 300.0, 800.0];
            let densities = [1000.0f32; 3];
            let whole = WallBoundary::for_solver(&config).unwrap();
            let total = crate::diagnostics::wall_pressure_force(
                &positions,
                &pressures,
                None,
                &densities,
                config.particle_mass,
                &whole,
            );
            let sum = Face::ALL.iter().fold(DVec3::ZERO, |sum, &face| {
                let part = WallBoundary::for_solid(&config, Solid::Wall(face)).unwrap();
                sum + crate::diagnostics::wall_pressure_force(
                    &positions,
                    &pressures,
                    None,
                    &densities,
                    config.particle_mass,
                    &part,
                )
            });
            if model == WallModel::DensityMap {
                // The faces' shares of the product rule are an exact split.
                assert!(
                    (sum - total).length() < 1e-6 * total.length(),
                    "{sum} vs {total}"
                );
            } else {
                // Edge and corner particles count for every wall they lie beyond: the floor
                // particle (away from the edges) is exact, the corner one is over-counted.
                let floor = WallBoundary::for_solid(&config, Solid::Wall(Face::MinY)).unwrap();
                let alone = |b: &WallBoundary| {
                    crate::diagnostics::wall_pressure_force(
                        &positions[..1],
                        &pressures[..1],
                        None,
                        &densities[..1],
                        config.particle_mass,
                        b,
                    )
                };
                assert!((alone(&floor) - alone(&whole)).length() < 1e-6 * alone(&whole).length());
                assert!(sum.length() >= total.length());
            }
        }
    }
}
