//! `mpirun -np N sph run …` (cargo feature `mpi`, issue 16): the ranks are MPI processes, and
//! rank 0 writes the frames, the series and the summary byte for byte as one process does
//! (every method; the summary adds `ranks`). Needs Open MPI's `mpirun`
//! (`apt-get install openmpi-bin`); `.ci/run` installs it, or says the test is skipped.

#![cfg(feature = "mpi")]

mod common;

use common::{files, frame_rows, text};
use std::path::Path;
use std::process::Command;

fn run(dir: &Path, processes: usize, method: &str) -> (Vec<(String, Vec<u8>)>, serde_json::Value) {
    run_with(dir, processes, method, &[])
}

fn run_with(
    dir: &Path,
    processes: usize,
    method: &str,
    extra: &[&str],
) -> (Vec<(String, Vec<u8>)>, serde_json::Value) {
    let out = dir.join(format!("{method}_{processes}{}", extra.concat()));
    let summary = dir.join(format!("{method}_{processes}{}.json", extra.concat()));
    let sph = env!("CARGO_BIN_EXE_sph");
    let args = [
        "run",
        "dam_break",
        "--spacing",
        "0.1",
        "--steps",
        "30",
        "--every",
        "10",
        "--method",
        method,
        "--threads",
        "1",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ];
    let mut command = if processes == 1 {
        Command::new(sph)
    } else {
        let mut mpirun = Command::new("mpirun");
        mpirun.args(["--oversubscribe", "-np", &processes.to_string(), sph]);
        mpirun
    };
    let o = command
        .args(args)
        .args(extra)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("mpirun runs (apt-get install openmpi-bin)");
    assert!(
        o.status.success(),
        "{method} on {processes} processes: {}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    let summary = serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap();
    (files(&out), summary)
}

#[test]
fn mpirun_writes_the_frames_of_one_process_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    for method in ["wcsph", "pcisph", "dfsph", "pbf"] {
        let (one, one_summary) = run(dir.path(), 1, method);
        assert_eq!(
            one.len(),
            5,
            "{method}: frames at steps 0, 10, 20, 30 and the series"
        );
        let processes: &[usize] = if method == "wcsph" { &[2, 3] } else { &[3] };
        for &n in processes {
            let (split, summary) = run(dir.path(), n, method);
            assert!(split == one, "{method} on {n} processes wrote other files");
            assert_eq!(summary["ranks"], n, "{method}");
            for key in ["particles", "steps", "density_error_mean", "max_speed"] {
                assert_eq!(
                    summary[key], one_summary[key],
                    "{method}, {n} processes: {key}"
                );
            }
        }
    }
}

#[test]
fn mpirun_writes_pieces_that_hold_the_particles_of_one_process() {
    let dir = tempfile::tempdir().unwrap();
    run(dir.path(), 1, "dfsph");
    let (files, summary) = run_with(dir.path(), 3, "dfsph", &["--pieces"]);
    assert_eq!(summary["ranks"], 3);
    assert_eq!(
        files
            .iter()
            .filter(|(name, _)| name.ends_with(".pvtu"))
            .count(),
        4
    );
    let pieces = dir.path().join("dfsph_3--pieces");
    assert!(pieces.join(sph_io::piece_name(3, 2)).is_file());
    assert!(frame_rows(&pieces) == frame_rows(&dir.path().join("dfsph_1")));
}

#[test]
fn a_rank_that_dies_ends_the_run_and_leaves_a_valid_series() {
    // Kill -9 one rank of `mpirun -np 2 sph run`: mpirun ends the job with a message naming
    // the rank, and every frame in `series.pvd` is complete (files are written under a
    // temporary name and renamed, the series rewritten after each frame). The message is
    // mpirun's, not rank 0's: rank 0 is stopped by mpirun before it could say more.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dies");
    let mpirun = Command::new("mpirun")
        .args(["--oversubscribe", "-np", "2", env!("CARGO_BIN_EXE_sph")])
        .args([
            "run",
            "dam_break",
            "--duration",
            "1000",
            "--every",
            "5",
            "--threads",
            "1",
        ])
        .args(["--quiet", "--out", out.to_str().unwrap()])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("mpirun runs");
    // Killed if the test fails before the job ends, so that no rank outlives it.
    struct Job(std::process::Child);
    impl Drop for Job {
        fn drop(&mut self) {
            let _ = self.0.kill();
        }
    }
    let mut mpirun = Job(mpirun);
    let pvd = out.join("series.pvd");
    let start = std::time::Instant::now();
    while !sph_io::read_pvd(&pvd).is_ok_and(|s| s.len() >= 3) {
        assert!(start.elapsed().as_secs() < 60, "no frames after 60 s");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // The ranks are the processes whose command line starts with sph and names this output
    // directory (mpirun's starts with mpirun).
    let pattern = format!("^{} run .*{}", env!("CARGO_BIN_EXE_sph"), out.display());
    let pids = Command::new("pgrep")
        .args(["-f", "--", &pattern])
        .output()
        .expect("pgrep runs");
    let pids: Vec<String> = text(&pids.stdout).lines().map(str::to_owned).collect();
    assert!(pids.len() >= 2, "ranks: {pids:?}");
    let victim = pids.last().unwrap();
    Command::new("kill")
        .args(["-9", victim])
        .status()
        .expect("kill runs");
    let status = mpirun.0.wait().expect("mpirun ends");
    let mut stderr = String::new();
    std::io::Read::read_to_string(mpirun.0.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(!status.success(), "{stderr}");
    assert!(stderr.contains("rank"), "mpirun names the rank: {stderr}");
    let frames = sph_io::read_series(&pvd).expect("the series is valid");
    assert!(frames.len() >= 3);
    assert!(frames.iter().all(|f| f.positions.len() == 8000));
}
