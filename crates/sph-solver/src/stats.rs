//! Per-step statistics, the same for every method so that methods can be compared.

use glam::DVec3;

/// What one step did and the state it left.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StepStats {
    /// Steps taken so far (this step included).
    pub step: u64,
    /// Simulated time at the end of the step (s).
    pub time: f64,
    /// The step's Δt (s).
    pub dt: f32,
    /// Largest particle speed at the end of the step (m/s).
    pub max_speed: f32,
    /// Courant number `Δt · v_max / h` (the adaptive-step literature keeps it ≲ 0.4).
    pub cfl: f32,
    /// Mean over all particles of the relative compression `max(ρ − ρ0, 0) / ρ0` (0.01 = 1 %).
    ///
    /// Only compression counts: particles at a free surface lack neighbours and are under-dense
    /// by construction, which says nothing about incompressibility (the convention of
    /// PCISPH/DFSPH and SPlisHSPlasH).
    pub density_error_mean: f32,
    /// Largest relative compression of any particle.
    pub density_error_max: f32,
    /// Kinetic energy `Σ ½ m |v|²` (J) at the end of the step.
    pub kinetic_energy: f64,
    /// Gravitational potential energy `−Σ m g·x` (J, zero at the origin) at the end of the step.
    pub potential_energy: f64,
    /// Total linear momentum `Σ m v` (kg·m/s) at the end of the step.
    pub momentum: DVec3,
    /// Mean neighbour count in this step's neighbour lists.
    pub mean_neighbors: f32,
    /// Pressure-solver iterations this step (1 for WCSPH, which does not iterate).
    pub solver_iterations: u32,
}
