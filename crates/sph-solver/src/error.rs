//! Errors: an invalid configuration, and a simulation that blew up.

use glam::Vec3;

/// A configuration or initial state the solver refuses to run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A parameter that must be positive and finite is not.
    #[error("`{field}` must be positive and finite, got {value}")]
    NotPositive {
        /// The parameter's name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A parameter that must be finite is not.
    #[error("`{field}` must be finite, got {value}")]
    NotFinite {
        /// The parameter's name.
        field: &'static str,
        /// Its value (as text, since it may be a vector).
        value: String,
    },
    /// A coefficient outside its allowed range.
    #[error("`{field}` must lie in [{min}, {max}], got {value}")]
    OutOfRange {
        /// The parameter's name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// A checkpoint that does not fit the configuration it is resumed with.
    #[error("the checkpoint cannot be resumed: {reason}")]
    InvalidCheckpoint {
        /// What does not fit.
        reason: String,
    },
    /// There is nothing to simulate.
    #[error("the fluid has no particles")]
    NoParticles,
    /// Another process's part of a distributed fluid is invalid (that process reports why).
    #[error("the fluid's part on rank {rank} is invalid")]
    OtherPart {
        /// The rank whose part was refused.
        rank: usize,
    },
    /// Per-particle arrays of different lengths.
    #[error("{positions} positions but {velocities} velocities")]
    LengthMismatch {
        /// Number of positions.
        positions: usize,
        /// Number of velocities.
        velocities: usize,
    },
    /// A particle starts with a non-finite position or velocity.
    #[error("particle {index} has a non-finite {quantity} {value}")]
    NonFiniteParticle {
        /// Particle index.
        index: usize,
        /// `"position"` or `"velocity"`.
        quantity: &'static str,
        /// The offending vector.
        value: Vec3,
    },
    /// A particle starts outside the container.
    #[error("particle {index} at {position} is outside the container [{min}, {max}]")]
    OutsideContainer {
        /// Particle index.
        index: usize,
        /// Its position.
        position: Vec3,
        /// Container lower corner.
        min: Vec3,
        /// Container upper corner.
        max: Vec3,
    },
    /// The container is empty or inverted.
    #[error("the container's min {min} must be below its max {max} on every axis")]
    InvalidContainer {
        /// Lower corner.
        min: Vec3,
        /// Upper corner.
        max: Vec3,
    },
    /// An obstacle is empty, inverted or not finite.
    #[error("obstacle {index}: min {min} must be below max {max} on every axis")]
    InvalidObstacle {
        /// Obstacle index.
        index: usize,
        /// Lower corner.
        min: Vec3,
        /// Upper corner.
        max: Vec3,
    },
    /// A particle starts inside a solid obstacle.
    #[error("particle {index} at {position} starts inside obstacle {obstacle}")]
    InsideObstacle {
        /// Particle index.
        index: usize,
        /// Its position.
        position: Vec3,
        /// Obstacle index.
        obstacle: usize,
    },
}

/// Why a run was stopped as blown up.
#[derive(Debug, Clone, PartialEq)]
pub enum BlowUpCause {
    /// A position, velocity, density or pressure became NaN or infinite.
    NonFinite {
        /// Original (stable) id of the particle: the lowest id of those in this state.
        particle: u32,
        /// Which quantity.
        quantity: &'static str,
    },
    /// A particle moved faster than the scene's speed limit.
    SpeedLimit {
        /// Original id of the particle: the lowest id of those over the limit.
        particle: u32,
        /// Its speed.
        speed: f32,
        /// The limit.
        limit: f32,
    },
    /// A particle left the container (it cannot, unless the state is corrupt).
    Escaped {
        /// Original id of the particle.
        particle: u32,
        /// Its position.
        position: Vec3,
    },
    /// Kinetic + potential energy grew past [`crate::SolverConfig::energy_growth_limit`]:
    /// nothing in a scene adds energy, so the scheme is running away.
    EnergyGrowth {
        /// The growth, as a fraction of the initial energy (0.12 = 12 %).
        growth: f64,
        /// The limit it passed, as a fraction.
        limit: f64,
    },
}

impl BlowUpCause {
    /// The particle it names, if any (an energy growth names none).
    pub fn particle(&self) -> Option<u32> {
        match *self {
            BlowUpCause::NonFinite { particle, .. }
            | BlowUpCause::SpeedLimit { particle, .. }
            | BlowUpCause::Escaped { particle, .. } => Some(particle),
            BlowUpCause::EnergyGrowth { .. } => None,
        }
    }
}

impl std::fmt::Display for BlowUpCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BlowUpCause::NonFinite { particle, quantity } => {
                write!(f, "particle {particle} has a non-finite {quantity}")
            }
            BlowUpCause::SpeedLimit {
                particle,
                speed,
                limit,
            } => write!(
                f,
                "particle {particle} reached {speed:.3e} m/s, over the speed limit {limit:.3e} m/s \
                 (time step too large for this stiffness?)"
            ),
            BlowUpCause::Escaped { particle, position } => {
                write!(f, "particle {particle} escaped the container to {position}")
            }
            BlowUpCause::EnergyGrowth { growth, limit } => write!(
                f,
                "energy grew by {:.1} % (kinetic + potential, over the limit {:.1} %): the time \
                 step is too large for this scheme, or the scheme gains energy",
                growth * 100.0,
                limit * 100.0
            ),
        }
    }
}

/// The simulation became unphysical on `step`; the state is that of the end of that step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("simulation blew up at step {step} (t = {time:.6} s): {cause}")]
pub struct BlowUp {
    /// The step (1-based count of steps taken) on which it was detected.
    pub step: u64,
    /// Simulated time at the end of that step.
    pub time: f64,
    /// What was found.
    pub cause: BlowUpCause,
}
