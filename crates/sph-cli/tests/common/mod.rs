//! Helpers shared by the end-to-end tests of the `sph` binary.
#![allow(dead_code)]

use std::process::{Command, Output};

/// Runs the built `sph` binary from the crate's directory and waits for it.
pub fn sph(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sph"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("sph runs")
}

/// The JSON summary a run wrote with `--summary`.
pub fn summary(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("the summary was written"))
        .expect("the summary is JSON")
}

/// Process output as text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Asserts that a run succeeded, showing its output when it did not.
pub fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        text(&o.stdout),
        text(&o.stderr)
    );
}

/// Every file directly in `dir` (not in its folders), by name, with its bytes (sorted by name).
pub fn files(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|path| path.is_file())
        .map(|path| {
            (
                path.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&path).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

/// Every frame of the series in `dir` (`.vtu` or `.pvtu` in pieces) as its time and its rows
/// (position, velocity, density, pressure as bits), sorted: pieces hold each rank's particles.
pub fn frame_rows(dir: &std::path::Path) -> Vec<(u64, Vec<[u32; 8]>)> {
    sph_io::read_series(dir.join("series.pvd"))
        .unwrap()
        .into_iter()
        .map(|f| {
            let mut rows: Vec<[u32; 8]> = (0..f.len())
                .map(|i| {
                    let (p, v) = (f.positions[i], f.velocities[i]);
                    [p.x, p.y, p.z, v.x, v.y, v.z, f.densities[i], f.pressures[i]].map(f32::to_bits)
                })
                .collect();
            rows.sort_unstable();
            (f.time.to_bits(), rows)
        })
        .collect()
}
