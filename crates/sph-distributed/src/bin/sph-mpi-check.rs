//! `sph-mpi-check`: runs a scene over MPI and reports the result's bits, so that runs on
//! different numbers of ranks (and one process) can be compared exactly.
//!
//! ```text
//! mpirun -np 3 sph-mpi-check scenes/dam_break.ron [--spacing 0.1] [--steps 50]
//!     [--method wcsph|pcisph|dfsph|pbf] [--out FILE]
//! ```
//!
//! The method is WCSPH unless `--method` names another (the scene's own is ignored, so that the
//! default check is the same for every scene).
//!
//! Every rank starts with every `ranks`-th particle (the first step migrates them to their
//! slabs) and runs the steps; then rank 0 gathers the particles and writes the report to
//! `--out` (the format below; the same on any number of ranks when the results are the same)
//! and prints one line: its FNV-1a hash, the particle count, the steps and the simulated time.
//! Without `mpirun` it runs as one rank.
//!
//! Report format (text; floats as the hexadecimal of their bits):
//! ```text
//! sph-mpi-check report 1
//! particles <n> steps <steps> time <f64 bits>
//! stats <step> <time> <dt> <max_speed> <cfl> <density_error_mean> <density_error_max>
//!       <kinetic_energy> <potential_energy> <momentum x y z> <mean_neighbors> <solver_iterations>
//! particle <id> <x y z> <vx vy vz> <density> <pressure>
//! ```
//! one `stats` line per step (on one line), one `particle` line per particle in id order.

use anyhow::{Context, Result, bail};
use sph_distributed::{MpiTransport, SlabDomain, Transport};
use sph_solver::{Method, Simulation, Snapshot, StepStats};
use std::fmt::Write as _;
use std::path::PathBuf;

const USAGE: &str = "usage: sph-mpi-check SCENE.ron [--spacing METRES] [--steps N] \
                     [--method wcsph|pcisph|dfsph|pbf] [--out FILE]";

struct Args {
    scene: PathBuf,
    spacing: Option<f32>,
    steps: u64,
    method: Method,
    out: Option<PathBuf>,
}

fn parse_args() -> Result<Args> {
    let mut args = std::env::args_os().skip(1);
    let mut scene = None;
    let mut spacing = None;
    let mut steps = 50;
    let mut method = Method::Wcsph;
    let mut out = None;
    while let Some(arg) = args.next() {
        let mut value = |name: &str| {
            args.next()
                .with_context(|| format!("{name} needs a value\n{USAGE}"))
        };
        match arg.to_str() {
            Some("--spacing") => {
                let v = value("--spacing")?;
                let s: f32 = v
                    .to_str()
                    .and_then(|s| s.parse().ok())
                    .with_context(|| format!("--spacing {v:?}: not a number"))?;
                if !(s.is_finite() && s > 0.0) {
                    bail!("--spacing {s}: must be a positive length in metres");
                }
                spacing = Some(s);
            }
            Some("--steps") => {
                let v = value("--steps")?;
                steps = v
                    .to_str()
                    .and_then(|s| s.parse().ok())
                    .with_context(|| format!("--steps {v:?}: not a whole number"))?;
            }
            Some("--method") => {
                let v = value("--method")?;
                method = v.to_str().and_then(Method::from_name).with_context(|| {
                    format!("--method {v:?}: not one of wcsph, pcisph, dfsph, pbf")
                })?;
            }
            Some("--out") => out = Some(PathBuf::from(value("--out")?)),
            Some("-h" | "--help") => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            Some(flag) if flag.starts_with('-') => bail!("unknown option {flag}\n{USAGE}"),
            _ if scene.is_none() => scene = Some(PathBuf::from(arg)),
            _ => bail!("more than one scene given\n{USAGE}"),
        }
    }
    let scene = scene.with_context(|| format!("no scene given\n{USAGE}"))?;
    Ok(Args {
        scene,
        spacing,
        steps,
        method,
        out,
    })
}

fn hex32(x: f32) -> String {
    format!("{:08x}", x.to_bits())
}

fn hex64(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

fn stats_line(s: &StepStats) -> String {
    // Destructured without `..`: a new field fails to compile here instead of going unchecked.
    let StepStats {
        step,
        time,
        dt,
        max_speed,
        cfl,
        density_error_mean,
        density_error_max,
        kinetic_energy,
        potential_energy,
        momentum,
        mean_neighbors,
        solver_iterations,
    } = *s;
    format!(
        "stats {step} {} {} {} {} {} {} {} {} {} {} {} {} {solver_iterations}",
        hex64(time),
        hex32(dt),
        hex32(max_speed),
        hex32(cfl),
        hex32(density_error_mean),
        hex32(density_error_max),
        hex64(kinetic_energy),
        hex64(potential_energy),
        hex64(momentum.x),
        hex64(momentum.y),
        hex64(momentum.z),
        hex32(mean_neighbors),
    )
}

fn report(stats: &[StepStats], s: &Snapshot) -> String {
    let mut out = String::new();
    let n = s.positions.len();
    out.push_str("sph-mpi-check report 1\n");
    let _ = writeln!(
        out,
        "particles {n} steps {} time {}",
        stats.len(),
        hex64(s.time)
    );
    for step in stats {
        out.push_str(&stats_line(step));
        out.push('\n');
    }
    for i in 0..n {
        let (x, v) = (s.positions[i], s.velocities[i]);
        let values = [x.x, x.y, x.z, v.x, v.y, v.z, s.densities[i], s.pressures[i]];
        let _ = write!(out, "particle {i}");
        for value in values {
            let _ = write!(out, " {}", hex32(value));
        }
        out.push('\n');
    }
    out
}

/// FNV-1a, 64 bits.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn main() -> Result<()> {
    let args = parse_args()?;
    let setup = sph_scenes::load(&args.scene)
        .with_context(|| format!("loading the scene {}", args.scene.display()))?
        .build(&sph_scenes::Overrides {
            spacing: args.spacing,
            method: Some(args.method),
        })
        .with_context(|| format!("building the scene {}", args.scene.display()))?;

    let transport = MpiTransport::initialize().context("initialising MPI")?;
    let (rank, ranks) = (transport.rank(), transport.ranks());
    let mine: Vec<usize> = (0..setup.positions.len())
        .filter(|i| i % ranks == rank)
        .collect();
    let ids = mine
        .iter()
        .map(|&i| u32::try_from(i).context("more than 2³² particles"))
        .collect::<Result<Vec<u32>>>()?;
    let mut sim = Simulation::new_part(
        setup.config,
        ids,
        mine.iter().map(|&i| setup.positions[i]).collect(),
        mine.iter().map(|&i| setup.velocities[i]).collect(),
        Box::new(SlabDomain::new(transport)),
    )
    .context("setting up this rank's part")?;

    let mut stats = Vec::new();
    for _ in 0..args.steps {
        let step = sim.step().context("stepping")?;
        stats.push(step);
    }
    let snapshot = sim.gathered_snapshot();
    let text = report(&stats, &snapshot);

    // Every rank's statistics are global reductions: check they are the same bits everywhere.
    let mine = fnv1a(text.as_bytes()).to_le_bytes().to_vec();
    let domain = sim.domain_mut().context("the simulation has no domain")?;
    let hashes = domain.all_gather(mine);
    if rank == 0 {
        if let Some(other) = hashes.iter().position(|h| *h != hashes[0]) {
            bail!("rank {other}'s statistics or gathered state differ from rank 0's");
        }
        if let Some(out) = &args.out {
            std::fs::write(out, &text).with_context(|| format!("writing {}", out.display()))?;
        }
        println!(
            "ranks {ranks} particles {} steps {} time {} hash {:016x}",
            snapshot.positions.len(),
            stats.len(),
            snapshot.time,
            fnv1a(text.as_bytes())
        );
    }
    Ok(())
}
