//! `mpirun -np N sph run …` (cargo feature `mpi`, issue 16): the ranks are MPI processes, and
//! rank 0 writes the frames, the series and the summary byte for byte as one process does
//! (every method; the summary adds `ranks`). Needs Open MPI's `mpirun`
//! (`apt-get install openmpi-bin`); `.ci/run` installs it, or says the test is skipped.

#![cfg(feature = "mpi")]

mod common;

use common::{files, text};
use std::path::Path;
use std::process::Command;

fn run(dir: &Path, processes: usize, method: &str) -> (Vec<(String, Vec<u8>)>, serde_json::Value) {
    let out = dir.join(format!("{method}_{processes}"));
    let summary = dir.join(format!("{method}_{processes}.json"));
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
