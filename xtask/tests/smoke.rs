//! The xtask's sweeps and charts end to end, each in its `--quick` form: the command runs,
//! exits zero and leaves its tables and charts behind. These are smoke tests (that the tools
//! work), not measurements; the figures come from the full runs (docs/performance.md,
//! docs/validation.md, docs/stability/).
//!
//! They run the xtask binary that `cargo test` builds (the test profile, sharing the workspace's
//! dependencies), which is why `.ci/run` no longer builds the xtask in the release profile for them.

use std::process::Command;

/// Runs `xtask TASK --quick --out DIR` in a fresh directory and asserts that it succeeds (with
/// the command's output in the panic message when it fails), that each of `files` is written
/// and not empty, and, when `charts`, that at least one `.svg` chart is there (the charts'
/// names carry the scene and method).
fn assert_quick_run_writes(task: &str, files: &[&str], charts: bool) {
    let out = tempfile::tempdir().expect("a temporary directory");
    let output = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args([task, "--quick", "--out"])
        .arg(out.path())
        .output()
        .expect("the xtask binary runs");
    assert!(
        output.status.success(),
        "xtask {task} --quick failed ({}):\n{}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let dir = out.path();
    for file in files {
        let path = dir.join(file);
        let len = std::fs::metadata(&path)
            .unwrap_or_else(|e| panic!("{} was not written: {e}", path.display()))
            .len();
        assert!(len > 0, "{} is empty", path.display());
    }
    if charts {
        let found = std::fs::read_dir(dir)
            .expect("the output directory")
            .filter_map(Result::ok)
            .any(|e| e.path().extension().is_some_and(|x| x == "svg"));
        assert!(found, "xtask {task}: no .svg chart in {}", dir.display());
    }
}

#[test]
fn bench_sweep_quick_writes_its_table_summary_and_chart() {
    assert_quick_run_writes("bench-sweep", &["results.csv", "summary.json"], true);
}

#[test]
fn stability_quick_writes_its_cells_edges_and_maps() {
    assert_quick_run_writes(
        "stability",
        &["cells.csv", "edges.csv", "summary.json"],
        true,
    );
}

#[test]
fn accuracy_quick_writes_its_points_and_charts() {
    assert_quick_run_writes("accuracy", &["points.csv", "summary.json"], true);
}

#[test]
fn validate_quick_writes_its_results_and_summary() {
    assert_quick_run_writes(
        "validate",
        &["results.csv", "results.json", "summary.md"],
        false,
    );
}
