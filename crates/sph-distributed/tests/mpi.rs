//! Issue 16's correctness goal over MPI (cargo feature `mpi`): `sph-mpi-check` run as one
//! process without `mpirun` and under `mpirun -np 1`, `2` and `3` writes the same report, bit
//! for bit, as a plain one-process `Simulation::new` run of the same scene in this test: every
//! step's statistics and the final positions, velocities, densities and pressures. WCSPH on all
//! four; PCISPH, DFSPH and PBF (which exchange and reduce inside their iterations) on 3 ranks.
//!
//! MPI can be initialised once per process, so the ranks are child processes (`mpirun`), not
//! threads of this test. Needs Open MPI's `mpirun` (`apt-get install openmpi-bin`).

#![cfg(feature = "mpi")]

use sph_solver::{Method, Simulation, Snapshot, StepStats};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;
use std::time::Instant;

const CHECK: &str = env!("CARGO_BIN_EXE_sph-mpi-check");

/// One MPI job at a time: waiting ranks poll, so two jobs on CI's 2 cores slow each other down
/// several times over.
static ONE_JOB: Mutex<()> = Mutex::new(());

fn scene_path(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(file)
}

// The report of `sph-mpi-check` (see its module doc), written here independently of the
// binary's code.
fn hex32(x: f32) -> String {
    format!("{:08x}", x.to_bits())
}

fn hex64(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

fn report(stats: &[StepStats], s: &Snapshot) -> String {
    let mut out = String::from("sph-mpi-check report 1\n");
    let n = s.positions.len();
    writeln!(
        out,
        "particles {n} steps {} time {}",
        stats.len(),
        hex64(s.time)
    )
    .unwrap();
    for st in stats {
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
        } = *st;
        let f32s = [dt, max_speed, cfl, density_error_mean, density_error_max];
        let f64s = [
            kinetic_energy,
            potential_energy,
            momentum.x,
            momentum.y,
            momentum.z,
        ];
        write!(out, "stats {step} {}", hex64(time)).unwrap();
        for x in f32s {
            write!(out, " {}", hex32(x)).unwrap();
        }
        for x in f64s {
            write!(out, " {}", hex64(x)).unwrap();
        }
        writeln!(out, " {} {solver_iterations}", hex32(mean_neighbors)).unwrap();
    }
    for i in 0..n {
        let (x, v) = (s.positions[i], s.velocities[i]);
        write!(out, "particle {i}").unwrap();
        for value in [x.x, x.y, x.z, v.x, v.y, v.z, s.densities[i], s.pressures[i]] {
            write!(out, " {}", hex32(value)).unwrap();
        }
        out.push('\n');
    }
    out
}

/// The run both sides make: a bundled scene, its spacing, the method and the steps.
#[derive(Clone, Copy)]
struct Case {
    name: &'static str,
    file: &'static str,
    spacing: Option<f32>,
    method: Method,
    steps: usize,
}

/// One process, no domain: `Simulation::new` with the scene's method replaced, as the binary
/// does.
fn one_process(case: Case) -> String {
    let Case {
        file,
        spacing,
        method,
        steps,
        ..
    } = case;
    let setup = sph_scenes::load(scene_path(file))
        .expect("a bundled scene")
        .build(&sph_scenes::Overrides {
            spacing,
            method: Some(method),
        })
        .expect("it builds");
    let mut sim =
        Simulation::new(setup.config, setup.positions, setup.velocities).expect("a valid scene");
    let stats: Vec<StepStats> = (0..steps).map(|_| sim.step().expect("stable")).collect();
    report(&stats, &sim.snapshot())
}

/// Runs `sph-mpi-check` (under `mpirun -np ranks`, or alone for `None`) and returns its report.
fn run_check(case: Case, ranks: Option<usize>) -> String {
    let Case {
        name,
        file,
        spacing,
        method,
        steps,
    } = case;
    let name = format!("{name} ({})", method.name());
    let label = ranks.map_or("no mpirun".to_string(), |n| format!("-np {n}"));
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "sph-mpi-check-{}-{}-{}-{}.txt",
        case.name.replace(' ', "_"),
        method.name(),
        ranks.unwrap_or(0),
        std::process::id()
    ));
    let mut command = match ranks {
        Some(n) => {
            let mut c = Command::new("mpirun");
            c.args(["--oversubscribe", "-np", &n.to_string(), CHECK]);
            c
        }
        None => Command::new(CHECK),
    };
    command
        .arg(scene_path(file))
        .args([
            "--steps",
            &steps.to_string(),
            "--method",
            method.name(),
            "--out",
        ])
        .arg(&out)
        // One thread per rank: 3 ranks on CI's 2 cores are already oversubscribed.
        .env("RAYON_NUM_THREADS", "1")
        // Open MPI refuses to run as root (as in CI's containers) without both.
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    if let Some(spacing) = spacing {
        command.args(["--spacing", &spacing.to_string()]);
    }
    let _job = ONE_JOB
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let start = Instant::now();
    let output = command.output().unwrap_or_else(|e| {
        if ranks.is_some() && e.kind() == std::io::ErrorKind::NotFound {
            panic!(
                "`mpirun` not found: the `mpi` feature's tests need Open MPI's launcher \
                 (apt-get install openmpi-bin)"
            )
        }
        panic!("{name}, {label}: cannot start {CHECK}: {e}")
    });
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{name}, {label}: {}\nstdout:\n{stdout}\nstderr:\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    eprintln!(
        "{name}, {label}: {:.2} s: {}",
        start.elapsed().as_secs_f64(),
        stdout.trim()
    );
    let text = std::fs::read_to_string(&out)
        .unwrap_or_else(|e| panic!("{name}, {label}: no report at {}: {e}", out.display()));
    let _ = std::fs::remove_file(&out);
    text
}

fn assert_identical(case: Case, runs: &[Option<usize>]) {
    let expected = one_process(case);
    let name = format!("{} ({})", case.name, case.method.name());
    for &ranks in runs {
        let label = ranks.map_or("no mpirun".to_string(), |n| format!("-np {n}"));
        let got = run_check(case, ranks);
        if got != expected {
            let line = expected
                .lines()
                .zip(got.lines())
                .position(|(a, b)| a != b)
                .unwrap_or(expected.lines().count().min(got.lines().count()));
            panic!(
                "{name}, {label}: the report differs from one process's at line {}:\n  \
                 one process: {}\n  MPI:         {}",
                line + 1,
                expected.lines().nth(line).unwrap_or("(end)"),
                got.lines().nth(line).unwrap_or("(end)")
            );
        }
    }
}

/// Alone, then under `mpirun -np 1`, `2` and `3`.
const EVERY_RUN: [Option<usize>; 4] = [None, Some(1), Some(2), Some(3)];

#[test]
fn mpi_dam_break_is_bit_identical_to_one_process() {
    // 8000 particles, 50 steps.
    let case = Case {
        name: "dam break",
        file: "dam_break.ron",
        spacing: None,
        method: Method::Wcsph,
        steps: 50,
    };
    assert_identical(case, &EVERY_RUN);
}

#[test]
fn mpi_coarse_dam_break_migrates_and_stays_bit_identical() {
    // 1000 particles for 400 steps (0.2 s): the column collapses and its front runs from 1.0 m
    // to 1.3 m along x, the slabs' axis, so particles keep crossing the cuts between processes
    // (besides the first step, which moves them from their round-robin start to their slabs).
    let case = Case {
        name: "coarse dam break",
        file: "dam_break.ron",
        spacing: Some(0.1),
        method: Method::Wcsph,
        steps: 400,
    };
    assert_identical(case, &EVERY_RUN);
}

#[test]
fn mpi_iterative_methods_are_bit_identical_on_three_processes() {
    // The 8000-particle dam break, 25 steps: PCISPH and DFSPH sum their errors over every
    // process in each iteration, PBF refreshes λ and positions in each of its iterations.
    for method in [Method::Pcisph, Method::Dfsph, Method::Pbf] {
        let case = Case {
            name: "dam break",
            file: "dam_break.ron",
            spacing: None,
            method,
            steps: 25,
        };
        assert_identical(case, &[Some(3)]);
    }
}
