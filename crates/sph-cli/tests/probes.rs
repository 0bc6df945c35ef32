//! `probes.csv`: written by `sph run` beside the frames (and with `--format none`), one row per
//! sampling interval, and continued by `sph resume` exactly as an uninterrupted run writes it.

mod common;

use common::{ok, sph, text};
use std::path::Path;

fn probes(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("probes.csv")).expect("probes.csv exists")
}

#[test]
fn a_run_without_frames_writes_its_probes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("tank");
    let summary = tmp.path().join("summary.json");
    // 500 steps of 0.2 ms: samples after the first step, then every 10 ms at t = 0.01, …, 0.1.
    ok(&sph(&[
        "run",
        "hydrostatic_tank",
        "--steps",
        "500",
        "--format",
        "none",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]));
    let csv = probes(&out);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "t_s,p_mid_Pa,p_floor_Pa,surface_m,v_mid_x_m_s,v_mid_y_m_s,v_mid_z_m_s,floor_x_N,floor_y_N,floor_z_N"
    );
    assert_eq!(lines.len(), 1 + 11, "{csv}");
    let times: Vec<f64> = lines[1..]
        .iter()
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times[0], 0.0002);
    for (k, t) in times.iter().enumerate().skip(1) {
        assert!((t - 0.01 * k as f64).abs() < 1e-9, "sample {k} at {t}");
    }
    // After one step the column is at rest (a WCSPH tank settles before t = 0 by default):
    // pressure at mid-depth, the surface near the 0.6 m of water the lattice starts as. Settled
    // with Akinci's wall term the bottom layer sits a tenth of a spacing above the floor, where
    // the wall's density overlaps it, so the gauge reads 0.575 m: 0.6 spacings lower, the
    // boundary's resolution error (docs/validation.md, "An equilibrium start").
    let first: Vec<f64> = lines[1].split(',').map(|v| v.parse().unwrap()).collect();
    assert!(first[1] > 1000.0 && first[1] < 5000.0, "{}", lines[1]);
    assert!((first[3] - 0.6).abs() < 0.04, "{}", lines[1]);
    assert!(
        std::fs::read_dir(&out).unwrap().count() == 1,
        "no frames besides probes.csv"
    );
    let json = std::fs::read_to_string(summary).unwrap();
    assert!(json.contains("\"probe_samples\": 11"), "{json}");
    // The tank's default settling: 1 s at 0.2 ms before t = 0, outside `steps`.
    assert!(json.contains("\"settling_steps\": 5000"), "{json}");
    assert!(json.contains("\"steps\": 500,"), "{json}");
}

#[test]
fn a_resumed_run_continues_the_probes_as_an_uninterrupted_one_writes_them() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "run",
            "hydrostatic_tank",
            "--format",
            "none",
            "--threads",
            "2",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        sph(&args)
    };
    ok(&run(&a, &["--steps", "400"]));
    // B stops at step 230 with its last checkpoint at 175 (t = 0.035 s): the rows it wrote after
    // that (t = 0.04) are dropped on resume and written again.
    ok(&run(&b, &["--steps", "230", "--checkpoint-every", "175"]));
    let stopped = probes(&b);
    assert!(
        stopped.lines().last().unwrap().starts_with("0.04,"),
        "{stopped}"
    );
    let resumed = sph(&["resume", b.to_str().unwrap(), "--steps", "400", "--quiet"]);
    ok(&resumed);
    assert_eq!(probes(&a), probes(&b), "{}", text(&resumed.stderr));
}

#[test]
fn an_adaptive_step_run_ends_at_its_duration_not_at_a_count_of_largest_steps() {
    // SPHERIC Test 2 steps adaptively (`cfl`), at most 5 ms at 0.1 m, but WCSPH's acoustic
    // limit keeps the steps near 1 ms: `--duration 0.05` must simulate 0.05 s, not the 10
    // steps that 0.05 s makes at the largest step (which stopped the 6 s benchmark at 1.06 s).
    let dir = tempfile::tempdir().unwrap();
    let summary = dir.path().join("run.json");
    let o = sph(&[
        "run",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenes/validation/spheric_test2.ron"
        ),
        "--spacing",
        "0.1",
        "--duration",
        "0.05",
        "--format",
        "none",
        "--out",
        dir.path().to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
        "--quiet",
    ]);
    ok(&o);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let t = s["simulated_time_s"].as_f64().unwrap();
    let steps = s["steps"].as_u64().unwrap();
    assert!(
        (0.05 - 1e-9..0.0551).contains(&t),
        "simulated {t} s in {steps} steps"
    );
    assert!(
        steps > 20,
        "{steps} steps: the step is the acoustic limit's"
    );
    let rows = probes(dir.path());
    let last: f64 = rows
        .lines()
        .last()
        .and_then(|l| l.split(',').next())
        .and_then(|t| t.parse().ok())
        .unwrap();
    assert!(last > 0.049, "probes end at {last} s: {}", text(&o.stderr));
}
