//! `cargo xtask bench-mpi`: what splitting the fluid over ranks costs on this machine (issue 16).
//!
//! The dam break at each particle count, run by the `sph` command in three ways, alternated
//! `--repeats` times: one process with `--threads` threads (the reference); `--threads` MPI
//! processes of one thread each (`mpirun -np T sph run --threads 1`, built with the `mpi`
//! feature, when `mpirun` is installed); and `--threads` in-process ranks sharing `--threads`
//! threads (`sph run --ranks T`). Each run's summary gives the throughput, the halo fraction,
//! the bytes sent per step and rank, and the time spent communicating (`--ranks 1,2,3,4` runs
//! those MPI process counts instead of `--threads`, for the scaling model's check); the table reports
//! medians and the ratio of each way's throughput to the reference's (issue 16's target: MPI
//! keeps ≥ 85 %). Writes `bench_mpi.csv` and `summary.json`.

use crate::harness::{self, Session, SpacingTies, Table, csv_field};
use anyhow::{Context, Result};
use serde_json::{Value, json};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

const SCENE: &str = "scenes/dam_break.ron";

/// Arguments of `cargo xtask bench-mpi`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Particle counts (the dam break refined to the nearest count).
    #[arg(long, value_delimiter = ',', default_values_t = [100_000u64, 1_000_000])]
    particles: Vec<u64>,
    /// Steps per run.
    #[arg(long, default_value_t = 10)]
    steps: u64,
    /// Alternations of the three ways (medians reported).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Threads of the reference, and ranks of the split runs [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
    /// MPI process counts to run, one thread each [default: --threads]; more processes than
    /// cores are oversubscribed (the scaling model's check at 1–4 ranks).
    #[arg(long, value_delimiter = ',')]
    ranks: Vec<usize>,
    /// A small, fast run (8000 particles, 5 steps, one repeat) to check that the tool works.
    #[arg(long)]
    quick: bool,
    /// Output folder [default: docs/bench_mpi].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Wait up to this many seconds in all for other processes to leave the machine.
    #[arg(long, default_value_t = 0.0)]
    wait_quiet: f64,
}

/// One run's summary JSON.
fn run_once(mut command: Command, summary: &Path) -> Result<Value> {
    let output = command
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .with_context(|| format!("running {command:?}"))?;
    anyhow::ensure!(
        output.status.success(),
        "{command:?} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = std::fs::read_to_string(summary)
        .with_context(|| format!("reading {}", summary.display()))?;
    Ok(serde_json::from_str(&text)?)
}

pub fn run(args: Args) -> Result<()> {
    let session = Session::start(args.out.as_deref(), "docs/bench_mpi", args.wait_quiet)?;
    session.warn_if_busy(|line| eprintln!("{line}"));
    let threads = session.threads(args.threads);
    let (counts, steps, repeats) = if args.quick {
        (vec![8_000], 5, 1)
    } else {
        (args.particles.clone(), args.steps, args.repeats.max(1))
    };
    let mpirun = Command::new("mpirun").arg("--version").output();
    let mpi = mpirun.is_ok_and(|o| o.status.success());
    let sph = harness::build_sph(&session.root, mpi)?;
    if !mpi {
        eprintln!(
            "warning: no mpirun here: the MPI processes are left out (apt-get install openmpi-bin libopenmpi-dev libclang-dev)"
        );
    }
    let scene = harness::load_scene(&session.root, SCENE)?;
    let summary_file = session.out.join("run.json");
    let mut rows = Vec::new();
    for &target in &counts {
        let (spacing, particles) = harness::spacing_for(&scene, target, SpacingTies::NearestGuess)?;
        let sph_args = |threads: usize| -> Vec<OsString> {
            format!(
                "run {SCENE} --spacing {spacing} --steps {steps} --format none --quiet --threads {threads} --summary {}",
                summary_file.display()
            )
            .split(' ')
            .map(OsString::from)
            .collect()
        };
        // Each way: its name, its program and the program's arguments.
        let mut ways = vec![(
            format!("1 process × {threads} threads"),
            sph.clone().into_os_string(),
            sph_args(threads),
        )];
        let processes = if args.ranks.is_empty() {
            vec![threads]
        } else {
            args.ranks.clone()
        };
        for &n in processes.iter().filter(|_| mpi) {
            let mut line: Vec<OsString> = ["--oversubscribe", "-np", &n.to_string()]
                .map(OsString::from)
                .into();
            line.push(sph.clone().into_os_string());
            line.extend(sph_args(1));
            let way = format!("{n} MPI processes × 1 thread");
            ways.push((way, "mpirun".into(), line));
        }
        let mut line = sph_args(threads);
        line.extend(["--ranks".into(), threads.to_string().into()]);
        let way = format!("{threads} in-process ranks on {threads} threads");
        ways.push((way, sph.clone().into_os_string(), line));
        let mut samples: Vec<Vec<Value>> = vec![Vec::new(); ways.len()];
        for repeat in 0..repeats {
            for (k, (way, program, line)) in ways.iter().enumerate() {
                eprintln!("{particles} particles, {way}, repeat {}", repeat + 1);
                let mut command = Command::new(program);
                command.current_dir(&session.root).args(line);
                samples[k].push(run_once(command, &summary_file)?);
            }
        }
        let median_of = |k: usize, key: &str| {
            let mut v: Vec<f64> = samples[k].iter().filter_map(|s| s[key].as_f64()).collect();
            harness::median(&mut v)
        };
        // The medians of each way, as the summary records them and the CSV writes them.
        let reference = median_of(0, "particle_steps_per_s");
        for (k, (way, ..)) in ways.iter().enumerate() {
            let rate = median_of(k, "particle_steps_per_s");
            rows.push(json!({
                "particles": particles,
                "way": way,
                "particle_steps_per_s": rate,
                "ratio_to_one_process": rate / reference,
                "halo_fraction": median_of(k, "halo_fraction"),
                "bytes_sent_per_step_per_rank": median_of(k, "bytes_sent_per_step_per_rank"),
                "communication_share": median_of(k, "communication_s") / median_of(k, "wall_time_s"),
            }));
        }
    }
    let _ = std::fs::remove_file(&summary_file);
    let mut table = Table::new()
        .col("particles", |r: &Value| r["particles"].to_string())
        .col("way", |r| csv_field(r["way"].as_str().unwrap_or("")));
    for (key, digits) in [
        ("particle_steps_per_s", 0),
        ("ratio_to_one_process", 3),
        ("halo_fraction", 3),
        ("bytes_sent_per_step_per_rank", 0),
        ("communication_share", 3),
    ] {
        table = table.fixed(key, digits, move |r| r[key].as_f64().unwrap_or(f64::NAN));
    }
    session.write("bench_mpi.csv", &table.csv(&rows))?;
    println!("{}", table.text(&rows));
    session.write_json(
        "summary.json",
        &session.summary(json!({
            "scene": SCENE,
            "steps": steps,
            "repeats": repeats,
            "threads": threads,
            "mpi": mpi,
            "load": session.load_json(),
            "rows": rows,
        })),
    )?;
    eprintln!("{:.0} s; wrote {}", session.wall_s(), session.written());
    Ok(())
}
