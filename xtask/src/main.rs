//! Project tasks that are not part of the shipped crates, run as `cargo xtask <task>`
//! (the alias in `.cargo/config.toml` builds this package in release mode).
//!
//! One module per task: add a variant to [`Task`] and a module with an `Args` struct and a
//! `run` function, built on the shared experiment harness (`harness.rs`: the session, the
//! repeats, the tables, the CSV/JSON and charts; `chart.rs`: what every chart shares).

mod accuracy;
mod bench_mpi;
mod bench_peers;
mod bench_sweep;
mod chart;
mod fps_chart;
mod harness;
mod heat_map;
mod machine;
mod pareto_chart;
mod stability;
mod validate;

use clap::{Parser, Subcommand};

/// Project tasks for the sph workspace.
#[derive(Parser, Debug)]
#[command(name = "cargo xtask", bin_name = "cargo xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand, Debug)]
enum Task {
    /// Steps per second (the seed paper's FPS) against particle count, for every paper case and
    /// the dam break, comparing the paper's all-pairs search on one thread with the grid on one
    /// and on all threads; writes a CSV, charts and a summary.
    BenchSweep(bench_sweep::Args),
    /// The dam break in sph (DFSPH, WCSPH) and in salva3d 0.11 (DFSPH), same particles, spacing
    /// and tolerance, all threads: checks that both do the same physics, then compares
    /// particle-steps per second and peak memory per particle; CSV, chart, summary.
    BenchPeers(bench_peers::Args),
    /// Where each method is stable, inaccurate or blows up on the paper's case 1: maps over
    /// time step × stiffness (WCSPH, both integrators), × resolution (PCISPH, DFSPH) or ×
    /// iterations (PBF), the edges located by bisection against the CFL bounds; CSV, heat maps.
    Stability(stability::Args),
    /// Accuracy against cost for every method over resolutions and time steps on the Martin &
    /// Moyce dam break and the resting tank: wall seconds per simulated second against density
    /// error and front error, with the Pareto front; CSV, scatter charts.
    Accuracy(accuracy::Args),
    /// SPHERIC Test 2 (Kleefsman et al. 2005, the dam break onto a box) against the experiment:
    /// each method at each spacing for 6 s; heights' RMS errors, P1's arrival, P1's and P2's
    /// peaks, wall time; CSV, JSON, summary, charts of every probe.
    Validate(validate::Args),
    /// What splitting the fluid over ranks costs (issue 16): the dam break at ~100k and ~1M
    /// particles in one process with all threads, as MPI processes of one thread each (when
    /// mpirun is installed) and as in-process ranks; throughput ratios, halo fraction, bytes per
    /// step and rank, communication share; CSV, summary.
    BenchMpi(bench_mpi::Args),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().task {
        Task::BenchSweep(args) => bench_sweep::run(args),
        Task::BenchPeers(args) => bench_peers::run(args),
        Task::Stability(args) => stability::run(args),
        Task::Accuracy(args) => accuracy::run(args),
        Task::Validate(args) => validate::run(args),
        Task::BenchMpi(args) => bench_mpi::run(args),
    }
}
