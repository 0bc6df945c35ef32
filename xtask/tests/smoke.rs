//! The xtask's sweeps and charts end to end, each in its `--quick` form: the command runs,
//! exits zero and leaves its tables and charts behind. These are smoke tests (that the tools
//! work), not measurements; the figures come from the full runs (docs/performance.md,
//! docs/validation.md, docs/stability/).
//!
//! They run the xtask binary that `cargo test` builds (the test profile, sharing the workspace's
//! dependencies), which is why `.ci/run` no longer builds the xtask in the release profile for them.

use std::path::Path;
use std::process::Command;

/// Runs `xtask ARGS --out DIR` in a fresh directory and returns it, with the command's output
/// in the panic message when it fails.
fn run_quick(task: &str, extra: &[&str]) -> tempfile::TempDir {
    let out = tempfile::tempdir().expect("a temporary directory");
    let output = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .arg(task)
        .arg("--quick")
        .args(extra)
        .arg("--out")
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
    out
}

/// Asserts that each named file exists under `dir` and is not empty.
fn assert_written(dir: &Path, files: &[&str]) {
    for file in files {
        let path = dir.join(file);
        let len = std::fs::metadata(&path)
            .unwrap_or_else(|e| panic!("{} was not written: {e}", path.display()))
            .len();
        assert!(len > 0, "{} is empty", path.display());
    }
}

/// Asserts that at least one file under `dir` has the extension `ext` (the charts' names carry
/// the scene and method).
fn assert_some_file_with_extension(dir: &Path, ext: &str) {
    let found = std::fs::read_dir(dir)
        .expect("the output directory")
        .filter_map(Result::ok)
        .any(|e| e.path().extension().is_some_and(|x| x == ext));
    assert!(found, "no .{ext} file in {}", dir.display());
}

#[test]
fn bench_sweep_quick_writes_its_table_summary_and_chart() {
    let out = run_quick("bench-sweep", &[]);
    assert_written(out.path(), &["results.csv", "summary.json"]);
    assert_some_file_with_extension(out.path(), "svg");
}

#[test]
fn stability_quick_writes_its_cells_edges_and_maps() {
    let out = run_quick("stability", &[]);
    assert_written(out.path(), &["cells.csv", "edges.csv", "summary.json"]);
    assert_some_file_with_extension(out.path(), "svg");
}

#[test]
fn accuracy_quick_writes_its_points_and_charts() {
    let out = run_quick("accuracy", &[]);
    assert_written(out.path(), &["points.csv", "summary.json"]);
    assert_some_file_with_extension(out.path(), "svg");
}

#[test]
fn validate_quick_writes_its_results_and_summary() {
    let out = run_quick("validate", &[]);
    assert_written(out.path(), &["results.csv", "results.json", "summary.md"]);
}
