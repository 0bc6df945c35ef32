//! Everything the solver needs to know about a fluid and how to step it (no file formats here).

use crate::{BoxContainer, EquationOfState};
use glam::Vec3;

/// The time integrator used to advance positions and velocities from accelerations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Explicit (forward) Euler, the seed paper's choice:
    /// `x ← x + Δt v`, then `v ← v + Δt a` (both from the old state).
    ForwardEuler,
    /// Semi-implicit (symplectic) Euler: `v ← v + Δt a`, then `x ← x + Δt v` with the new velocity.
    #[default]
    SymplecticEuler,
    /// Leap-frog (Müller et al. 2003, and the seed's future work): velocities live at half steps,
    /// `v_{n+½} = v_{n−½} + Δt a_n`, `x_{n+1} = x_n + Δt v_{n+½}`; the reported velocity is the
    /// synchronised `v_{n+1} ≈ v_{n+½} + ½ Δt a_n`. The first step starts with a half kick.
    LeapFrog,
}

impl Integrator {
    /// The name used in scene files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::ForwardEuler => "forward_euler",
            Integrator::SymplecticEuler => "symplectic_euler",
            Integrator::LeapFrog => "leap_frog",
        }
    }
}

/// Which pressure solver advances the fluid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// Weakly compressible SPH, Müller et al. 2003 (an equation of state gives pressure).
    #[default]
    Wcsph,
    /// Predictive-corrective incompressible SPH, Solenthaler & Pajarola 2009.
    Pcisph,
    /// Divergence-free SPH, Bender & Koschier 2015/2017.
    Dfsph,
    /// Position based fluids, Macklin & Müller 2013.
    Pbf,
}

impl Method {
    /// Every method, in the order of the literature.
    pub const ALL: [Method; 4] = [Method::Wcsph, Method::Pcisph, Method::Dfsph, Method::Pbf];

    /// Whether the method's pressure force divides the pressure by the rest density, `p/ρ0²`
    /// (PCISPH, Solenthaler & Pajarola 2009, §3; PBF, whose displacements are those of `p/ρ0²`
    /// with its pressure `−ρ0 Σλ/Δt²`), rather than by each particle's own density, `p/ρ²`
    /// (WCSPH; DFSPH's `κ/ρ` with `p = ρκ`). The force on a wall is read with the same
    /// denominators ([`crate::diagnostics::pressure_force_densities`]).
    pub fn pressure_force_divides_by_rest_density(self) -> bool {
        matches!(self, Method::Pcisph | Method::Pbf)
    }

    /// The name used in scene files, the CLI and reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Wcsph => "wcsph",
            Method::Pcisph => "pcisph",
            Method::Dfsph => "dfsph",
            Method::Pbf => "pbf",
        }
    }

    /// The method with this name (`"wcsph"`, `"pcisph"`, `"dfsph"`, `"pbf"`).
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Parameters of the iterative pressure solvers (ignored by WCSPH).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PressureSolverSettings {
    /// PCISPH and DFSPH stop iterating when the mean relative compression is below this
    /// (0.001 = 0.1 %).
    pub tolerance: f32,
    /// DFSPH's divergence solve stops when the mean relative density change rate times Δt is
    /// below this.
    pub divergence_tolerance: f32,
    /// Fewest iterations per solve. For PCISPH, which restarts from zero each step, a floor at
    /// or above the count the tolerance needs fixes the count, and with it the pressure it
    /// reaches: on the resting tank at 2 ms, 8 holds the frames' pressure within ±0.1 % where the
    /// default's alternating 7–8 iterations make it pulse ±20 % (docs/validation.md, "PCISPH's
    /// floor force is a sampling of a pulsing pressure"); at small steps on dynamic scenes it
    /// costs up to 4×, hence not the default.
    pub min_iterations: u32,
    /// Most iterations per solve (the solve stops there even if not converged).
    pub max_iterations: u32,
    /// PBF: constraint iterations per step (Macklin & Müller use a fixed count).
    pub pbf_iterations: u32,
    /// PBF: constraint relaxation ε (eq. 11), in units of `(1/ρ0 · m · |∇W|)²`, i.e. relative.
    pub pbf_relaxation: f32,
    /// PBF: artificial pressure strength k (eq. 13; 0, the default, turns it off). Its
    /// correction is a fixed displacement per step, so the velocity it makes grows as 1/Δt and
    /// its energy as 1/Δt²: at Δt = 0.25 ms it added 248 % of the dam break's energy in 0.5 s
    /// (0 without it). Our constraint counts only compression (`C_i = max(ρ_i/ρ0 − 1, 0)`), so
    /// there is no tension for it to cure.
    pub pbf_artificial_pressure: f32,
    /// PBF: XSPH viscosity coefficient c (eq. 17).
    pub xsph_viscosity: f32,
    /// DFSPH: start each solve from a share of the last step's stiffness where the prediction
    /// is compressed (half for the density solve, `dfsph_divergence_warm_start` for the
    /// divergence solve; see `methods/dfsph.rs`); `false` starts every solve from zero.
    pub warm_start: bool,
    /// DFSPH: bound each particle's warm start by this many first Jacobi increments of the
    /// compression it has now (`κ ≤ bound · s α / Δt^k`); `None`, the default, is SPlisHSPlasH's
    /// unbounded form. A bound of 4 holds a resting tank between particle walls at Δt = 4 ms
    /// better (0.08–0.09 m/s instead of 0.26–0.27) but cuts the warm start wherever a particle carries more
    /// pressure than its present compression, the interior of every column: 25–55 % more
    /// iterations on the dam breaks (docs/performance.md, issue 14 item 7).
    pub warm_start_bound: Option<f32>,
    /// PCISPH: the share of the last step's pressure each solve starts from (0 restarts at zero,
    /// Solenthaler & Pajarola's Alg. 2). 0.5 carries a resting column's pressure across steps:
    /// on the 12k tank with the extrapolated wall pressure the slope goes from 0.908 to 1.011
    /// ρ0 g in 3.0 iterations instead of 5.5, but the 96k tank then shakes (1.14 √(gH) instead
    /// of 0.03), so it is off by default (docs/validation.md, "PCISPH's warm start").
    pub pcisph_warm_start: f32,
    /// DFSPH: after the density solve's loop ends, one more Jacobi sweep on the signed
    /// predicted density error, relaxed by this ω and with each particle's summed stiffness kept
    /// at or above zero (IISPH's relaxed Jacobi and clamp, Ihmsen et al. 2014); 0 turns it off.
    /// The compression-only solve never takes back an increment that over-corrected a
    /// particle; at rest that one-sided correction is the step-to-step noise that kept the
    /// resting tank at 3.4–5.5 % of √(gH) at DFSPH's step (2 ms at 1500 particles, 1 ms at
    /// 12k). With ω = 0.3, the default: 1.4–1.7 % (medians of five runs at 1500; 12k single
    /// runs, the frames steady within 0.1 %). It costs one iteration a step. ω = 0.5 is calmer
    /// at 1500 but makes the 12k tank's frames swing ±22 %, 0.7 shakes the 1500 tank, 1 blows it
    /// up (Jacobi on the signed error diverges). The price besides the iteration: DFSPH's
    /// largest stable step at h = 2 spacings falls from 24 to 14 ms (4096 particles; the
    /// bundled scenes run at 2–4 ms), so 0 is the setting for a scene that needs big steps. See
    /// `methods/dfsph.rs` and docs/validation.md, "DFSPH's signed sweep".
    pub dfsph_signed_sweep: f32,
    /// PBF: after the constraint iterations, one more on the signed density constraint,
    /// relaxed by this ω and with each particle's summed λ kept at or below zero (the step's
    /// corrections may be taken back, its summed pressure stays ≥ 0); 0 turns it off. PBF's
    /// constraint counts only compression, so an over-correction was never taken back: at its
    /// 4 ms step with 4 iterations the resting tank stayed at 4.6–5.8 % of √(gH) (5 iterations:
    /// 5.0–5.2 %); with ω = 0.3, the default, 1.1–1.4 % (medians of five runs at 1500, every run
    /// under 2 %), for one iteration a step. Both sweeps' ω is the relaxation at a support of
    /// two spacings and is scaled down for larger supports (see `methods/mod.rs`,
    /// `signed_sweep_relaxation`). See docs/validation.md, "PBF's signed pass".
    pub pbf_signed_sweep: f32,
    /// PCISPH: end the solve where the tolerance is crossed (ours): when the check that passes
    /// follows one that failed, above `min_iterations` (whose updates are all kept), keep only
    /// the share `t` of the last update, `t` being where between the two checks the error,
    /// interpolated linearly, meets the tolerance (`t = 1` is the paper's stop at this count,
    /// `t = 0` its stop one iteration earlier; pressures and their force are linear in the
    /// update, so both are interpolated). From zero, PCISPH's pressure after k iterations
    /// grows roughly in proportion to k in a deep column (the smooth modes converge slowly),
    /// so a count that alternates between steps (7, 8, 7, …) made a resting tank's pressure
    /// pulse by ±20 % from step to step; with the interpolated stop the pressure is a
    /// continuous function of the state and the frames hold within ±0.5 %. Costs nothing
    /// where the count is the minimum (every dynamic bundled scene at its own step: bit for
    /// bit the paper's stop there); on the dam break at 2–4 ms the count rises by 3–12 %
    /// through the changed trajectory (the rule itself never adds an iteration). `false` is
    /// Solenthaler & Pajarola's stop (the first passing check ends the solve with its full
    /// update). See docs/validation.md, "PCISPH's interpolated stop".
    pub pcisph_interpolated_stop: bool,
    /// DFSPH: the share of the last step's summed divergence stiffness the divergence solve
    /// starts from (where the velocity field compresses before it; the density solve always
    /// uses SPlisHSPlasH's ½). 0.5 by default (SPlisHSPlasH's, for both solves). 0.9 (ours, an
    /// option) cuts the iterations on SPlisHSPlasH's DamBreakModel at its step and tolerances
    /// to 4.8 / 5.9 / 8.7 a step at 8k / 59k / 118k instead of 5.9 / 9.3 / 10.6 (SPlisHSPlasH:
    /// 5.8 / 7.0 / 7.4) without energy gain and calms the 1500 resting tank, but the stiffness
    /// it carries across steps moves the flow: on SPHERIC Test 2 the water heights' mean RMS
    /// grows from 0.031 to 0.042 m at 0.02 m (0.034 → 0.044 at 0.04 m) and the 12k tank's rest
    /// is no better, so it is not the default. At 1 (a running sum) it gains 4.4 % energy where
    /// a falling block lands. See docs/performance.md, "DFSPH's divergence warm start".
    pub dfsph_divergence_warm_start: f32,
}

impl Default for PressureSolverSettings {
    fn default() -> Self {
        Self {
            tolerance: 0.001,
            divergence_tolerance: 0.01,
            min_iterations: 2,
            max_iterations: 100,
            pbf_iterations: 4,
            pbf_relaxation: 1e-2,
            pbf_artificial_pressure: 0.0,
            xsph_viscosity: 0.01,
            warm_start: true,
            warm_start_bound: None,
            pcisph_warm_start: 0.0,
            dfsph_signed_sweep: 0.3,
            pbf_signed_sweep: 0.3,
            pcisph_interpolated_stop: true,
            dfsph_divergence_warm_start: 0.5,
        }
    }
}

/// Which smoothing kernels the pressure solver uses for density and for the pressure gradient.
///
/// The symmetric pressure force conserves energy only when its gradient is the gradient of the
/// density kernel (Monaghan 2005, §3.2; Price 2012, §3.3): then the work of pressure equals the
/// change of the internal energy `Σ m p/ρ² dρ/dt`. The consistent families do that; Müller et
/// al. 2003's pair (poly6 density, spiky gradient) does not, and leaks
/// `Σ_i m p_i/ρ_i² Σ_j m (∇W_poly6 − ∇W_spiky)_ij · v_ij` of energy per unit time (+120 % on the
/// Martin & Moyce dam break); it stays available for the seed paper's scenes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum KernelFamily {
    /// Müller et al. 2003: poly6 for density, spiky for the pressure gradient (the seed's pair),
    /// for WCSPH and DFSPH. PCISPH and PBF, which sum the density again at predicted positions,
    /// use poly6's own gradient with it (the spiky gradient blew them up at small steps).
    Mueller,
    /// The cubic spline (Monaghan 1992) for both: energy-consistent, SPlisHSPlasH's choice.
    #[default]
    CubicSpline,
    /// Wendland's C2 kernel for both: energy-consistent, no pairing instability.
    WendlandC2,
}

impl KernelFamily {
    /// Every family.
    pub const ALL: [KernelFamily; 3] = [
        KernelFamily::Mueller,
        KernelFamily::CubicSpline,
        KernelFamily::WendlandC2,
    ];

    /// The name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            KernelFamily::Mueller => "mueller",
            KernelFamily::CubicSpline => "cubic",
            KernelFamily::WendlandC2 => "wendland_c2",
        }
    }

    /// Whether the pressure gradient is the density kernel's gradient (energy-consistent).
    pub fn is_consistent(self) -> bool {
        self != KernelFamily::Mueller
    }
}

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeStepping {
    /// Always [`SolverConfig::time_step`] (the paper's experiments).
    Fixed,
    /// The Courant condition: `Δt = cfl · h / (v_max + c)` with `c` the sound speed for WCSPH and
    /// `c = 0` for the incompressible methods, clamped to `[min, max]`.
    Adaptive {
        /// The Courant number (≈ 0.4).
        cfl: f32,
        /// Smallest step (s).
        min: f32,
        /// Largest step (s).
        max: f32,
    },
}

/// A damped start for water that begins at rest (a resting tank, a sloshing tank before it is
/// moved): for the first `duration` seconds every velocity is multiplied by `1 − Δt/τ` after
/// each step (a drag `−v/τ`, the dynamic relaxation of structural codes), so that the start
/// lattice relaxes into the discrete equilibrium of the method and wall model instead of
/// ringing in the column's first acoustic mode, which the viscosity of a shear-sized `ν` damps
/// over tens of seconds (ν k² ≈ 0.07 /s for the bundled tank's 12 Hz mode). After `duration` the
/// run is undamped. It removes energy only; what happens during it is not a physical transient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settling {
    /// How long the damping acts, from the start (s).
    pub duration: f64,
    /// The drag's time constant τ (s): about the period of the column's first mode or longer
    /// (0.1 s on the bundled tank, whose mode has 0.08 s); a τ of a few steps freezes the
    /// particles in place instead of letting them relax.
    pub time_constant: f32,
    /// Settle before the run instead of during it: [`crate::Simulation::settle_before_start`]
    /// (which the first [`crate::Simulation::step`] calls when it has not run) steps `duration`
    /// seconds with the drag, then sets every velocity to zero and the clock, the step count
    /// and the energy reference back to the start, so that the run begins, undamped, from the
    /// method's own discrete equilibrium.
    pub before_start: bool,
}

/// How the container's walls act on the fluid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WallModel {
    /// Only the projection of [`BoxContainer`]: particles that cross a wall are put back and
    /// their velocity reflected; the walls add no density, so fluid next to them is under-dense
    /// (the seed paper's boundary).
    #[default]
    Projection,
    /// The walls also contribute density and pressure force as if filled with fluid at rest
    /// (see [`crate::WallBoundary`]); the projection stays as a safeguard.
    DensityMap,
    /// The walls are made of static boundary particles (Akinci et al. 2012, on the fluid's
    /// rest lattice: see [`crate::BoundaryParticles`]): exact at edges and corners, dearer per
    /// step than the maps; the projection stays as a safeguard.
    Particles,
}

/// The pressure a solid is given in a fluid particle's pressure force (the walls of
/// [`WallModel::DensityMap`] and [`WallModel::Particles`], and obstacles).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum WallPressure {
    /// Akinci et al. 2012, eq. 10: `a_i = −(p_i/ρ_i²) ∇ρ_b`, the solid's half of the symmetric
    /// pair term alone. It is the exact gradient of the wall's share of the density (energy-
    /// consistent), but it lacks the pressure of the missing half of the neighbourhood: a layer
    /// next to a wall is pushed into it with twice the force the wall returns, and sinks until
    /// a steeper `∇ρ_b` makes up the difference (the bottom layer of a resting column carries
    /// 1.6–2 ρ0 g H).
    #[default]
    Akinci,
    /// Adami, Hu & Adams 2012, eq. 27, with the wall pressure extrapolated from the particle's
    /// time-filtered pressure p̄: `p_b = p̄ + ρ0 g·(x_b − x_i)` on every boundary sample, added
    /// to Akinci's term (see [`crate::WallBoundary::load_acceleration`]). The filter (time
    /// `filter_time`, s) keeps the extra term from pumping energy into acoustic oscillations.
    /// WCSPH, PCISPH and DFSPH apply it; PBF, whose walls act in its position constraint,
    /// ignores it (as an external force it lifted the tank's bottom layer but shook the column:
    /// 0.20 instead of 0.14 √(gH)).
    Extrapolated {
        /// τ of `p̄ += (Δt/τ)(p − p̄)` (s): much longer than the acoustic period h/c, shorter
        /// than the time over which the load on the walls changes.
        filter_time: f32,
    },
}

/// The viscosity term: which discrete operator turns `viscosity` (μ) into accelerations.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum ViscosityModel {
    /// Müller et al. 2003, eq. 14: `a_i = (μ/ρ_i) Σ_j m (v_j − v_i)/ρ_j ∇²W_visc(r_ij)` with their
    /// viscosity kernel's Laplacian (the seed's; shear and compression damped alike, no bulk
    /// part).
    #[default]
    MuellerLaplacian,
    /// Morris, Fox & Zhu 1997, eq. 8: `a_i = Σ_j m (μ_i + μ_j)/(ρ_i ρ_j) (x_ij·∇W_ij)/(r² + η²)
    /// v_ij`, η = 0.1 h_s, the laminar viscous term that converges to `ν ∇²v` with the scene's
    /// physical μ (water: 1e-3 Pa·s).
    Laminar,
    /// Monaghan 1992's artificial viscosity: for approaching pairs (`v_ij·x_ij < 0`),
    /// `a_i = −Σ_j m Π_ij ∇W_ij` with `Π_ij = −α c h_s (v_ij·x_ij) / (ρ̄_ij (r² + η²))`, c the
    /// equation of state's speed of sound and h_s the smoothing length (half the support). Its
    /// shear viscosity is `ν = α h_s c / 10` in 3D (Monaghan 2005, §4.2: α h c / (2(d + 2)));
    /// `viscosity` (μ) is not used.
    Artificial {
        /// α, typically 0.01–0.1.
        alpha: f32,
    },
}

impl ViscosityModel {
    /// The μ the passes with Müller's Laplacian fused in should use: `viscosity` for
    /// [`ViscosityModel::MuellerLaplacian`], zero for the models with their own pass.
    pub fn mueller_viscosity(self, viscosity: f32) -> f32 {
        if self == ViscosityModel::MuellerLaplacian {
            viscosity
        } else {
            0.0
        }
    }

    /// The kinematic viscosity the artificial term amounts to, `α h_s c / 10` (m²/s), for a
    /// support radius `support` (h_s = support/2) and sound speed `c`; `None` for the others.
    pub fn equivalent_kinematic_viscosity(self, support: f32, sound_speed: f32) -> Option<f32> {
        match self {
            ViscosityModel::Artificial { alpha } => {
                Some(alpha * 0.5 * support * sound_speed / 10.0)
            }
            _ => None,
        }
    }
}

/// Which neighbour search the simulation uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NeighborAlgorithm {
    /// The uniform grid (parallel, linear time).
    #[default]
    Grid,
    /// The seed paper's O(n²) all-pairs loop (one thread), for comparison.
    AllPairs,
}

/// Material, kernel and stepping parameters of one simulation, all in consistent units
/// (SI for physical scenes; the seed paper's scenes use its own toy units).
#[derive(Clone, Debug, PartialEq)]
pub struct SolverConfig {
    /// Kernel support radius `h` (m): the neighbourhood radius.
    pub support_radius: f32,
    /// Mass of every particle (kg).
    pub particle_mass: f32,
    /// Rest density `ρ0` (kg/m³).
    pub rest_density: f32,
    /// Dynamic viscosity `μ` of Müller et al. 2003, eq. 14 (Pa·s); zero turns the pass off.
    pub viscosity: f32,
    /// The discrete viscosity operator (`viscosity` is its μ; the artificial one has its own α).
    pub viscosity_model: ViscosityModel,
    /// Equation of state for WCSPH.
    pub eos: EquationOfState,
    /// Cut negative pressures to zero (see [`EquationOfState::pressure`]).
    pub clamp_negative_pressure: bool,
    /// Gravitational acceleration (m/s²); zero turns the term off.
    pub gravity: Vec3,
    /// Time integrator.
    pub integrator: Integrator,
    /// Time step Δt (s): the fixed step, or the first step when adaptive.
    pub time_step: f32,
    /// Fixed or adaptive stepping.
    pub time_stepping: TimeStepping,
    /// Settings of the iterative pressure solvers.
    pub solver: PressureSolverSettings,
    /// Walls; `None` leaves the fluid unbounded.
    pub container: Option<BoxContainer>,
    /// How the walls act (when there is a container).
    pub wall_model: WallModel,
    /// The pressure solids are given in the fluid's pressure force.
    pub wall_pressure: WallPressure,
    /// Pressure solver.
    pub method: Method,
    /// Density and pressure-gradient kernels of the pressure solver.
    pub kernel: KernelFamily,
    /// Stop the run when the total energy (kinetic + potential) exceeds its initial value by
    /// more than this fraction of it (0.1 = 10 %); `None` never checks. Nothing in a scene adds
    /// energy (gravity, static walls and viscosity only exchange or remove it), so growth beyond
    /// this is a runaway of the scheme (forward Euler's above its step limit, for example).
    pub energy_growth_limit: Option<f64>,
    /// A damped start ([`Settling`]); `None` (the default) never damps.
    pub settling: Option<Settling>,
    /// Neighbour search.
    pub neighbor_search: NeighborAlgorithm,
    /// Reorder particles along a Z-order curve every this many steps (0 = never). Reordering
    /// changes only the storage order, never the physics; [`crate::Simulation::snapshot`]
    /// always returns particles in their original order.
    pub reorder_every: u32,
    /// Speed above which the run is declared blown up (m/s); `None` derives one from the scene
    /// (see [`crate::Simulation::speed_limit`]).
    pub speed_limit: Option<f32>,
}

/// The step limits of explicit SPH for one configuration and flow speed (what `sph check`
/// prints and warns about), each with h/2 (half the support, the smoothing length) as the
/// length: Monaghan 1992's acoustic 0.4 (h/2)/c, the advective 0.4 (h/2)/v and Morris et al.
/// 1997's viscous 0.125 (h/2)²/ν (eq. 34).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLimits {
    /// `0.4 (h/2) / c`, c the equation of state's sound speed at rest density.
    pub acoustic: f32,
    /// `0.4 (h/2) / v`.
    pub advective: f32,
    /// `0.125 (h/2)² / ν` (infinite without viscosity).
    pub viscous: f32,
}

impl StepLimits {
    /// The binding limit for `method` and its name: WCSPH is bound by all three; PCISPH, DFSPH
    /// and PBF solve for incompressibility and are bound by the flow and the viscosity only.
    pub fn binding(&self, method: Method) -> (f32, &'static str) {
        let acoustic = if method == Method::Wcsph {
            self.acoustic
        } else {
            f32::INFINITY
        };
        // The advective limit is finite for any finite flow speed, so one of the three binds.
        [
            (acoustic, "acoustic"),
            (self.advective, "advective"),
            (self.viscous, "viscous"),
        ]
        .into_iter()
        .fold((f32::INFINITY, "advective"), |best, l| {
            if l.0 < best.0 { l } else { best }
        })
    }
}

impl SolverConfig {
    /// The fastest flow a scene is expected to reach, for its step limits: the larger of
    /// `initial` (the fastest particle at the start) and the free-fall speed √(2 g H) over the
    /// container's height along y (zero without a container).
    pub fn expected_flow_speed(&self, initial: f32) -> f32 {
        let height = self
            .container
            .as_ref()
            .map(|c| c.max.y - c.min.y)
            .unwrap_or(0.0);
        initial.max((2.0 * self.gravity.length() * height).sqrt())
    }

    /// The kinematic viscosity the scene's viscosity term acts with: Monaghan's α as its
    /// equivalent shear viscosity, the others `viscosity / rest_density`.
    pub fn kinematic_viscosity(&self) -> f32 {
        let sound = self.eos.sound_speed(self.rest_density);
        self.viscosity_model
            .equivalent_kinematic_viscosity(self.support_radius, sound)
            .unwrap_or(self.viscosity / self.rest_density)
    }

    /// The step limits at `flow_speed` ([`StepLimits`]).
    pub fn step_limits(&self, flow_speed: f32) -> StepLimits {
        let smoothing = 0.5 * self.support_radius;
        let nu = self.kinematic_viscosity();
        StepLimits {
            acoustic: 0.4 * smoothing / self.eos.sound_speed(self.rest_density),
            advective: 0.4 * smoothing / flow_speed.max(f32::MIN_POSITIVE),
            viscous: if nu > 0.0 {
                0.125 * smoothing * smoothing / nu
            } else {
                f32::INFINITY
            },
        }
    }

    /// The paper's parameters (Schüler 2022 §3.3): h = 1, ρ0 = 15, μ = 1, k = 2000, m = 0.25,
    /// Δt = 8 ms, forward Euler, gravity −9.81 along y, no container.
    pub fn paper() -> Self {
        Self {
            support_radius: 1.0,
            particle_mass: 0.25,
            rest_density: 15.0,
            viscosity: 1.0,
            viscosity_model: ViscosityModel::MuellerLaplacian,
            eos: EquationOfState::Linear { stiffness: 2000.0 },
            clamp_negative_pressure: false,
            gravity: Vec3::new(0.0, -9.81, 0.0),
            integrator: Integrator::ForwardEuler,
            time_step: 0.008,
            time_stepping: TimeStepping::Fixed,
            solver: PressureSolverSettings::default(),
            container: None,
            wall_model: WallModel::Projection,
            wall_pressure: WallPressure::Akinci,
            method: Method::Wcsph,
            kernel: KernelFamily::Mueller,
            energy_growth_limit: None,
            settling: None,
            neighbor_search: NeighborAlgorithm::Grid,
            reorder_every: 0,
            speed_limit: None,
        }
    }
}
