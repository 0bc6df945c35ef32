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
}

impl Method {
    /// The name used in scene files, the CLI and reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Wcsph => "wcsph",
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
    /// Equation of state for WCSPH.
    pub eos: EquationOfState,
    /// Cut negative pressures to zero (see [`EquationOfState::pressure`]).
    pub clamp_negative_pressure: bool,
    /// Gravitational acceleration (m/s²); zero turns the term off.
    pub gravity: Vec3,
    /// Time integrator.
    pub integrator: Integrator,
    /// Time step Δt (s).
    pub time_step: f32,
    /// Walls; `None` leaves the fluid unbounded.
    pub container: Option<BoxContainer>,
    /// Pressure solver.
    pub method: Method,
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

impl SolverConfig {
    /// The paper's parameters (Schüler 2022 §3.3): h = 1, ρ0 = 15, μ = 1, k = 2000, m = 0.25,
    /// Δt = 8 ms, forward Euler, gravity −9.81 along y, no container.
    pub fn paper() -> Self {
        Self {
            support_radius: 1.0,
            particle_mass: 0.25,
            rest_density: 15.0,
            viscosity: 1.0,
            eos: EquationOfState::Linear { stiffness: 2000.0 },
            clamp_negative_pressure: false,
            gravity: Vec3::new(0.0, -9.81, 0.0),
            integrator: Integrator::ForwardEuler,
            time_step: 0.008,
            container: None,
            method: Method::Wcsph,
            neighbor_search: NeighborAlgorithm::Grid,
            reorder_every: 0,
            speed_limit: None,
        }
    }
}
