//! The `sph` binary end to end: runs write a readable series and a summary with the promised
//! keys; bad input and blow-ups exit non-zero with a clear message and no panic.

mod common;

use common::{sph, text};
use std::path::Path;

#[test]
fn run_writes_a_pvd_series_and_a_json_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("case1");
    let summary = dir.path().join("summary.json");
    let o = sph(&[
        "run",
        "paper/case1_block",
        "--steps",
        "20",
        "--every",
        "5",
        "--threads",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "stderr: {}", text(&o.stderr));
    let frames = sph_io::read_series(out.join("series.pvd")).expect("series loads");
    assert_eq!(frames.len(), 5, "frames at steps 0, 5, 10, 15, 20");
    for (k, frame) in frames.iter().enumerate() {
        assert_eq!(frame.positions.len(), 1000);
        assert!(
            (frame.time - k as f64 * 5.0 * 0.008).abs() < 1e-6,
            "frame {k} at t = {}",
            frame.time
        );
        assert!(frame.densities.iter().all(|d| d.is_finite() && *d > 0.0));
    }
    // The block falls: frame 4 is lower than frame 0.
    let mean_y = |f: &sph_io::OwnedFrame| f.positions.iter().map(|p| p.y).sum::<f32>() / 1000.0;
    assert!(mean_y(&frames[4]) < mean_y(&frames[0]));
    let json = common::summary(&summary);
    for key in [
        "particles",
        "steps",
        "simulated_time_s",
        "wall_time_s",
        "steps_per_s",
        "particle_steps_per_s",
        "density_error_mean",
        "density_error_max",
        "method",
        "threads",
    ] {
        assert!(json.get(key).is_some(), "summary lacks `{key}`: {json}");
    }
    assert_eq!(json["particles"], 1000);
    assert_eq!(json["steps"], 20);
    assert_eq!(json["method"], "wcsph");
    assert_eq!(json["threads"], 2);
    assert_eq!(json["status"], "completed");
    assert!(json["particle_steps_per_s"].as_f64().unwrap() > 0.0);
    // WCSPH solves once per step.
    assert_eq!(json["solver_iterations_mean"], 1.0);
    assert!(text(&o.stdout).contains("particle-steps/s"));
}

#[test]
fn csv_output_and_spacing_override() {
    let dir = tempfile::tempdir().unwrap();
    let o = sph(&[
        "run",
        "dam_break",
        "--format",
        "csv",
        "--spacing",
        "0.1",
        "--steps",
        "4",
        "--every",
        "2",
        "--out",
        dir.path().to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "stderr: {}", text(&o.stderr));
    let frame = sph_io::read_csv(dir.path().join("frame_000002.csv")).unwrap();
    assert_eq!(frame.positions.len(), 1000, "a 1 m cube at 0.1 m spacing");
    assert!(!dir.path().join("frame_000003.csv").exists());
}

#[test]
fn check_and_scenes_describe_what_will_run() {
    let o = sph(&["check", "dam_break"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(s.contains("particles        8000"), "{s}");
    assert!(s.contains("neighbours"));
    assert!(s.contains("CFL"));
    let o = sph(&["scenes"]);
    let s = text(&o.stdout);
    for name in [
        "dam_break",
        "paper/case1_block",
        "paper/case2_front_collision",
        "paper/case3_side_collision",
    ] {
        assert!(s.contains(name), "`sph scenes` lists {name}: {s}");
    }
}

#[test]
fn check_prints_the_step_limits_and_warns_above_them() {
    // Case 1 runs the paper's 8 ms with c = 44.72 m/s and h = 1 m: above the acoustic limit
    // 0.4 (h/2)/c = 4.47 ms (issue 14's "Also": Mach number, acoustic and advective limits).
    let o = sph(&["check", "paper/case1_block"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(s.contains("Mach number      0.243"), "{s}");
    assert!(s.contains("acoustic 0.4(h/2)/c = 4.472e-3 s"), "{s}");
    assert!(s.contains("advective 0.4(h/2)/v = 1.843e-2 s"), "{s}");
    assert!(
        s.contains("warning          the time step 0.008 s is above the acoustic limit 4.472e-3 s"),
        "{s}"
    );
    assert!(s.contains("is not energy-consistent"), "{s}");
    // The default dam break keeps 0.25 ms under its 0.53 ms: no warning.
    let o = sph(&["check", "dam_break"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(s.contains("acoustic 0.4(h/2)/c = 5.345e-4 s"), "{s}");
    assert!(!s.contains("warning"), "{s}");
    // Monaghan's α prints its equivalent shear viscosity α (h/2) c / 10 (3D), h the support.
    let dir = tempfile::tempdir().unwrap();
    let source = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/dam_break.ron"),
    )
    .unwrap();
    let artificial = source.replace(
        "kinematic_viscosity: 0.01,",
        "viscosity_model: Artificial(alpha: 0.1),",
    );
    assert_ne!(artificial, source, "the dam break names its viscosity");
    let scene = dir.path().join("artificial.ron");
    std::fs::write(&scene, artificial).unwrap();
    let o = sph(&["check", scene.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    let line = s
        .lines()
        .find(|l| l.starts_with("viscosity"))
        .unwrap_or_else(|| panic!("a viscosity line: {s}"));
    let printed: f64 = line
        .rsplit("= ")
        .next()
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("a number in {line}"));
    let sound = (2.0e5_f64 * 7.0 / 1000.0).sqrt(); // Tait: c = √(B γ / ρ0)
    let expected = 0.1 * (0.1 / 2.0) * sound / 10.0;
    assert!(line.contains("artificial (Monaghan 1992)"), "{line}");
    assert!(
        (printed - expected).abs() < 1e-3 * expected,
        "{line}: expected {expected:.4e}"
    );
    // Its viscous limit 0.125 (h/2)² / ν uses that equivalent ν: 1.670e-2 s.
    let viscous = 0.125 * 0.05 * 0.05 / expected;
    assert!(
        s.contains(&format!("viscous 0.125(h/2)²/ν = {viscous:.3e} s")),
        "{s}: expected {viscous:.3e}"
    );
    // Without viscosity there is no viscous limit.
    let inviscid = source.replace("kinematic_viscosity: 0.01,", "kinematic_viscosity: 0.0,");
    let scene = dir.path().join("inviscid.ron");
    std::fs::write(&scene, inviscid).unwrap();
    let o = sph(&["check", scene.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(s.contains("viscous 0.125(h/2)²/ν = inf s"), "{s}");
    assert!(!s.contains("warning"), "{s}");
}

#[test]
fn check_says_what_pbf_does_not_use() {
    let dir = tempfile::tempdir().unwrap();
    let source = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/validation/hydrostatic_tank.ron"),
    )
    .unwrap();
    let scene = dir.path().join("pbf_tank.ron");
    let pbf = source.replace("method: Wcsph", "method: Pbf");
    assert_ne!(pbf, source, "the tank names its method");
    std::fs::write(&scene, pbf).unwrap();
    let o = sph(&["check", scene.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(
        s.contains("fixed 4 constraint iterations") && s.contains("`tolerance` is not used"),
        "{s}"
    );
}

#[test]
fn invalid_scene_exits_non_zero_naming_field_and_position() {
    let dir = tempfile::tempdir().unwrap();
    let source = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/dam_break.ron"),
    )
    .unwrap();
    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, source.replace("support: 0.1", "support: -0.1")).unwrap();
    let o = sph(&["run", bad.to_str().unwrap(), "--format", "none"]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(err.contains("kernel.support"), "{err}");
    assert!(
        err.contains("bad.ron:"),
        "names the file and position: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");

    std::fs::write(
        &bad,
        source.replace("restitution: 0.0,", "restitution: 0.0, bounciness: 2,"),
    )
    .unwrap();
    let o = sph(&["check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(err.contains("bounciness"), "{err}");

    let o = sph(&["run", "no/such/scene.ron"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("does not exist"));

    let o = sph(&["run", "dam_break", "--dt=-1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("--dt"));

    let o = sph(&["run", "--bogus-flag"]);
    assert_eq!(o.status.code(), Some(2), "usage errors exit 2");
}

#[test]
fn a_blow_up_exits_3_and_keeps_the_frames_written_before_it() {
    let dir = tempfile::tempdir().unwrap();
    let summary = dir.path().join("s.json");
    // Case 1 at 50 ms: six times the paper's step, far past the acoustic limit 0.4 h / c ≈ 9 ms
    // (measured: a particle passes the speed limit on step 18).
    let o = sph(&[
        "run",
        "paper/case1_block",
        "--dt",
        "0.05",
        "--every",
        "1",
        "--out",
        dir.path().join("series").to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(3), "stderr: {}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(err.contains("blew up at step"), "{err}");
    assert!(!err.contains("panicked"));
    let frames =
        sph_io::read_series(dir.path().join("series/series.pvd")).expect("the series is intact");
    assert!(!frames.is_empty());
    for f in &frames {
        assert!(
            f.positions.iter().all(|p| p.is_finite()),
            "frames before the blow-up are sound"
        );
    }
    let json = common::summary(&summary);
    assert_eq!(json["status"], "blew_up");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path().join("series"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn an_energy_runaway_exits_3_with_the_energy_cause() {
    // Issue 14, item 4: forward Euler on case 1 at 16 ms stays under the speed limit until late
    // but gains energy; the default check (10 % above the start) stops it (measured: step 51,
    // t = 0.816 s, +22 %; tests/stability.rs has the library's side).
    let dir = tempfile::tempdir().unwrap();
    let summary = dir.path().join("s.json");
    let o = sph(&[
        "run",
        "paper/case1_block",
        "--dt",
        "0.016",
        "--format",
        "none",
        "--summary",
        summary.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(3), "stderr: {}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains("blew up at step") && err.contains("energy grew by"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let json = common::summary(&summary);
    assert_eq!(json["status"], "blew_up");
    let error = json["error"].as_str().unwrap_or_default();
    assert!(
        error.contains("energy grew by") && error.contains("over the limit 10.0 %"),
        "{error}"
    );
}

#[test]
fn scenes_with_obstacles_write_their_boundary_particles_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("obstacle");
    let o = sph(&[
        "run",
        "dam_break_obstacle",
        "--spacing",
        "0.1",
        "--steps",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "stderr: {}", text(&o.stderr));
    let boundary = sph_io::read_vtu(out.join("boundary.vtu")).expect("boundary.vtu loads");
    assert!(!boundary.is_empty());
    // Walls (outside the 4 × 3 × 1.5 tank) and the obstacle block's particles (inside it).
    let inside_obstacle = |p: &glam::Vec3| (2.0..2.4).contains(&p.x) && p.y < 0.6;
    assert!(boundary.positions.iter().any(inside_obstacle));
    assert!(boundary.positions.iter().any(|p| p.y < 0.0));
    // The series itself holds only fluid.
    let frames = sph_io::read_series(out.join("series.pvd")).unwrap();
    assert_eq!(frames[0].positions.len(), 1000);
    // A scene without solids writes none.
    let plain = dir.path().join("plain");
    let o = sph(&[
        "run",
        "paper/case1_block",
        "--steps",
        "1",
        "--out",
        plain.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert!(!plain.join("boundary.vtu").exists());
}
