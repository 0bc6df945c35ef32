//! Domain decomposition for the SPH solver: one fluid split over several ranks (processes or
//! threads), with results bit-identical to one process.
//!
//! **What it is.** An implementation of [`sph_solver::Domain`] that cuts the fluid into slabs
//! along one axis ([`SlabDomain`]), at particle-count quantiles so that every rank holds about the
//! same number of particles, and recomputes the cuts when the busiest rank holds more than 10 %
//! above the mean. At the start of every step particles migrate to the rank whose slab holds
//! them, carrying the method's per-particle state; each rank then receives *ghosts*, copies of
//! the particles within one support radius of its slab, and the solver refreshes them before
//! every pass that reads a field at neighbours. Messages go through a [`Transport`]: in-process
//! ranks on threads ([`ThreadTransport`], [`run_on_threads`]), or processes under `mpirun`
//! (`MpiTransport`, behind the cargo feature `mpi`; docs/distributed.md).
//!
//! Because the solver's neighbour order and sums do not depend on how particles are stored or
//! split (see [`sph_solver::domain`]), the particles after any number of steps are the same bits
//! on 1, 2 or 3 ranks as in one [`sph_solver::Simulation`]: the tests check it.
//!
//! Every method runs distributed: each refreshes its ghosts before every pass that reads a
//! field it computed at neighbours (PCISPH, DFSPH and PBF inside their iterations too) and tests
//! convergence over every rank's particles.
//!
//! **What it is not.** It knows no scene or file format and does no output.
//!
//! **Cargo feature `mpi`** (off by default; the default build needs no MPI or libclang): the
//! MPI transport `MpiTransport` over rsmpi, and `sph-mpi-check`, a driver that runs a bundled
//! scene with WCSPH under `mpirun -np N` and writes the final state's bits and every step's
//! statistics (the test `tests/mpi.rs` compares them with one process). It needs an MPI
//! library and libclang to build: `apt-get install libopenmpi-dev openmpi-bin libclang-dev`.
//!
//! # Example
//! ```
//! use glam::Vec3;
//! use sph_distributed::run_on_threads;
//! use sph_solver::{BoxContainer, Domain, Simulation, SolverConfig};
//!
//! let mut config = SolverConfig::paper();
//! config.clamp_negative_pressure = true;
//! config.container = Some(BoxContainer::new(Vec3::ZERO, Vec3::splat(3.0)));
//! let s = (config.particle_mass / config.rest_density).cbrt();
//! let positions: Vec<Vec3> = (0..216)
//!     .map(|i| Vec3::new(1.0, 1.0, 1.0) + Vec3::new((i % 6) as f32, (i / 6 % 6) as f32, (i / 36) as f32) * s)
//!     .collect();
//! let whole = {
//!     let mut sim = Simulation::new(config.clone(), positions.clone(), vec![Vec3::ZERO; 216]).unwrap();
//!     for _ in 0..10 { sim.step().unwrap(); }
//!     sim.snapshot()
//! };
//! // Three ranks; rank 0 starts with every particle, the first step moves them to their owners.
//! let parts = run_on_threads(3, |domain| {
//!     let mine = if domain.rank() == 0 { positions.clone() } else { Vec::new() };
//!     let ids = (0..mine.len() as u32).collect();
//!     let velocities = vec![Vec3::ZERO; mine.len()];
//!     let mut sim = Simulation::new_part(config.clone(), ids, mine, velocities, Box::new(domain)).unwrap();
//!     for _ in 0..10 { sim.step().unwrap(); }
//!     sim.gathered_snapshot()
//! });
//! assert!(parts.iter().all(|part| part.positions == whole.positions));
//! ```

#![warn(missing_docs)]

#[cfg(feature = "mpi")]
mod mpi;
mod slabs;
mod transport;

#[cfg(feature = "mpi")]
pub use self::mpi::{MpiError, MpiTransport, Threading};
pub use slabs::SlabDomain;
pub use transport::{ThreadTransport, Transport, run_on_threads, thread_transports};
