//! Scene files for the `sph` solver: a RON format, its validation with file positions, and the
//! conversion into a [`sph_solver::SolverConfig`] and initial particles.
//!
//! **What it is.** [`load`] (or [`parse`]) reads a scene into a [`LoadedScene`]; its
//! [`LoadedScene::build`] checks every value and samples the fluid blocks into a [`Setup`] ready
//! for [`sph_solver::Simulation::new`]. Every error is a [`SceneError`] naming the file, the
//! line:column and the field (`fluid[1].max`), whether RON rejected the text (syntax, unknown
//! field, wrong type) or the value makes no sense (a negative spacing, a block outside the
//! domain, overlapping blocks, too many particles — refused before allocating).
//!
//! **What it is not.** It does not run simulations or write output. The format's reference is
//! the documentation of [`format::Scene`] and the bundled scenes under `scenes/`.
//!
//! # Example
//! ```
//! let text = r#"
//! Scene(
//!     name: "tiny",
//!     domain: (min: (0, 0, 0), max: (1, 1, 1)),
//!     fluid: [(min: (0, 0, 0), counts: (4, 4, 4))],
//!     particles: (spacing: 0.05),
//!     material: (rest_density: 1000, eos: Tait(stiffness: 2e5)),
//!     kernel: (support: 0.1),
//!     time: (dt: 0.0005, duration: 0.01),
//! )"#;
//! let scene = sph_scenes::parse(text, None).unwrap();
//! let setup = scene.build(&Default::default()).unwrap();
//! assert_eq!(setup.positions.len(), 64);
//! // ρ0 s³, corrected by the density kernel's lattice sum (about 1 %):
//! assert!((setup.config.particle_mass / (1000.0 * 0.05f32.powi(3)) - 1.0).abs() < 0.02);
//!
//! let bad = text.replace("spacing: 0.05", "spacing: -0.05");
//! let error = sph_scenes::parse(&bad, None).unwrap().build(&Default::default()).unwrap_err();
//! assert!(error.to_string().contains("`particles.spacing` must be positive"));
//! ```

#![warn(missing_docs)]

mod error;
pub mod format;
mod locate;
mod setup;

pub use error::{Location, SceneError};
pub use format::Scene;
pub use locate::{Position, Segment, locate};
pub use setup::{
    DEFAULT_PROBE_INTERVAL, EQUILIBRIUM_START, LoadedScene, MAX_PARTICLES,
    MAX_SUPPORT_OVER_SPACING, Overrides, Setup, load, parse,
};
