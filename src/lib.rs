//! `sph`: a 3D Smoothed Particle Hydrodynamics fluid solver — the facade over its layered crates.
//!
//! **What it is.** One dependency that re-exports every layer, and the owner of the
//! workspace-level `tests/` and `benches/`:
//!
//! | module | crate | what |
//! |---|---|---|
//! | [`kernels`] | `sph-kernels` | smoothing kernels |
//! | [`neighbors`] | `sph-neighbors` | neighbour search |
//! | [`solver`] | `sph-solver` | particle state, methods, [`solver::Simulation`] |
//! | [`scenes`] | `sph-scenes` | the RON scene format |
//! | [`io`] | `sph-io` | VTK and CSV output |
//!
//! **What it is not.** The command line: that is the `sph` binary of `sph-cli`.
//!
//! # Example
//! ```
//! let scene = sph::scenes::load(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper/case1_block.ron")).unwrap();
//! let setup = scene.build(&Default::default()).unwrap();
//! let mut sim = sph::solver::Simulation::new(setup.config, setup.positions, setup.velocities).unwrap();
//! sim.step().unwrap();
//! assert_eq!(sim.particles().len(), 1000);
//! ```

#![warn(missing_docs)]

pub use sph_io as io;
pub use sph_kernels as kernels;
pub use sph_neighbors as neighbors;
pub use sph_scenes as scenes;
pub use sph_solver as solver;
