//! Validation of a parsed scene and its conversion into a solver configuration and particles.

use crate::format::{
    AxisName, Eos, FluidBlock, InitialDensity, IntegratorName, KernelFamilyName, MethodName,
    ProbeSpec, Scene, SurfaceName, Vector, ViscosityModelName, WallName, WallPressureName,
    WallsName,
};
use crate::locate::{Segment, locate};
use crate::{Location, SceneError};
use glam::Vec3;
use sph_solver::probes::{Probe, ProbeKind, SurfaceRule};
use sph_solver::{
    BoxContainer, EquationOfState, Face, Integrator, KernelFamily, Method, NeighborAlgorithm,
    Obstacle, PressureSolverSettings, Solid, SolverConfig, TimeStepping, ViscosityModel, WallModel,
    WallPressure,
};
use std::path::{Path, PathBuf};

/// The most particles a scene may ask for (about 10 GB of state at the solver's ~200 bytes per
/// particle); larger requests are refused before anything is allocated.
pub const MAX_PARTICLES: u64 = 50_000_000;
/// Largest accepted support radius in particle spacings (≈ 900 neighbours at 6).
pub const MAX_SUPPORT_OVER_SPACING: f32 = 6.0;

/// Farthest a fluid block or the domain may reach from the origin, in particle spacings: f32
/// positions there still resolve 1/64 of a spacing (2²³ ulps per unit, / 64). Farther out,
/// neighbouring particles would round onto each other (and the neighbour grid's cell
/// coordinates overflow).
const MAX_COORDINATE_IN_SPACINGS: f32 = 131_072.0;

/// Changes applied on top of a scene file (the CLI's flags).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// A new particle spacing; the support radius scales with it (constant neighbour count) and
    /// a given particle mass scales with its cube (constant density).
    pub spacing: Option<f32>,
    /// A different pressure solver than the scene's (the default particle mass depends on the
    /// method's density kernel, so this must be known before sampling).
    pub method: Option<Method>,
}

/// A scene ready to simulate: the solver's configuration and the initial particles.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// Scene name.
    pub name: String,
    /// Solver configuration.
    pub config: SolverConfig,
    /// Initial positions.
    pub positions: Vec<Vec3>,
    /// Initial velocities.
    pub velocities: Vec<Vec3>,
    /// Particle spacing actually used (m).
    pub spacing: f32,
    /// Simulated duration (s).
    pub duration: f64,
    /// Steps between output frames.
    pub output_every: u32,
    /// The scene's probes (empty for none), ready for `sph_solver::probes::ProbeSet::new`.
    pub probes: Vec<Probe>,
    /// Probe sampling interval in simulated seconds.
    pub probe_every_s: f64,
}

/// The default probe sampling interval (s): 1 kHz, the rate of SPHERIC Test 2's measurements.
pub const DEFAULT_PROBE_INTERVAL: f64 = 0.001;

/// A parsed scene together with its source text, so that errors can point into it.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The scene as parsed.
    pub scene: Scene,
    source: String,
    file: Option<PathBuf>,
}

/// Reads and parses a scene file (see [`LoadedScene::build`] for the semantic checks).
pub fn load(path: impl AsRef<Path>) -> Result<LoadedScene, SceneError> {
    let path = path.as_ref();
    let source = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&source, Some(path))
}

/// Parses scene text; `file` is only used in error messages.
pub fn parse(source: &str, file: Option<&Path>) -> Result<LoadedScene, SceneError> {
    let options =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    let scene: Scene = options.from_str(source).map_err(|e| {
        let position = skip_whitespace(
            source,
            crate::Position {
                line: e.span.start.line,
                column: e.span.start.col,
            },
        );
        // RON's message names the type, not where it sits in the scene: add the field's path.
        let field = crate::locate::path_at(source, position);
        SceneError::Syntax {
            location: Location {
                file: file.map(Path::to_path_buf),
                position: Some(position),
            },
            message: if field.is_empty() {
                e.code.to_string()
            } else {
                format!("in `{field}`: {}", e.code)
            },
        }
    })?;
    Ok(LoadedScene {
        scene,
        source: source.to_owned(),
        file: file.map(Path::to_path_buf),
    })
}

/// RON reports some errors at the blank before the offending value: point at the value.
fn skip_whitespace(source: &str, at: crate::Position) -> crate::Position {
    let Some(line) = source.lines().nth(at.line.saturating_sub(1)) else {
        return at;
    };
    let blanks = line
        .chars()
        .skip(at.column.saturating_sub(1))
        .take_while(|c| c.is_whitespace())
        .count();
    if at.column.saturating_sub(1) + blanks < line.chars().count() {
        crate::Position {
            line: at.line,
            column: at.column + blanks,
        }
    } else {
        at
    }
}

/// A field path such as `fluid[1].max`, kept as segments for [`locate`].
struct FieldPath(Vec<Segment<'static>>);

impl FieldPath {
    fn of(segments: &[Segment<'static>]) -> Self {
        Self(segments.to_vec())
    }
    fn text(&self) -> String {
        let mut s = String::new();
        for seg in &self.0 {
            match seg {
                Segment::Field(f) => {
                    if !s.is_empty() {
                        s.push('.');
                    }
                    s.push_str(f);
                }
                Segment::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }
}

fn vec3(v: Vector) -> Vec3 {
    Vec3::from_array(v)
}

impl LoadedScene {
    /// The file the scene came from.
    pub fn file(&self) -> Option<&Path> {
        self.file.as_deref()
    }

    /// The scene's source text, as parsed.
    pub fn source(&self) -> &str {
        &self.source
    }

    fn invalid(&self, path: &[Segment<'static>], message: impl Into<String>) -> SceneError {
        let path = FieldPath::of(path);
        SceneError::Invalid {
            location: Location {
                file: self.file.clone(),
                position: locate(&self.source, &path.0),
            },
            field: path.text(),
            message: message.into(),
        }
    }

    fn positive(&self, path: &[Segment<'static>], value: f64) -> Result<(), SceneError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(path, format!("must be positive and finite, got {value}")))
        }
    }

    /// [`Self::positive`] for an `f32`, shown as written (`-0.05`, not `-0.05000000074505806`).
    fn positive_f32(&self, path: &[Segment<'static>], value: f32) -> Result<(), SceneError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(path, format!("must be positive and finite, got {value}")))
        }
    }

    fn finite_vector(&self, path: &[Segment<'static>], v: Vector) -> Result<(), SceneError> {
        if v.iter().all(|c| c.is_finite()) {
            Ok(())
        } else {
            Err(self.invalid(path, format!("must be finite, got {v:?}")))
        }
    }

    /// A point no farther from the origin than f32 resolves at this spacing.
    fn resolvable(
        &self,
        path: &[Segment<'static>],
        v: Vector,
        spacing: f32,
    ) -> Result<(), SceneError> {
        let far = v.iter().fold(0.0f32, |m, c| m.max(c.abs()));
        if far <= MAX_COORDINATE_IN_SPACINGS * spacing {
            Ok(())
        } else {
            Err(self.invalid(
                path,
                format!(
                    "{v:?} lies {:.3e} particle spacings from the origin: f32 positions that far out cannot resolve the spacing {spacing} (at most {MAX_COORDINATE_IN_SPACINGS} spacings are accepted)",
                    far / spacing
                ),
            ))
        }
    }

    fn unit_interval(&self, path: &[Segment<'static>], value: f32) -> Result<(), SceneError> {
        if (0.0..=1.0).contains(&value) {
            Ok(())
        } else {
            Err(self.invalid(path, format!("must lie in [0, 1], got {value}")))
        }
    }

    /// The particle spacing after overrides.
    pub fn spacing(&self, overrides: &Overrides) -> f32 {
        overrides.spacing.unwrap_or(self.scene.particles.spacing)
    }

    /// Particle counts per axis of every block, after validating the block geometry.
    fn block_counts(&self, spacing: f32) -> Result<Vec<[u64; 3]>, SceneError> {
        use Segment::*;
        let original = self.scene.particles.spacing;
        let mut all = Vec::new();
        for (b, block) in self.scene.fluid.iter().enumerate() {
            self.finite_vector(&[Field("fluid"), Index(b), Field("min")], block.min)?;
            self.resolvable(
                &[Field("fluid"), Index(b), Field("min")],
                block.min,
                spacing,
            )?;
            self.finite_vector(
                &[Field("fluid"), Index(b), Field("velocity")],
                block.velocity,
            )?;
            let extent = match (block.max, block.counts) {
                (Some(_), Some(_)) => {
                    return Err(self.invalid(
                        &[Field("fluid"), Index(b), Field("counts")],
                        "cannot be given together with `max`: give one of them",
                    ));
                }
                (None, None) => {
                    return Err(self.invalid(
                        &[Field("fluid"), Index(b)],
                        "needs either `max` or `counts`",
                    ));
                }
                (Some(max), None) => {
                    self.finite_vector(&[Field("fluid"), Index(b), Field("max")], max)?;
                    self.resolvable(&[Field("fluid"), Index(b), Field("max")], max, spacing)?;
                    let extent = vec3(max) - vec3(block.min);
                    if !extent.cmpgt(Vec3::ZERO).all() {
                        return Err(self.invalid(
                            &[Field("fluid"), Index(b), Field("max")],
                            format!("{max:?} must exceed `min` {:?} on every axis", block.min),
                        ));
                    }
                    extent
                }
                (None, Some(counts)) => {
                    if counts.contains(&0) {
                        return Err(self.invalid(
                            &[Field("fluid"), Index(b), Field("counts")],
                            format!("must be at least 1 on every axis, got {counts:?}"),
                        ));
                    }
                    // The block's volume is fixed by the file's spacing; a new spacing resamples it.
                    Vec3::new(counts[0] as f32, counts[1] as f32, counts[2] as f32) * original
                }
            };
            // Rounded to whole particles; where rounding up would carry a block given by `max`
            // through the domain's wall (`max` at or inside it), one particle fewer, so that a
            // block filling a tank stays inside it at any `--spacing`.
            let wall = self.scene.domain.as_ref().map(|d| d.max);
            let counts = [0, 1, 2].map(|a| {
                let n = (extent[a] as f64 / spacing as f64).round().max(0.0) as u64;
                let top = block.min[a] as f64 + n as f64 * spacing as f64;
                match (block.max, wall) {
                    (Some(max), Some(wall))
                        if max[a] <= wall[a] && top > wall[a] as f64 + 1e-3 * spacing as f64 =>
                    {
                        n.saturating_sub(1)
                    }
                    _ => n,
                }
            });
            if counts.contains(&0) {
                return Err(self.invalid(
                    &[Field("fluid"), Index(b)],
                    format!("is thinner than one particle spacing ({spacing}) along some axis: extent {extent}"),
                ));
            }
            all.push(counts);
        }
        Ok(all)
    }

    /// How many particles the scene creates with these overrides (without creating them).
    pub fn particle_count(&self, overrides: &Overrides) -> Result<u64, SceneError> {
        let spacing = self.spacing(overrides);
        self.positive_f32(
            &[Segment::Field("particles"), Segment::Field("spacing")],
            spacing,
        )?;
        Ok(self
            .block_counts(spacing)?
            .iter()
            .map(|c| c[0].saturating_mul(c[1]).saturating_mul(c[2]))
            .fold(0u64, u64::saturating_add))
    }

    /// Validates every field and builds the solver configuration and initial particles.
    pub fn build(&self, overrides: &Overrides) -> Result<Setup, SceneError> {
        use Segment::*;
        let s = &self.scene;
        let spacing = self.spacing(overrides);
        let scale = spacing / s.particles.spacing;
        self.positive_f32(&[Field("particles"), Field("spacing")], s.particles.spacing)?;
        if let Some(new) = overrides.spacing
            && !(new.is_finite() && new > 0.0)
        {
            return Err(SceneError::Invalid {
                location: Location {
                    file: self.file.clone(),
                    position: None,
                },
                field: "--spacing".into(),
                message: format!("must be positive and finite, got {new}"),
            });
        }
        self.positive_f32(
            &[Field("material"), Field("rest_density")],
            s.material.rest_density,
        )?;
        self.positive_f32(&[Field("kernel"), Field("support")], s.kernel.support)?;
        self.positive_f32(&[Field("time"), Field("dt")], s.time.dt)?;
        self.positive(&[Field("time"), Field("duration")], s.time.duration)?;
        self.finite_vector(&[Field("gravity")], s.gravity)?;
        if let Some(mass) = s.particles.mass {
            self.positive_f32(&[Field("particles"), Field("mass")], mass)?;
        }
        let ratio = s.kernel.support / s.particles.spacing;
        if ratio <= 1.0 {
            return Err(self.invalid(
                &[Field("kernel"), Field("support")],
                format!("{} is not larger than the particle spacing {}: particles at rest would have no neighbours", s.kernel.support, s.particles.spacing),
            ));
        }
        if ratio > MAX_SUPPORT_OVER_SPACING {
            return Err(self.invalid(
                &[Field("kernel"), Field("support")],
                format!(
                    "{} is {ratio:.1} particle spacings: about {:.0} neighbours per particle; at most {MAX_SUPPORT_OVER_SPACING} spacings are accepted",
                    s.kernel.support,
                    4.0 / 3.0 * std::f32::consts::PI * ratio.powi(3)
                ),
            ));
        }
        let viscosity = match (s.material.viscosity, s.material.kinematic_viscosity) {
            (Some(_), Some(_)) => {
                return Err(self.invalid(
                    &[Field("material"), Field("kinematic_viscosity")],
                    "cannot be given together with `viscosity`: give one of them",
                ));
            }
            (Some(mu), None) => {
                if !(mu.is_finite() && mu >= 0.0) {
                    return Err(self.invalid(
                        &[Field("material"), Field("viscosity")],
                        format!("must be zero or positive, got {mu}"),
                    ));
                }
                mu
            }
            (None, Some(nu)) => {
                if !(nu.is_finite() && nu >= 0.0) {
                    return Err(self.invalid(
                        &[Field("material"), Field("kinematic_viscosity")],
                        format!("must be zero or positive, got {nu}"),
                    ));
                }
                nu * s.material.rest_density
            }
            (None, None) => 0.0,
        };
        let viscosity_model = match s.material.viscosity_model {
            ViscosityModelName::Laplacian => ViscosityModel::MuellerLaplacian,
            ViscosityModelName::Laminar => ViscosityModel::Laminar,
            ViscosityModelName::Artificial { alpha } => {
                if !(alpha.is_finite() && alpha > 0.0 && alpha <= 1.0) {
                    return Err(self.invalid(
                        &[Field("material"), Field("viscosity_model"), Field("alpha")],
                        format!("must lie in (0, 1], got {alpha}"),
                    ));
                }
                ViscosityModel::Artificial { alpha }
            }
        };
        let eos = match s.material.eos {
            Eos::Linear { stiffness } => {
                self.positive_f32(
                    &[Field("material"), Field("eos"), Field("stiffness")],
                    stiffness,
                )?;
                EquationOfState::Linear { stiffness }
            }
            Eos::Tait {
                stiffness,
                exponent,
            } => {
                self.positive_f32(
                    &[Field("material"), Field("eos"), Field("stiffness")],
                    stiffness,
                )?;
                self.positive_f32(
                    &[Field("material"), Field("eos"), Field("exponent")],
                    exponent,
                )?;
                EquationOfState::Tait {
                    stiffness,
                    exponent,
                }
            }
        };
        let container = match &s.domain {
            None => None,
            Some(d) => {
                if let WallPressureName::Extrapolated { filter_s } = d.wall_pressure {
                    self.positive_f32(
                        &[Field("domain"), Field("wall_pressure"), Field("filter_s")],
                        filter_s,
                    )?;
                }
                self.finite_vector(&[Field("domain"), Field("min")], d.min)?;
                self.finite_vector(&[Field("domain"), Field("max")], d.max)?;
                self.resolvable(&[Field("domain"), Field("min")], d.min, spacing)?;
                self.resolvable(&[Field("domain"), Field("max")], d.max, spacing)?;
                if !vec3(d.min).cmplt(vec3(d.max)).all() {
                    return Err(self.invalid(
                        &[Field("domain"), Field("max")],
                        format!("{:?} must exceed `min` {:?} on every axis", d.max, d.min),
                    ));
                }
                self.unit_interval(&[Field("domain"), Field("restitution")], d.restitution)?;
                self.unit_interval(&[Field("domain"), Field("friction")], d.friction)?;
                let mut obstacles = Vec::with_capacity(d.obstacles.len());
                for (i, o) in d.obstacles.iter().enumerate() {
                    let at = |field| [Field("domain"), Field("obstacles"), Index(i), Field(field)];
                    self.finite_vector(&at("min"), o.min)?;
                    self.finite_vector(&at("max"), o.max)?;
                    self.resolvable(&at("min"), o.min, spacing)?;
                    self.resolvable(&at("max"), o.max, spacing)?;
                    let (lo, hi) = (vec3(o.min), vec3(o.max));
                    if !lo.cmplt(hi).all() {
                        return Err(self.invalid(
                            &at("max"),
                            format!("{:?} must exceed `min` {:?} on every axis", o.max, o.min),
                        ));
                    }
                    if !(lo.cmpge(vec3(d.min)).all() && hi.cmple(vec3(d.max)).all()) {
                        return Err(self.invalid(
                            &[Field("domain"), Field("obstacles"), Index(i)],
                            format!(
                                "spans {lo} to {hi}, which is not inside the domain {} to {}",
                                vec3(d.min),
                                vec3(d.max)
                            ),
                        ));
                    }
                    obstacles.push(Obstacle { min: lo, max: hi });
                }
                Some(BoxContainer {
                    min: vec3(d.min),
                    max: vec3(d.max),
                    restitution: d.restitution,
                    friction: d.friction,
                    obstacles,
                })
            }
        };
        if s.fluid.is_empty() {
            return Err(self.invalid(
                &[Field("fluid")],
                "is empty: a scene needs at least one block of fluid",
            ));
        }
        if let Some(every) = s.output.every
            && every == 0
        {
            return Err(self.invalid(&[Field("output"), Field("every")], "must be at least 1"));
        }

        let counts = self.block_counts(spacing)?;
        let total = counts
            .iter()
            .map(|c| c[0].saturating_mul(c[1]).saturating_mul(c[2]))
            .fold(0u64, u64::saturating_add);
        if total > MAX_PARTICLES {
            return Err(self.invalid(
                &[Field("particles"), Field("spacing")],
                format!("{spacing} gives {total} particles (about {:.1} GB); at most {MAX_PARTICLES} are accepted", total as f64 * 200.0 / 1e9),
            ));
        }
        let volumes: Vec<(Vec3, Vec3)> = self
            .scene
            .fluid
            .iter()
            .zip(&counts)
            .map(|(b, c)| {
                (
                    vec3(b.min),
                    vec3(b.min) + Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) * spacing,
                )
            })
            .collect();
        let slack = 1e-3 * spacing;
        for (b, (lo, hi)) in volumes.iter().enumerate() {
            self.resolvable(&[Field("fluid"), Index(b)], hi.to_array(), spacing)?;
            self.resolvable(&[Field("fluid"), Index(b)], lo.to_array(), spacing)?;
            if let Some(c) = &container
                && !(lo.cmpge(c.min - slack).all() && hi.cmple(c.max + slack).all())
            {
                return Err(self.invalid(
                    &[Field("fluid"), Index(b)],
                    format!(
                        "spans {lo} to {hi}, which is not inside the domain {} to {}",
                        c.min, c.max
                    ),
                ));
            }
            for (i, o) in container
                .iter()
                .flat_map(|c| c.obstacles.iter())
                .enumerate()
            {
                let overlap = hi.min(o.max) - lo.max(o.min);
                if overlap.cmpgt(Vec3::splat(slack)).all() {
                    return Err(self.invalid(
                        &[Field("fluid"), Index(b)],
                        format!("overlaps obstacle {i} (domain.obstacles[{i}]): fluid cannot start inside a solid"),
                    ));
                }
            }
            for (other, (lo2, hi2)) in volumes.iter().enumerate().take(b) {
                let overlap = hi.min(*hi2) - lo.max(*lo2);
                if overlap.cmpgt(Vec3::splat(slack)).all() {
                    return Err(self.invalid(
                        &[Field("fluid"), Index(b)],
                        format!("overlaps block {other}: overlapping particles would start at twice the rest density"),
                    ));
                }
            }
        }

        let method = overrides.method.unwrap_or(match s.method {
            MethodName::Wcsph => Method::Wcsph,
            MethodName::Pcisph => Method::Pcisph,
            MethodName::Dfsph => Method::Dfsph,
            MethodName::Pbf => Method::Pbf,
        });
        let kernel = match s.kernel.family {
            KernelFamilyName::Cubic => KernelFamily::CubicSpline,
            KernelFamilyName::WendlandC2 => KernelFamily::WendlandC2,
            KernelFamilyName::Mueller => KernelFamily::Mueller,
        };
        let gravity = vec3(s.gravity);

        let mut positions = Vec::with_capacity(total as usize);
        let mut velocities = Vec::with_capacity(total as usize);
        let mut every_block_hydrostatic = true;
        for (block, c) in self.scene.fluid.iter().zip(&counts) {
            let first = positions.len();
            sample_block(block, *c, spacing, container.as_ref(), &mut positions);
            velocities.resize(positions.len(), vec3(block.velocity));
            let at_rest = block.velocity == [0.0; 3];
            if method == Method::Wcsph
                && block.initial_density == InitialDensity::Hydrostatic
                && at_rest
                && gravity != Vec3::ZERO
            {
                compress_hydrostatically(
                    &mut positions[first..],
                    spacing,
                    gravity,
                    &eos,
                    s.material.rest_density,
                );
            } else {
                every_block_hydrostatic = false;
            }
        }

        // Default mass: a lattice particle sits exactly at rest density with the family's
        // density kernel (ρ0 s³ up to the kernel's discretisation error, 1 % for poly6 at h = 2s).
        let rest_mass = sph_solver::rest_mass(
            kernel,
            s.material.rest_density,
            spacing,
            s.kernel.support * scale,
        );
        let particle_mass = s.particles.mass.map_or(rest_mass, |m| m * scale.powi(3));
        // Every step limit of SPH (acoustic 0.4 h/c, advective 0.4 h/v, viscous h²/ν up to a
        // scale) shrinks with h, and `--spacing` scales h: the scene's step scales with it, so
        // that a refined run is exactly as stable as the scene file's (frames stay as far apart
        // in time: `output.every` scales the other way).
        let dt = s.time.dt * scale;
        let time_stepping = match s.time.cfl {
            None => TimeStepping::Fixed,
            Some(cfl) => {
                self.positive_f32(&[Field("time"), Field("cfl")], cfl)?;
                let min = s.time.min_dt.map_or(dt / 1000.0, |m| m * scale);
                self.positive_f32(&[Field("time"), Field("min_dt")], min)?;
                if min > dt {
                    return Err(self.invalid(
                        &[Field("time"), Field("min_dt")],
                        format!("{min} exceeds the largest step `dt` {dt}"),
                    ));
                }
                TimeStepping::Adaptive { cfl, min, max: dt }
            }
        };
        let defaults = PressureSolverSettings::default();
        let given = &s.solver;
        let solver = PressureSolverSettings {
            tolerance: given.tolerance.unwrap_or(defaults.tolerance),
            divergence_tolerance: given
                .divergence_tolerance
                .unwrap_or(defaults.divergence_tolerance),
            min_iterations: given.min_iterations.unwrap_or(defaults.min_iterations),
            max_iterations: given.max_iterations.unwrap_or(defaults.max_iterations),
            pbf_iterations: given.pbf_iterations.unwrap_or(defaults.pbf_iterations),
            pbf_relaxation: given.pbf_relaxation.unwrap_or(defaults.pbf_relaxation),
            pbf_artificial_pressure: given
                .pbf_artificial_pressure
                .unwrap_or(defaults.pbf_artificial_pressure),
            xsph_viscosity: given.xsph_viscosity.unwrap_or(defaults.xsph_viscosity),
            warm_start: given.warm_start.unwrap_or(defaults.warm_start),
            warm_start_bound: given.warm_start_bound.or(defaults.warm_start_bound),
            pcisph_warm_start: given
                .pcisph_warm_start
                .unwrap_or(defaults.pcisph_warm_start),
            dfsph_signed_sweep: given
                .dfsph_signed_sweep
                .unwrap_or(defaults.dfsph_signed_sweep),
            pbf_signed_sweep: given.pbf_signed_sweep.unwrap_or(defaults.pbf_signed_sweep),
            pcisph_interpolated_stop: given
                .pcisph_interpolated_stop
                .unwrap_or(defaults.pcisph_interpolated_stop),
            dfsph_divergence_warm_start: given
                .dfsph_divergence_warm_start
                .unwrap_or(defaults.dfsph_divergence_warm_start),
        };
        for (field, value) in [
            ("tolerance", solver.tolerance),
            ("divergence_tolerance", solver.divergence_tolerance),
        ] {
            self.positive_f32(&[Field("solver"), Field(field)], value)?;
        }
        if solver.max_iterations == 0 || solver.min_iterations > solver.max_iterations {
            return Err(self.invalid(
                &[Field("solver"), Field("max_iterations")],
                format!(
                    "must be at least 1 and at least `min_iterations` ({})",
                    solver.min_iterations
                ),
            ));
        }
        if solver.pbf_iterations == 0 {
            return Err(self.invalid(
                &[Field("solver"), Field("pbf_iterations")],
                "must be at least 1",
            ));
        }
        for (field, value) in [
            ("pbf_relaxation", solver.pbf_relaxation),
            ("pbf_artificial_pressure", solver.pbf_artificial_pressure),
            ("xsph_viscosity", solver.xsph_viscosity),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(self.invalid(
                    &[Field("solver"), Field(field)],
                    format!("must be zero or positive, got {value}"),
                ));
            }
        }
        if let Some(bound) = solver.warm_start_bound {
            self.positive_f32(&[Field("solver"), Field("warm_start_bound")], bound)?;
        }
        for (field, value, default) in [
            (
                "dfsph_signed_sweep",
                solver.dfsph_signed_sweep,
                defaults.dfsph_signed_sweep,
            ),
            (
                "pbf_signed_sweep",
                solver.pbf_signed_sweep,
                defaults.pbf_signed_sweep,
            ),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(self.invalid(
                    &[Field("solver"), Field(field)],
                    format!(
                        "must be at least 0 and at most 1 (a relaxation factor; {default} is the default, 0 turns it off), got {value}"
                    ),
                ));
            }
        }
        if !(0.0..1.0).contains(&solver.pcisph_warm_start) {
            return Err(self.invalid(
                &[Field("solver"), Field("pcisph_warm_start")],
                format!(
                    "must be at least 0 and below 1 (a share of the last step's pressure), got {}",
                    solver.pcisph_warm_start
                ),
            ));
        }
        if !(0.0..=1.0).contains(&solver.dfsph_divergence_warm_start) {
            return Err(self.invalid(
                &[Field("solver"), Field("dfsph_divergence_warm_start")],
                format!(
                    "must be at least 0 and at most 1 (a share of the last step's divergence stiffness), got {}",
                    solver.dfsph_divergence_warm_start
                ),
            ));
        }
        let output_every = s.output.every.map_or_else(
            || ((1.0 / 60.0) / dt as f64).round().max(1.0) as u32,
            |every| (every as f64 / scale as f64).round().max(1.0) as u32,
        );
        let energy_growth_limit = match s.blow_up.energy_growth {
            None => Some(DEFAULT_ENERGY_GROWTH),
            Some(limit) => {
                if !(limit.is_finite() && limit > 0.0) {
                    return Err(self.invalid(
                        &[Field("blow_up"), Field("energy_growth")],
                        format!("must be positive and finite (0.1 = 10 %), got {limit}"),
                    ));
                }
                Some(limit)
            }
        };
        let settling = match s.time.settling {
            None if every_block_hydrostatic
                && s.domain.as_ref().is_some_and(|d| {
                    d.walls != WallsName::Projection
                        && d.wall_pressure == WallPressureName::Akinci
                        && d.obstacles.is_empty()
                })
                && container
                    .as_ref()
                    .is_some_and(|c| fills_across(&volumes, c, gravity, spacing)) =>
            {
                Some(EQUILIBRIUM_START)
            }
            None => None,
            Some(settling) => {
                if !(settling.duration.is_finite() && settling.duration >= 0.0) {
                    return Err(self.invalid(
                        &[Field("time"), Field("settling"), Field("duration")],
                        format!(
                            "must be zero or positive and finite (s), got {}",
                            settling.duration
                        ),
                    ));
                }
                self.positive_f32(
                    &[Field("time"), Field("settling"), Field("time_constant")],
                    settling.time_constant,
                )?;
                if settling.time_constant <= dt {
                    return Err(self.invalid(
                        &[Field("time"), Field("settling"), Field("time_constant")],
                        format!(
                            "must be longer than the step ({dt} s): a drag that stops every particle each step freezes the fluid instead of letting it settle, got {}",
                            settling.time_constant
                        ),
                    ));
                }
                Some(sph_solver::Settling {
                    duration: settling.duration,
                    time_constant: settling.time_constant,
                    before_start: settling.before_start,
                })
            }
        };
        let config = SolverConfig {
            support_radius: s.kernel.support * scale,
            particle_mass,
            rest_density: s.material.rest_density,
            viscosity,
            viscosity_model,
            eos,
            clamp_negative_pressure: s.material.clamp_negative_pressure,
            gravity,
            integrator: match s.integrator {
                IntegratorName::ForwardEuler => Integrator::ForwardEuler,
                IntegratorName::SymplecticEuler => Integrator::SymplecticEuler,
                IntegratorName::LeapFrog => Integrator::LeapFrog,
            },
            time_step: dt,
            container,
            method,
            kernel,
            energy_growth_limit,
            settling,
            time_stepping,
            solver,
            wall_model: match s.domain.as_ref().map(|d| d.walls) {
                Some(WallsName::DensityMap) => WallModel::DensityMap,
                Some(WallsName::Particles) => WallModel::Particles,
                Some(WallsName::Projection) | None => WallModel::Projection,
            },
            wall_pressure: match s.domain.as_ref().map(|d| d.wall_pressure) {
                Some(WallPressureName::Extrapolated { filter_s }) => WallPressure::Extrapolated {
                    filter_time: filter_s,
                },
                Some(WallPressureName::Akinci) | None => WallPressure::Akinci,
            },
            neighbor_search: NeighborAlgorithm::Grid,
            reorder_every: 25,
            speed_limit: None,
        };
        let (probes, probe_every_s) = self.probes(&config)?;
        Ok(Setup {
            name: s.name.clone(),
            config,
            positions,
            velocities,
            spacing,
            duration: s.time.duration,
            output_every,
            probes,
            probe_every_s,
        })
    }

    /// The `probes` section, validated against the domain: every point inside it and outside
    /// the obstacles, names unique and usable as CSV columns, every solid present.
    fn probes(&self, config: &SolverConfig) -> Result<(Vec<Probe>, f64), SceneError> {
        use Segment::*;
        let Some(settings) = &self.scene.probes else {
            return Ok((Vec::new(), DEFAULT_PROBE_INTERVAL));
        };
        let every = settings.every_s.unwrap_or(DEFAULT_PROBE_INTERVAL);
        self.positive(&[Field("probes"), Field("every_s")], every)?;
        let container = config.container.as_ref();
        let mut probes = Vec::with_capacity(settings.list.len());
        for (i, spec) in settings.list.iter().enumerate() {
            let path =
                |field: &'static str| [Field("probes"), Field("list"), Index(i), Field(field)];
            let name = match spec {
                ProbeSpec::Pressure { name, .. }
                | ProbeSpec::Height { name, .. }
                | ProbeSpec::Velocity { name, .. }
                | ProbeSpec::Force { name, .. } => name.clone(),
            };
            if name.is_empty()
                || !name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
            {
                return Err(self.invalid(
                    &path("name"),
                    format!("{name:?} must be a non-empty column name of letters, digits, `_`, `-` and `.`"),
                ));
            }
            if let Some(first) = probes.iter().position(|p: &Probe| p.name == name) {
                return Err(self.invalid(
                    &path("name"),
                    format!(
                        "{name:?} is already the name of probe {first}: the CSV columns must differ"
                    ),
                ));
            }
            // A point the probe reads from: inside the domain and not inside an obstacle (on an
            // obstacle's face is where a pressure sensor sits).
            let point = |field: &'static str, v: Vector| -> Result<Vec3, SceneError> {
                self.finite_vector(&path(field), v)?;
                let p = vec3(v);
                if let Some(c) = container {
                    let slack = 1e-4 * config.support_radius;
                    if !(p.cmpge(c.min - slack).all() && p.cmple(c.max + slack).all()) {
                        return Err(self.invalid(
                            &path(field),
                            format!("{p} is outside the domain {} to {}", c.min, c.max),
                        ));
                    }
                    for (k, o) in c.obstacles.iter().enumerate() {
                        let inner = Obstacle {
                            min: o.min + slack,
                            max: o.max - slack,
                        };
                        if inner.contains(p) {
                            return Err(self.invalid(
                                &path(field),
                                format!("{p} is inside obstacle {k} (domain.obstacles[{k}]), where there is no fluid to read: put it on a face"),
                            ));
                        }
                    }
                }
                Ok(p)
            };
            let kind = match spec {
                ProbeSpec::Pressure { at, .. } => ProbeKind::Pressure {
                    at: point("at", *at)?,
                },
                ProbeSpec::Velocity { at, .. } => ProbeKind::Velocity {
                    at: point("at", *at)?,
                },
                ProbeSpec::Height {
                    x,
                    z,
                    at,
                    axis,
                    surface,
                    ..
                } => {
                    let Some(c) = container else {
                        return Err(self.invalid(
                            &[Field("probes"), Field("list"), Index(i)],
                            "a height gauge needs a domain: its line runs to the domain's far wall",
                        ));
                    };
                    let (foot, axis) = match (x, z, at) {
                        (Some(x), Some(z), None) => {
                            if axis.is_some() {
                                return Err(self.invalid(
                                    &path("axis"),
                                    "goes with `at`: a gauge given by `x` and `z` runs along y",
                                ));
                            }
                            (point("x", [*x, c.min.y, *z])?, 1)
                        }
                        (None, None, Some(at)) => {
                            let axis = match axis {
                                Some(AxisName::X) => 0,
                                Some(AxisName::Y) => 1,
                                Some(AxisName::Z) => 2,
                                None => {
                                    let g = config.gravity;
                                    let axis = g.abs().max_position();
                                    if g[axis] >= 0.0 {
                                        return Err(self.invalid(
                                            &path("at"),
                                            "needs an `axis`: gravity does not point down an axis",
                                        ));
                                    }
                                    axis
                                }
                            };
                            (point("at", *at)?, axis)
                        }
                        _ => {
                            return Err(self.invalid(
                                &[Field("probes"), Field("list"), Index(i)],
                                "a height gauge takes either `x` and `z`, or `at` (and `axis`)",
                            ));
                        }
                    };
                    ProbeKind::Height {
                        foot,
                        axis,
                        length: c.max[axis] - foot[axis],
                        surface: match surface {
                            None | Some(SurfaceName::Highest) => SurfaceRule::Highest,
                            Some(SurfaceName::Connected) => SurfaceRule::Connected,
                        },
                    }
                }
                ProbeSpec::Force { obstacle, wall, .. } => {
                    let Some(c) = container else {
                        return Err(self.invalid(
                            &[Field("probes"), Field("list"), Index(i)],
                            "a force probe needs a domain with the solid it measures",
                        ));
                    };
                    let solid = match (obstacle, wall) {
                        (Some(k), None) => {
                            if *k >= c.obstacles.len() {
                                return Err(self.invalid(
                                    &path("obstacle"),
                                    format!(
                                        "is {k}, but the domain has {} obstacles (counted from 0)",
                                        c.obstacles.len()
                                    ),
                                ));
                            }
                            Solid::Obstacle(*k)
                        }
                        (None, Some(w)) => {
                            if config.wall_model == WallModel::Projection {
                                return Err(self.invalid(
                                    &path("wall"),
                                    "cannot be measured: `walls: Projection` only puts particles back and exerts no pressure force (use DensityMap or Particles)",
                                ));
                            }
                            Solid::Wall(match w {
                                WallName::MinX => Face::MinX,
                                WallName::MaxX => Face::MaxX,
                                WallName::MinY => Face::MinY,
                                WallName::MaxY => Face::MaxY,
                                WallName::MinZ => Face::MinZ,
                                WallName::MaxZ => Face::MaxZ,
                            })
                        }
                        _ => {
                            return Err(self.invalid(
                                &[Field("probes"), Field("list"), Index(i)],
                                "a force probe takes one of `obstacle: k` or `wall: MinY` (or another wall)",
                            ));
                        }
                    };
                    ProbeKind::Force { solid }
                }
            };
            probes.push(Probe { name, kind });
        }
        Ok((probes, every))
    }
}

/// The default [`sph_solver::SolverConfig::energy_growth_limit`] of a scene: 10 % above the
/// initial kinetic + potential energy.
pub const DEFAULT_ENERGY_GROWTH: f64 = 0.1;

/// The settling a WCSPH tank gets by default (`time: (settling)` absent): one second of drag
/// `−v/τ`, τ = 0.1 s, before `t = 0` (`before_start`), so that the run starts at rest from the
/// discrete equilibrium of the method and Akinci's wall term rather than from the continuum's
/// hydrostatic profile, from which that column rings in its first acoustic mode for tens of
/// seconds (its bottom layer sinks from half a spacing to a tenth above the floor; issue 14,
/// docs/validation.md "An equilibrium start"). A tank is water that all starts at rest at the
/// hydrostatic profile (WCSPH under gravity), between density-map or particle walls with
/// Akinci's term and no obstacle, every block spanning the container across gravity. The
/// times are physical (not scaled by `--spacing`) and were chosen on the bundled tank (0.6 m
/// deep: its first mode has a period of 0.065 s, its sloshing modes about 0.7 s); `settling:
/// (duration: 0.0, time_constant: 0.1)` turns it off. The extrapolated wall pressure balances
/// the hydrostatic start itself and gets none.
pub const EQUILIBRIUM_START: sph_solver::Settling = sph_solver::Settling {
    duration: 1.0,
    time_constant: 0.1,
    before_start: true,
};

/// Whether every block spans the container in each direction across `gravity` (to half a
/// spacing): water held by walls on every side, which is at rest in equilibrium, unlike a dam
/// break's column. False for a gravity that is not along an axis.
fn fills_across(
    volumes: &[(Vec3, Vec3)],
    container: &BoxContainer,
    gravity: Vec3,
    spacing: f32,
) -> bool {
    let along = gravity.abs();
    let axis = if along.x > 0.0 && along.y == 0.0 && along.z == 0.0 {
        0
    } else if along.y > 0.0 && along.x == 0.0 && along.z == 0.0 {
        1
    } else if along.z > 0.0 && along.x == 0.0 && along.y == 0.0 {
        2
    } else {
        return false;
    };
    let slack = 0.5 * spacing;
    volumes.iter().all(|(lo, hi)| {
        (0..3).filter(|&a| a != axis).all(|a| {
            (lo[a] - container.min[a]).abs() <= slack && (hi[a] - container.max[a]).abs() <= slack
        })
    })
}

/// Moves a block's particles (a lattice of `spacing`, at rest density) closer together along
/// `gravity` so that its density follows the hydrostatic profile `ρ(d) = EOS⁻¹(ρ0 |g| d)` at depth
/// `d` below the block's top, anchored at the block's bottom: a layer of lattice thickness `du`
/// at depth `d` becomes `du ρ0/ρ(d)` thick, so each layer keeps its mass.
fn compress_hydrostatically(
    positions: &mut [Vec3],
    spacing: f32,
    gravity: Vec3,
    eos: &EquationOfState,
    rest_density: f32,
) {
    if positions.is_empty() {
        return;
    }
    let g = gravity.length() as f64;
    let up = -gravity.normalize();
    let heights: Vec<f64> = positions.iter().map(|x| up.dot(*x) as f64).collect();
    let half = 0.5 * spacing as f64;
    let bottom = heights.iter().copied().fold(f64::INFINITY, f64::min) - half;
    let top = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max) + half;
    let rho0 = rest_density as f64;
    let ratio_at = |u: f64| {
        let depth = (top - u).max(0.0);
        rho0 / eos.density_for_pressure((rho0 * g * depth) as f32, rest_density) as f64
    };
    // ∫ ρ0/ρ du from the bottom to each lattice height, by the midpoint rule on 1/16-spacing
    // slices, tabulated once for the block.
    let slices = (((top - bottom) / spacing as f64) * 16.0).ceil().max(1.0) as usize;
    let du = (top - bottom) / slices as f64;
    let mut integral = Vec::with_capacity(slices + 1);
    integral.push(0.0);
    for k in 0..slices {
        let u = bottom + (k as f64 + 0.5) * du;
        integral.push(integral[k] + ratio_at(u) * du);
    }
    for (x, &u) in positions.iter_mut().zip(&heights) {
        let t = ((u - bottom) / du).clamp(0.0, slices as f64);
        let k = (t.floor() as usize).min(slices - 1);
        let compressed = integral[k] + (integral[k + 1] - integral[k]) * (t - k as f64);
        *x += up * ((compressed - (u - bottom)) as f32);
    }
}

/// Cell-centred samples of a block; samples are clamped into the container so that rounding
/// at a wall never starts a particle outside it.
fn sample_block(
    block: &FluidBlock,
    counts: [u64; 3],
    spacing: f32,
    container: Option<&BoxContainer>,
    out: &mut Vec<Vec3>,
) {
    let min = vec3(block.min);
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                let mut p = min + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * spacing;
                if let Some(c) = container {
                    p = p.clamp(c.min, c.max);
                }
                out.push(p);
            }
        }
    }
}
