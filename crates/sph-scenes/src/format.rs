//! The scene file format: serde types mirroring the RON text one to one.
//!
//! Every struct rejects unknown fields; optional fields have the defaults documented on them.

use serde::Deserialize;

/// A 3-vector written `(x, y, z)`.
pub type Vector = [f32; 3];

/// A whole scene: what to simulate and how.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name, used for output file names and reports.
    pub name: String,
    /// Free text shown by `sph check`.
    #[serde(default)]
    pub description: String,
    /// The box the fluid lives in (walls on all six sides); `None` leaves the fluid unbounded.
    #[serde(default)]
    pub domain: Option<Domain>,
    /// Blocks of fluid particles (at least one).
    pub fluid: Vec<FluidBlock>,
    /// How particles sample the fluid.
    pub particles: ParticleSampling,
    /// Material parameters.
    pub material: Material,
    /// Smoothing kernel.
    pub kernel: KernelSettings,
    /// Gravitational acceleration (m/s²); default `(0, -9.81, 0)` (y is up).
    #[serde(default = "default_gravity")]
    pub gravity: Vector,
    /// Pressure solver; default `Wcsph`.
    #[serde(default)]
    pub method: MethodName,
    /// Settings of the iterative pressure solvers (PCISPH, DFSPH, PBF); defaults for all.
    #[serde(default)]
    pub solver: SolverSettings,
    /// Time integrator; default `SymplecticEuler`.
    #[serde(default)]
    pub integrator: IntegratorName,
    /// Time stepping.
    pub time: TimeSettings,
    /// Output cadence.
    #[serde(default)]
    pub output: OutputSettings,
    /// Blow-up detection beyond non-finite values, the speed limit and escapes.
    #[serde(default)]
    pub blow_up: BlowUpSettings,
    /// Gauges and sensors read during the run and written to `probes.csv`; default none.
    #[serde(default)]
    pub probes: Option<ProbeSettings>,
}

/// Probes: what a gauge or sensor in an experiment reads, sampled at a fixed interval of
/// simulated time (independent of the frame output) and written as one CSV time series,
/// `probes.csv`, beside the frames (see `sph_solver::probes` for how each is read).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProbeSettings {
    /// Sampling interval in simulated seconds; default 0.001 (1 kHz). A sample is taken at the
    /// end of the first step that reaches each multiple of it, the first after the first step
    /// (before it the solver has computed no pressures).
    #[serde(default)]
    pub every_s: Option<f64>,
    /// The probes, each named (the CSV's columns start with the name).
    pub list: Vec<ProbeSpec>,
}

/// One probe as written in a scene file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum ProbeSpec {
    /// The fluid's pressure (Pa) at a point: a Shepard-corrected SPH interpolation over the
    /// particles within the support (0 when none is in reach). On a solid's face it reads the
    /// pressure on the face. Column `NAME_Pa`.
    Pressure {
        /// Column name.
        name: String,
        /// The point (m); inside the domain, not inside an obstacle.
        at: Vector,
    },
    /// The free-surface height (m) along a line: the highest point where the fluid fraction
    /// crosses 0.5, measured from the line's foot. Either `x` and `z` (a vertical line from the
    /// floor of a domain with y up) or `at` (the foot) and `axis` (the line's direction; default
    /// the one opposite gravity). The line runs to the domain's far wall. Column `NAME_m`.
    Height {
        /// Column name.
        name: String,
        /// The line's x (with `z`: a line along y from the domain's floor).
        #[serde(default)]
        x: Option<f32>,
        /// The line's z (with `x`).
        #[serde(default)]
        z: Option<f32>,
        /// The line's foot (instead of `x` and `z`).
        #[serde(default)]
        at: Option<Vector>,
        /// The line's direction (with `at`): `X`, `Y` or `Z`; default the axis opposite gravity.
        #[serde(default)]
        axis: Option<AxisName>,
        /// Which crossing is the surface: `Highest` (default; DualSPHysics' gauges: a jet passing
        /// above counts) or `Connected` (the top of the water touching the line's foot, as a
        /// wave probe's wire reads it).
        #[serde(default)]
        surface: Option<SurfaceName>,
    },
    /// The fluid's velocity (m/s) at a point, interpolated like `Pressure`. Columns
    /// `NAME_x_m_s`, `NAME_y_m_s`, `NAME_z_m_s`.
    Velocity {
        /// Column name.
        name: String,
        /// The point (m).
        at: Vector,
    },
    /// The total force (N) of the fluid on one solid: an obstacle (`obstacle: k`, its index in
    /// `domain.obstacles`) or a wall of the domain (`wall: MinY`…). Solids are free-slip, so the
    /// force is the pressure force. Columns `NAME_x_N`, `NAME_y_N`, `NAME_z_N`.
    Force {
        /// Column name.
        name: String,
        /// The obstacle's index.
        #[serde(default)]
        obstacle: Option<usize>,
        /// The wall.
        #[serde(default)]
        wall: Option<WallName>,
    },
}

/// How a height gauge reads the surface (see `sph_solver::probes::SurfaceRule`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
pub enum SurfaceName {
    /// The highest crossing of the fluid fraction 0.5.
    Highest,
    /// The first crossing going up from the foot.
    Connected,
}

/// A coordinate axis.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
pub enum AxisName {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

/// One wall of the domain box.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
pub enum WallName {
    /// At `domain.min.x`.
    MinX,
    /// At `domain.max.x`.
    MaxX,
    /// At `domain.min.y` (the floor with y up).
    MinY,
    /// At `domain.max.y`.
    MaxY,
    /// At `domain.min.z` (the floor with z up).
    MinZ,
    /// At `domain.max.z`.
    MaxZ,
}

/// When a run counts as blown up (besides NaN, a speed over the limit or an escape).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct BlowUpSettings {
    /// Stop when kinetic + potential energy (potential from the container's lowest point)
    /// grows above its initial value by this fraction of it; default 0.1 (10 %).
    #[serde(default)]
    pub energy_growth: Option<f64>,
}

fn default_gravity() -> Vector {
    [0.0, -9.81, 0.0]
}

/// The container box and how its walls respond.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner (m).
    pub min: Vector,
    /// Upper corner (m).
    pub max: Vector,
    /// Fraction of the normal speed kept when a particle hits a wall, in [0, 1]; default 0.
    #[serde(default)]
    pub restitution: f32,
    /// Fraction of the tangential speed lost on contact, in [0, 1]; default 0.
    #[serde(default)]
    pub friction: f32,
    /// How the walls act: `DensityMap` (default: walls add density and pressure force as if
    /// filled with fluid at rest, so fluid next to them is neither under-dense nor piled up) or
    /// `Projection` (the seed paper's: particles are only put back inside).
    #[serde(default)]
    pub walls: WallsName,
    /// The pressure the solids (walls and obstacles) are given in the fluid's pressure force:
    /// `Akinci` (default: the particle's own `p_i/ρ_i²` alone, energy-consistent) or
    /// `Extrapolated(filter_s: 0.2)` (Adami et al. 2012: the particle's pressure, filtered over
    /// `filter_s`, plus the hydrostatic difference to each boundary sample, which carries a
    /// resting layer next to a wall at its true pressure).
    #[serde(default)]
    pub wall_pressure: WallPressureName,
    /// Solid boxes inside the domain, made of boundary particles whatever `walls` says; default
    /// none. Each must lie inside the domain and no fluid block may overlap one.
    #[serde(default)]
    pub obstacles: Vec<ObstacleBox>,
}

/// Wall models as written in scene files.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
pub enum WallsName {
    /// Walls with a density map (see `sph_solver::WallBoundary`).
    #[default]
    DensityMap,
    /// Projection only.
    Projection,
    /// Walls made of static boundary particles (Akinci et al. 2012, see
    /// `sph_solver::BoundaryParticles`): exact at edges and corners, dearer than density maps.
    Particles,
}

/// Viscosity operators as written in scene files (see `sph_solver::ViscosityModel`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Default)]
pub enum ViscosityModelName {
    /// Müller et al. 2003's viscosity-kernel Laplacian.
    #[default]
    Laplacian,
    /// Morris, Fox & Zhu 1997's laminar term.
    Laminar,
    /// Monaghan 1992's artificial viscosity with its α.
    Artificial {
        /// α (0 < α ≤ 1; 0.01–0.1 usual).
        alpha: f32,
    },
}

/// Wall pressure models as written in scene files (see `sph_solver::WallPressure`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Default)]
pub enum WallPressureName {
    /// The particle's own pressure term alone (Akinci et al. 2012, eq. 10).
    #[default]
    Akinci,
    /// The particle's time-filtered pressure extrapolated hydrostatically onto the solid (Adami
    /// et al. 2012): `Extrapolated(filter_s: 0.2)`, or `Extrapolated()` for the default filter.
    Extrapolated {
        /// The filter time τ (s) of the pressure the walls carry; default 0.2 s.
        #[serde(default = "default_wall_filter_s")]
        filter_s: f32,
    },
}

fn default_wall_filter_s() -> f32 {
    0.2
}

/// A solid box inside the domain that the fluid flows around.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObstacleBox {
    /// Lower corner (m).
    pub min: Vector,
    /// Upper corner (m).
    pub max: Vector,
}

/// An axis-aligned block of fluid, given by its lower corner and either its upper corner or its
/// particle counts per axis.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FluidBlock {
    /// Lower corner of the block's volume (m). Particles sit at cell centres,
    /// `min + (i + ½) · spacing`, so the block's particles fill exactly `[min, max]`.
    pub min: Vector,
    /// Upper corner (m); the count per axis is `round((max − min) / spacing)`, one fewer where
    /// rounding up would carry the block through the domain's wall.
    #[serde(default)]
    pub max: Option<Vector>,
    /// Particles per axis (instead of `max`).
    #[serde(default)]
    pub counts: Option<[u32; 3]>,
    /// Initial velocity of every particle of the block (m/s); default zero.
    #[serde(default)]
    pub velocity: Vector,
    /// How the block starts: `Hydrostatic` (the default) compresses a block at rest under
    /// gravity to the density its weight causes, `Rest` starts it uniformly at rest density.
    #[serde(default)]
    pub initial_density: InitialDensity,
}

/// The initial density of a fluid block.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
pub enum InitialDensity {
    /// For WCSPH (whose pressure comes from the density through the equation of state) a block
    /// at rest under gravity starts at the hydrostatic profile: the density the EOS gives for
    /// `ρ0 |g| depth` below the block's top, the layers moved closer together along gravity
    /// (anchored at the block's bottom) so that the density summation finds it. This removes the
    /// start-up acoustic transient of a column released at uniform density (DualSPHysics and
    /// TrixiParticles do the same). Moving blocks, zero gravity and the incompressible methods
    /// start at rest density.
    #[default]
    Hydrostatic,
    /// Uniformly at rest density (the seed paper's start: its blocks fall freely).
    Rest,
}

/// Particle sampling of the fluid.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticleSampling {
    /// Distance between neighbouring particles (m).
    pub spacing: f32,
    /// Mass of one particle (kg); default: the mass that puts a particle inside a block exactly at
    /// rest density with the method's density kernel (`rest_density · spacing³` up to the
    /// kernel's discretisation error, see `sph_solver::rest_mass`), which puts the interior of
    /// every block exactly at rest density.
    #[serde(default)]
    pub mass: Option<f32>,
}

/// Fluid material.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Rest density ρ0 (kg/m³).
    pub rest_density: f32,
    /// Dynamic viscosity μ of Müller et al. 2003 (Pa·s); default 0 (no viscosity pass).
    #[serde(default)]
    pub viscosity: Option<f32>,
    /// Kinematic viscosity ν = μ/ρ0 (m²/s), instead of `viscosity`.
    #[serde(default)]
    pub kinematic_viscosity: Option<f32>,
    /// The viscosity operator: `Laplacian` (default, Müller et al. 2003's kernel Laplacian),
    /// `Laminar` (Morris et al. 1997, for a physical ν) or `Artificial(alpha: 0.02)` (Monaghan
    /// 1992; needs no `viscosity`).
    #[serde(default)]
    pub viscosity_model: ViscosityModelName,
    /// Equation of state (for WCSPH).
    pub eos: Eos,
    /// Cut negative pressures to zero (no tension at free surfaces); default true.
    #[serde(default = "default_true")]
    pub clamp_negative_pressure: bool,
}

fn default_true() -> bool {
    true
}

/// Equation of state.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum Eos {
    /// `p = k (ρ − ρ0)` (Müller et al. 2003; the seed paper).
    Linear {
        /// `k` (Pa per kg/m³).
        stiffness: f32,
    },
    /// `p = B ((ρ/ρ0)^γ − 1)` (Becker & Teschner 2007).
    Tait {
        /// `B` (Pa).
        stiffness: f32,
        /// `γ`; default 7.
        #[serde(default = "default_exponent")]
        exponent: f32,
    },
}

fn default_exponent() -> f32 {
    7.0
}

/// Kernel settings.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct KernelSettings {
    /// Support radius h (m): particles closer than h interact.
    pub support: f32,
    /// Density and pressure-gradient kernels; default `Cubic`.
    #[serde(default)]
    pub family: KernelFamilyName,
}

/// Kernel families as written in scene files (see `sph_solver::KernelFamily`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
pub enum KernelFamilyName {
    /// The cubic spline for density and pressure gradient (energy-consistent).
    #[default]
    Cubic,
    /// Wendland C2 for density and pressure gradient (energy-consistent).
    WendlandC2,
    /// Müller et al. 2003: poly6 density, spiky gradient (the seed's; not energy-consistent).
    Mueller,
}

/// Pressure solver names as written in scene files.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
pub enum MethodName {
    /// Weakly compressible SPH (Müller et al. 2003).
    #[default]
    Wcsph,
    /// Predictive-corrective incompressible SPH (Solenthaler & Pajarola 2009).
    Pcisph,
    /// Divergence-free SPH (Bender & Koschier 2015/2017).
    Dfsph,
    /// Position based fluids (Macklin & Müller 2013).
    Pbf,
}

/// Iterative solver settings; every field is optional.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct SolverSettings {
    /// PCISPH/DFSPH: stop when the mean relative compression is below this; default 0.001 (0.1 %).
    #[serde(default)]
    pub tolerance: Option<f32>,
    /// DFSPH: divergence solve tolerance (relative density change per step); default 0.01.
    #[serde(default)]
    pub divergence_tolerance: Option<f32>,
    /// Fewest iterations per solve; default 2.
    #[serde(default)]
    pub min_iterations: Option<u32>,
    /// Most iterations per solve; default 100.
    #[serde(default)]
    pub max_iterations: Option<u32>,
    /// PBF: constraint iterations per step; default 4.
    #[serde(default)]
    pub pbf_iterations: Option<u32>,
    /// PBF: relaxation ε relative to a full neighbourhood; default 0.01.
    #[serde(default)]
    pub pbf_relaxation: Option<f32>,
    /// PBF: artificial pressure k (Macklin & Müller's 0.1); default 0, off (it injects energy
    /// as 1/Δt², see `sph_solver::PressureSolverSettings::pbf_artificial_pressure`).
    #[serde(default)]
    pub pbf_artificial_pressure: Option<f32>,
    /// PBF: XSPH viscosity c; default 0.01.
    #[serde(default)]
    pub xsph_viscosity: Option<f32>,
    /// DFSPH: warm-start both solves from the last step's stiffness (default true).
    #[serde(default)]
    pub warm_start: Option<bool>,
    /// DFSPH: bound the warm start by this many Jacobi increments of the present compression
    /// (default none: SPlisHSPlasH's form; see `sph_solver::PressureSolverSettings`).
    #[serde(default)]
    pub warm_start_bound: Option<f32>,
    /// PCISPH: start each solve from this share of the last step's pressure, in [0, 1)
    /// (default 0, the paper's restart at zero; see `sph_solver::PressureSolverSettings`).
    #[serde(default)]
    pub pcisph_warm_start: Option<f32>,
    /// DFSPH: ω of the density solve's closing signed sweep, in [0, 1] (default 0.3; 0 turns
    /// it off; see `sph_solver::PressureSolverSettings`).
    #[serde(default)]
    pub dfsph_signed_sweep: Option<f32>,
    /// PBF: ω of a closing signed constraint pass, in [0, 1] (default 0.3; 0 turns it off; see
    /// `sph_solver::PressureSolverSettings`).
    #[serde(default)]
    pub pbf_signed_sweep: Option<f32>,
    /// PCISPH: keep the share of the last update that matches where the tolerance was crossed
    /// between the last two checks (default true; false is the paper's stop; see
    /// `sph_solver::PressureSolverSettings`).
    #[serde(default)]
    pub pcisph_interpolated_stop: Option<bool>,
    /// DFSPH: the share of the last step's divergence stiffness the divergence solve starts
    /// from, in [0, 1] (default 0.5, SPlisHSPlasH's; 0.9 needs fewer iterations; see
    /// `sph_solver::PressureSolverSettings`).
    #[serde(default)]
    pub dfsph_divergence_warm_start: Option<f32>,
}

/// Integrator names as written in scene files.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
pub enum IntegratorName {
    /// Explicit Euler (the seed paper's).
    ForwardEuler,
    /// Semi-implicit Euler.
    #[default]
    SymplecticEuler,
    /// Leap-frog.
    LeapFrog,
}

/// Time stepping.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimeSettings {
    /// Time step Δt (s); with `cfl`, the largest step.
    pub dt: f32,
    /// Simulated duration (s).
    pub duration: f64,
    /// Courant number: when given, the step adapts, `Δt = cfl · h / (v_max + c)` (c is the sound
    /// speed for WCSPH, 0 for the other methods), between `min_dt` and `dt`.
    #[serde(default)]
    pub cfl: Option<f32>,
    /// Smallest adaptive step (s); default `dt / 1000`.
    #[serde(default)]
    pub min_dt: Option<f32>,
    /// A damped start for water that begins at rest (`settling: (duration: 1.0,
    /// time_constant: 0.1)`): for the first `duration` seconds every velocity is multiplied by
    /// `1 − Δt/τ` after each step (`sph_solver::Settling`), or with `before_start: true` for
    /// `duration` seconds before `t = 0`. Default: [`crate::EQUILIBRIUM_START`] for a WCSPH
    /// tank, none otherwise; `duration: 0.0` turns it off. Not scaled by `--spacing` (physical
    /// times).
    #[serde(default)]
    pub settling: Option<SettlingSettings>,
}

/// The damped start of [`TimeSettings::settling`].
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SettlingSettings {
    /// How long the damping acts, from the start (s); zero or more.
    pub duration: f64,
    /// The drag's time constant τ (s), longer than the step: about the period of the column's
    /// first acoustic mode (4H/c) or longer.
    pub time_constant: f32,
    /// Settle before `t = 0` instead of during the run (`sph_solver::Settling::before_start`):
    /// the run then starts at rest from the settled positions, undamped, and its frames,
    /// probes and energy reference begin there. Default false.
    #[serde(default)]
    pub before_start: bool,
}

/// Output cadence.
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputSettings {
    /// Write a frame every this many steps; default: the number of steps closest to 1/60 s.
    #[serde(default)]
    pub every: Option<u32>,
}
