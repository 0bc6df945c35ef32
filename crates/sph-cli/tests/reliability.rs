//! Reliability of `sph run`: Ctrl-C stops cleanly, checkpoints resume bit for bit (also after a
//! `kill -9`), and output problems are reported before any step.

mod common;

use common::{ok, sph, text};
use sph_solver::Checkpoint;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_sph"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sph starts")
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
}

/// Waits until `ready` holds (polling), panicking after a minute.
fn wait_for(mut ready: impl FnMut() -> bool, what: &str) {
    let start = Instant::now();
    while !ready() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn wait_exit(child: &mut Child) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("sph did not stop after the signal");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn checkpoint(dir: &Path) -> Checkpoint {
    let bytes = std::fs::read(dir.join("checkpoint.bin")).expect("checkpoint.bin exists");
    Checkpoint::from_bytes(&bytes).expect("checkpoint decodes")
}

fn temporary_files(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".tmp"))
        .collect()
}

fn series(dir: &Path) -> Vec<sph_io::OwnedFrame> {
    sph_io::read_series(dir.join("series.pvd")).expect("series.pvd and all its frames load")
}

fn assert_same_state(a: &Checkpoint, b: &Checkpoint, what: &str) {
    assert_eq!(a.steps, b.steps, "{what}: steps");
    assert_eq!(a.time.to_bits(), b.time.to_bits(), "{what}: time");
    // Bit for bit: compare the raw bits, so that even a NaN would have to match.
    let bits3 = |v: &[glam::Vec3]| -> Vec<[u32; 3]> {
        v.iter().map(|x| x.to_array().map(f32::to_bits)).collect()
    };
    let bits = |v: &[f32]| -> Vec<u32> { v.iter().map(|x| x.to_bits()).collect() };
    let (p, q) = (&a.particles, &b.particles);
    assert_eq!(p.ids, q.ids, "{what}: storage order");
    assert!(
        bits3(&p.positions) == bits3(&q.positions),
        "{what}: positions differ"
    );
    assert!(
        bits3(&p.velocities) == bits3(&q.velocities),
        "{what}: velocities differ"
    );
    assert!(
        bits(&p.densities) == bits(&q.densities),
        "{what}: densities differ"
    );
    assert!(
        bits(&p.pressures) == bits(&q.pressures),
        "{what}: pressures differ"
    );
    assert!(
        bits3(&p.accelerations) == bits3(&q.accelerations),
        "{what}: accelerations differ"
    );
    let state =
        |c: &Checkpoint| -> Vec<Vec<u32>> { c.method_state.iter().map(|s| bits(s)).collect() };
    assert!(state(a) == state(b), "{what}: method state differs");
}

fn assert_same_frames(a: &[sph_io::OwnedFrame], b: &[sph_io::OwnedFrame], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: frame count");
    for (k, (fa, fb)) in a.iter().zip(b).enumerate() {
        assert_eq!(
            fa.time.to_bits(),
            fb.time.to_bits(),
            "{what}: frame {k} time"
        );
        assert!(
            fa.positions == fb.positions
                && fa.velocities == fb.velocities
                && fa.densities == fb.densities
                && fa.pressures == fb.pressures,
            "{what}: frame {k} differs"
        );
    }
}

#[test]
fn ctrl_c_stops_after_the_step_writes_the_last_frame_and_the_summary_and_exits_130() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let summary = tmp.path().join("summary.json");
    let mut child = spawn(&[
        "run",
        "dam_break",
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "1000",
        "--every",
        "7",
        "--threads",
        "2",
        "--quiet",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    // Let it write a few frames (about 2 s), then interrupt it.
    let pvd = out.join("series.pvd");
    wait_for(
        || sph_io::read_pvd(&pvd).is_ok_and(|s| s.len() >= 3),
        "three frames",
    );
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "INT");
    let status = wait_exit(&mut child);
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert_eq!(status.code(), Some(130), "stderr: {stderr}");
    assert!(stderr.contains("interrupted after step"), "{stderr}");
    assert!(stderr.contains("sph resume"), "{stderr}");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(json["status"], "interrupted");
    let steps = json["steps"].as_u64().unwrap();
    assert!(steps >= 14, "{steps} steps");
    let frames = series(&out);
    assert_eq!(
        json["frames_written"].as_u64().unwrap() as usize,
        frames.len()
    );
    // The last frame is the state after the last step, even off the --every cadence.
    let last = frames.last().unwrap();
    assert!((last.time - json["simulated_time_s"].as_f64().unwrap()).abs() < 1e-9);
    assert!(
        (last.time - steps as f64 * 0.00025).abs() < 1e-9,
        "{}",
        last.time
    );
    assert!(frames.iter().all(|f| f.positions.len() == 8000));
    assert!(
        temporary_files(&out).is_empty(),
        "{:?}",
        temporary_files(&out)
    );
    // The checkpoint written on the interrupt is at the last step and resumes.
    assert_eq!(checkpoint(&out).steps, steps);
    let target = (steps + 5).to_string();
    let o = sph(&[
        "resume",
        out.to_str().unwrap(),
        "--steps",
        &target,
        "--quiet",
    ]);
    ok(&o);
    let resumed = series(&out);
    assert!(resumed.len() > frames.len());
    assert_same_frames(
        &resumed[..frames.len()],
        &frames,
        "frames before the interrupt",
    );
    assert!(resumed.windows(2).all(|w| w[0].time < w[1].time));
    let end = resumed.last().unwrap().time;
    assert!((end - (steps + 5) as f64 * 0.00025).abs() < 1e-9, "{end}");
    // Without --checkpoint-every, only interrupts write checkpoints: the old one stays.
    assert_eq!(checkpoint(&out).steps, steps);
}

/// A small dam break (1000 particles) with the given integrator.
fn small_scene(dir: &Path, integrator: &str) -> PathBuf {
    let source = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/dam_break.ron"),
    )
    .unwrap()
    .replace(
        "integrator: SymplecticEuler",
        &format!("integrator: {integrator}"),
    );
    let path = dir.join(format!("dam_break_{integrator}.ron"));
    std::fs::write(&path, source).unwrap();
    path
}

#[test]
fn a_stopped_and_resumed_run_ends_bit_identical_to_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().unwrap();
    let leap_frog = small_scene(tmp.path(), "LeapFrog");
    let cases: [(&str, &[&str]); 3] = [
        ("wcsph leap-frog", &[leap_frog.to_str().unwrap()]),
        ("dfsph", &["dam_break", "--method", "dfsph"]),
        ("pcisph", &["dam_break", "--method", "pcisph"]),
    ];
    for (what, scene) in cases {
        let a = tmp.path().join(format!("{what}-a"));
        let b = tmp.path().join(format!("{what}-b"));
        let common = [
            "--spacing",
            "0.1",
            "--every",
            "10",
            "--threads",
            "2",
            "--quiet",
        ];
        let run = |out: &Path, extra: &[&str]| {
            let mut args = vec!["run"];
            args.extend_from_slice(scene);
            args.extend_from_slice(&common);
            args.extend_from_slice(&["--out", out.to_str().unwrap()]);
            args.extend_from_slice(extra);
            sph(&args)
        };
        // A: 60 steps at once. B: 30 steps (checkpoints at 7, 14, 21, 28 and 30; the particles
        // are reordered every 25 steps), then resumed to 60.
        ok(&run(&a, &["--steps", "60", "--checkpoint-every", "60"]));
        ok(&run(&b, &["--steps", "30", "--checkpoint-every", "7"]));
        assert_eq!(checkpoint(&b).steps, 30);
        ok(&sph(&[
            "resume",
            b.to_str().unwrap(),
            "--steps",
            "60",
            "--quiet",
        ]));
        assert_same_state(&checkpoint(&a), &checkpoint(&b), what);
        assert_same_frames(&series(&a), &series(&b), what);
        assert_eq!(series(&a).len(), 7, "{what}: frames at 0, 10, …, 60");
    }
}

#[test]
fn a_killed_run_resumes_from_its_last_checkpoint_bit_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let b = tmp.path().join("killed");
    let mut child = spawn(&[
        "run",
        "dam_break",
        "--spacing",
        "0.1",
        "--duration",
        "1000",
        "--every",
        "4",
        "--checkpoint-every",
        "10",
        "--threads",
        "2",
        "--quiet",
        "--out",
        b.to_str().unwrap(),
    ]);
    let path = b.join("checkpoint.bin");
    wait_for(
        || {
            std::fs::read(&path)
                .ok()
                .and_then(|bytes| Checkpoint::from_bytes(&bytes).ok())
                .is_some_and(|c| c.steps >= 30)
        },
        "a checkpoint at step 30",
    );
    signal(&child, "KILL");
    wait_exit(&mut child);
    let at = checkpoint(&b).steps;
    assert_eq!(at % 10, 0);
    // The series may list frames after the checkpoint: resuming drops and rewrites them.
    let target = (at + 15).to_string();
    ok(&sph(&[
        "resume",
        b.to_str().unwrap(),
        "--steps",
        &target,
        "--quiet",
    ]));

    let a = tmp.path().join("straight");
    ok(&sph(&[
        "run",
        "dam_break",
        "--spacing",
        "0.1",
        "--steps",
        &target,
        "--every",
        "4",
        "--checkpoint-every",
        &target,
        "--threads",
        "2",
        "--quiet",
        "--out",
        a.to_str().unwrap(),
    ]));
    assert_same_state(&checkpoint(&a), &checkpoint(&b), "killed and resumed");
    assert_same_frames(&series(&a), &series(&b), "killed and resumed");
}

#[test]
fn an_unwritable_output_directory_is_refused_before_any_step() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let out = file.join("out");
    let start = Instant::now();
    let o = sph(&[
        "run",
        "dam_break",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let stderr = text(&o.stderr);
    assert!(stderr.contains("cannot write the output to"), "{stderr}");
    assert!(stderr.contains(out.to_str().unwrap()), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // The whole 2 s dam break would take minutes: it stopped before stepping.
    assert!(start.elapsed() < Duration::from_secs(20));
}

#[test]
fn resuming_without_a_valid_checkpoint_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let o = sph(&["resume", tmp.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("cannot read the checkpoint"),
        "{}",
        text(&o.stderr)
    );

    std::fs::write(tmp.path().join("checkpoint.bin"), b"SPHCKPT\ntruncated").unwrap();
    let o = sph(&["resume", tmp.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("cannot resume from"),
        "{}",
        text(&o.stderr)
    );
    assert!(!text(&o.stderr).contains("panicked"));

    // A checkpoint whose bytes were damaged is refused by its checksum.
    let out = tmp.path().join("run");
    ok(&sph(&[
        "run",
        "paper/case1_block",
        "--steps",
        "3",
        "--checkpoint-every",
        "3",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]));
    let path = out.join("checkpoint.bin");
    let mut bytes = std::fs::read(&path).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0xff;
    std::fs::write(&path, bytes).unwrap();
    let o = sph(&["resume", out.to_str().unwrap(), "--steps", "6"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("checksum"), "{}", text(&o.stderr));
}

/// The output directory vanishing mid-run (a disk unmounted, a user's `rm -rf`): the next frame
/// fails to write, the run stops with exit 1 and an error naming the file, and it does not
/// crash or hang. (A full disk takes the same path: the write of the temporary file fails.)
#[test]
fn a_vanished_output_directory_stops_the_run_with_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("series");
    let mut child = spawn(&[
        "run",
        "dam_break",
        "--duration",
        "60",
        "--every",
        "20",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    wait_for(|| out.join("frame_000002.vtu").exists(), "the first frames");
    std::fs::remove_dir_all(&out).unwrap();
    let status = wait_exit(&mut child);
    let mut stderr = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    assert_eq!(status.code(), Some(1), "stderr: {stderr}");
    assert!(
        stderr.contains("series"),
        "the error names the output path: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn ctrl_c_stops_every_rank_at_the_same_step_with_a_valid_series() {
    // `--ranks 3`: the ranks agree on the interrupt every step (an all-gather), so all stop
    // after the same step; rank 0 writes that step's frame, the gathered checkpoint and the
    // summary, and the run resumes from it.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let summary = tmp.path().join("summary.json");
    let mut child = spawn(&[
        "run",
        "dam_break",
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "1000",
        "--every",
        "7",
        "--ranks",
        "3",
        "--threads",
        "2",
        "--quiet",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    let pvd = out.join("series.pvd");
    wait_for(
        || sph_io::read_pvd(&pvd).is_ok_and(|s| s.len() >= 3),
        "three frames",
    );
    signal(&child, "INT");
    let status = wait_exit(&mut child);
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert_eq!(status.code(), Some(130), "stderr: {stderr}");
    assert!(stderr.contains("interrupted after step"), "{stderr}");
    assert!(stderr.contains("sph resume"), "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(json["status"], "interrupted");
    assert_eq!(json["ranks"], 3);
    let steps = json["steps"].as_u64().unwrap();
    let frames = series(&out);
    let last = frames.last().unwrap();
    assert!(
        (last.time - steps as f64 * 0.00025).abs() < 1e-9,
        "{}",
        last.time
    );
    assert!(frames.iter().all(|f| f.positions.len() == 8000));
    assert!(temporary_files(&out).is_empty());
    assert_eq!(checkpoint(&out).steps, steps);
    let target = (steps + 3).to_string();
    let o = sph(&[
        "resume",
        out.to_str().unwrap(),
        "--steps",
        &target,
        "--ranks",
        "2",
        "--quiet",
    ]);
    ok(&o);
    let last = series(&out).last().unwrap().time;
    assert!((last - (steps + 3) as f64 * 0.00025).abs() < 1e-9, "{last}");
}
