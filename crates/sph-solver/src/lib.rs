//! The SPH fluid solver: particle state, pressure solvers behind one trait, integrators and a box
//! container, driven step by step through [`Simulation`].
//!
//! **What it is.** A library that advances a particle fluid in time. State is a structure of
//! arrays ([`Particles`]); every pass is a rayon-parallel loop over the neighbour lists built once
//! per step; the pressure solver is chosen by [`Method`] and implemented in one file per method
//! under `methods/` behind [`PressureSolver`]. Per-step statistics ([`StepStats`]: simulated time,
//! max speed, CFL number, density error, energy, momentum) are the same for every method.
//!
//! Methods available: WCSPH (Müller et al. 2003) with a linear or Tait equation of state and
//! forward Euler, symplectic Euler or leap-frog integration; PCISPH (Solenthaler & Pajarola
//! 2009), DFSPH (Bender & Koschier 2015/2017) and position based fluids (Macklin & Müller 2013),
//! each one file under `methods/`. Fixed or adaptive (CFL) time steps for every method.
//!
//! **What it is not.** It does no I/O, never prints, and knows no file or scene format: scenes are
//! turned into a [`SolverConfig`] and initial particles by `sph-scenes`; frames are written by
//! `sph-io`.
//!
//! **Costs follow the scene.** No viscosity pass runs when `viscosity` is zero (the force loop is
//! compiled without it), and a zero gravity adds nothing.
//!
//! # Example
//! ```
//! use glam::Vec3;
//! use sph_solver::{BoxContainer, Simulation, SolverConfig};
//!
//! // A small block of the seed paper's fluid falling in a box.
//! let mut config = SolverConfig::paper();
//! config.clamp_negative_pressure = true; // the paper's tension would blow this block up
//! config.container = Some(BoxContainer { restitution: 0.3, ..BoxContainer::new(Vec3::ZERO, Vec3::splat(3.0)) });
//! let s = (config.particle_mass / config.rest_density).cbrt(); // spacing at rest density
//! let mut positions = Vec::new();
//! for i in 0..5 { for j in 0..5 { for k in 0..5 {
//!     positions.push(Vec3::new(1.0, 1.0, 1.0) + Vec3::new(i as f32, j as f32, k as f32) * s);
//! }}}
//! let velocities = vec![Vec3::ZERO; positions.len()];
//! let mut sim = Simulation::new(config, positions, velocities).unwrap();
//! for _ in 0..10 {
//!     let stats = sim.step().expect("stable at the paper's 8 ms step");
//!     assert!(stats.max_speed.is_finite());
//! }
//! assert!((sim.time() - 0.08).abs() < 1e-9);
//! ```

#![warn(missing_docs)]

mod boundary;
mod boundary_particles;
mod checkpoint;
mod config;
mod container;
pub mod diagnostics;
pub mod domain;
mod eos;
mod error;
pub mod integrator;
pub mod methods;
mod particles;
pub mod passes;
pub mod probes;
mod simulation;
mod stats;

pub use boundary::{Face, Solid, WallBoundary, WallPressureFilter, WallSample, boundary_samples};
pub use boundary_particles::BoundaryParticles;
pub use checkpoint::{CHECKPOINT_VERSION, Checkpoint, CheckpointError};
pub use config::{
    Integrator, KernelFamily, Method, NeighborAlgorithm, PressureSolverSettings, Settling,
    SolverConfig, StepLimits, TimeStepping, ViscosityModel, WallModel, WallPressure,
};
pub use container::{BoxContainer, Contacts, Obstacle};
pub use domain::{Communication, Domain, Field};
pub use eos::EquationOfState;
pub use error::{BlowUp, BlowUpCause, ConfigError};
pub use methods::{PressureSolver, SolveReport, StepContext, rest_mass};
pub use particles::{ParticleRecord, Particles, decode_f32s, encode_state};
pub use simulation::{SettleReport, Simulation, Snapshot, StageTimings, validate_config};
pub use stats::StepStats;
