//! `sph run --ranks N`: the fluid split over in-process ranks (issue 16) writes, byte for byte,
//! the frames and the physics of one process, for every method; the summary says how many
//! ranks ran and what the decomposition cost; probes, checkpoints, previews and surfaces
//! come out the same.

mod common;

use common::{files, frame_rows, sph, text};
use std::path::Path;

fn run(dir: &Path, name: &str, extra: &[&str]) -> serde_json::Value {
    let out = dir.join(name);
    let summary = dir.join(format!("{name}.json"));
    let mut args = vec![
        "run",
        "dam_break",
        "--spacing",
        "0.1",
        "--steps",
        "40",
        "--every",
        "10",
        "--out",
        out.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = sph(&args);
    assert!(o.status.success(), "{name}: {}", text(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap()
}

#[test]
fn ranks_write_the_frames_of_one_process_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    for method in ["wcsph", "pcisph", "dfsph", "pbf"] {
        let one = run(dir.path(), &format!("{method}_1"), &["--method", method]);
        let reference = files(&dir.path().join(format!("{method}_1")));
        assert_eq!(reference.len(), 6, "{method}: 5 frames and the series");
        assert_eq!(one["ranks"], 1);
        assert_eq!(one["halo_fraction"], 0.0);
        for ranks in ["2", "3"] {
            let name = format!("{method}_{ranks}");
            let split = run(dir.path(), &name, &["--method", method, "--ranks", ranks]);
            assert!(
                files(&dir.path().join(&name)) == reference,
                "{method} on {ranks} ranks wrote other files than one process"
            );
            for key in [
                "particles",
                "steps",
                "simulated_time_s",
                "density_error_mean",
                "density_error_max",
                "mean_neighbors",
                "solver_iterations_mean",
                "max_speed",
                "frames_written",
            ] {
                assert_eq!(split[key], one[key], "{method}, {ranks} ranks: {key}");
            }
            assert_eq!(split["ranks"].to_string(), ranks);
            let halo = split["halo_fraction"].as_f64().unwrap();
            assert!(halo > 0.0 && halo < 1.5, "{method}: halo fraction {halo}");
            assert!(split["communication_s"].as_f64().unwrap() >= 0.0);
            assert!(split["bytes_sent_per_step_per_rank"].as_f64().unwrap() > 0.0);
        }
    }
}

#[test]
fn zero_ranks_are_refused_and_previews_and_surfaces_work_on_ranks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = sph(&[
        "run",
        "dam_break",
        "--steps",
        "2",
        "--ranks",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("--ranks must be at least 1"),
        "{}",
        text(&o.stderr)
    );
    // `--preview` and `--mesh` read the gathered state: the same picture as one process
    // draws, and a surface per frame.
    let mut outputs = Vec::new();
    for ranks in ["1", "2"] {
        let out = dir.path().join(format!("preview_{ranks}"));
        let o = sph(&[
            "run",
            "dam_break",
            "--spacing",
            "0.1",
            "--steps",
            "10",
            "--every",
            "10",
            "--ranks",
            ranks,
            "--preview",
            "--mesh",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{ranks} ranks: {}", text(&o.stderr));
        let surfaces: Vec<String> = files(&out.join("surface"))
            .into_iter()
            .map(|(name, _)| name)
            .collect();
        outputs.push((std::fs::read(out.join("preview.png")).unwrap(), surfaces));
    }
    // The surfaces are not compared byte for byte: splashsurf's parallel reconstruction orders
    // its triangles differently from run to run even in one process.
    assert!(
        outputs[0].0 == outputs[1].0,
        "preview.png on 2 ranks against 1"
    );
    assert_eq!(outputs[0].1, outputs[1].1, "the surface files");
    assert_eq!(
        outputs[1].1.len(),
        3,
        "two surfaces and their series: {:?}",
        outputs[1].1
    );
}

#[test]
fn ranks_write_the_probes_of_one_process_byte_for_byte() {
    // The resting tank's pressure, height and force probes (the force on the floor reads the
    // extrapolated walls' filtered pressure too, which travels with the particles).
    let dir = tempfile::tempdir().unwrap();
    let mut series = Vec::new();
    for ranks in ["1", "3"] {
        let out = dir.path().join(ranks);
        let o = sph(&[
            "run",
            "validation/hydrostatic_tank",
            "--steps",
            "250",
            "--format",
            "none",
            "--ranks",
            ranks,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{ranks} ranks: {}", text(&o.stderr));
        series.push(std::fs::read_to_string(out.join("probes.csv")).unwrap());
    }
    assert!(series[0].lines().count() > 3, "{}", series[0]);
    assert_eq!(series[0], series[1], "probes.csv on 3 ranks against 1");
}

#[test]
fn checkpoints_gather_to_rank_0_and_resume_on_any_number_of_ranks_bit_for_bit() {
    // An uninterrupted one-process run of 60 steps, against runs stopped at step 30 with a
    // checkpoint and resumed: written on 3 ranks and resumed on 2, written in one process and
    // resumed on 3, written on 2 and resumed in one process. Every frame and the series must
    // be the same bytes.
    let dir = tempfile::tempdir().unwrap();
    let base = |out: &Path, steps: &str| {
        vec![
            "run".to_owned(),
            "dam_break".into(),
            "--spacing".into(),
            "0.1".into(),
            "--method".into(),
            "dfsph".into(),
            "--steps".into(),
            steps.into(),
            "--every".into(),
            "10".into(),
            "--checkpoint-every".into(),
            "30".into(),
            "--quiet".into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]
    };
    let whole = dir.path().join("whole");
    let args = base(&whole, "60");
    let o = sph(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let reference: Vec<_> = files(&whole)
        .into_iter()
        .filter(|(name, _)| name != "checkpoint.bin")
        .collect();
    for (written_on, resumed_on) in [("3", "2"), ("1", "3"), ("2", "1")] {
        let out = dir.path().join(format!("{written_on}_{resumed_on}"));
        let mut args = base(&out, "30");
        args.extend(["--ranks".into(), written_on.into()]);
        let o = sph(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", text(&o.stderr));
        let o = sph(&[
            "resume",
            out.to_str().unwrap(),
            "--steps",
            "60",
            "--ranks",
            resumed_on,
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let resumed: Vec<_> = files(&out)
            .into_iter()
            .filter(|(name, _)| name != "checkpoint.bin")
            .collect();
        assert!(
            resumed == reference,
            "written on {written_on} ranks, resumed on {resumed_on}: other files"
        );
    }
}

#[test]
fn pieces_hold_every_particle_of_one_process_once_and_resume_on_other_rank_counts() {
    let dir = tempfile::tempdir().unwrap();
    let one = run(dir.path(), "one", &["--method", "pcisph"]);
    let reference = frame_rows(&dir.path().join("one"));
    assert_eq!(reference.len(), 5);
    for ranks in ["1", "3"] {
        let name = format!("pieces_{ranks}");
        let split = run(
            dir.path(),
            &name,
            &["--method", "pcisph", "--ranks", ranks, "--pieces"],
        );
        let out = dir.path().join(&name);
        assert_eq!(split["frames_written"], one["frames_written"]);
        assert!(
            frame_rows(&out) == reference,
            "{ranks} ranks: other particles"
        );
        let pvtu = std::fs::read_to_string(out.join("frame_000004.pvtu")).unwrap();
        assert_eq!(pvtu.matches("<Piece ").count().to_string(), ranks);
        for r in 0..ranks.parse().unwrap() {
            assert!(out.join(sph_io::piece_name(4, r)).is_file(), "piece {r}");
        }
        // Each piece holds its rank's particles only: no piece is the whole fluid.
        if ranks == "3" {
            let piece = sph_io::read_vtu(out.join(sph_io::piece_name(4, 1))).unwrap();
            assert!(piece.len() < reference[4].1.len() / 2, "{}", piece.len());
        }
    }

    // Stopped at step 20 on 2 ranks with a checkpoint, resumed on 3: the same frames.
    let out = dir.path().join("resumed");
    let stopped = [
        "run",
        "dam_break",
        "--spacing",
        "0.1",
        "--method",
        "pcisph",
        "--steps",
        "20",
        "--every",
        "10",
        "--checkpoint-every",
        "20",
        "--ranks",
        "2",
        "--pieces",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = sph(&stopped);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = sph(&[
        "resume",
        out.to_str().unwrap(),
        "--steps",
        "40",
        "--ranks",
        "3",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        frame_rows(&out) == reference,
        "resumed in pieces: other particles"
    );
    let pvtu = std::fs::read_to_string(out.join("frame_000004.pvtu")).unwrap();
    assert_eq!(pvtu.matches("<Piece ").count(), 3, "resumed on 3 ranks");

    for (flags, says) in [
        (&["--format", "csv"][..], "--pieces writes VTK pieces"),
        (&["--mesh"][..], "does not combine with --pieces"),
    ] {
        let mut args = vec![
            "run",
            "dam_break",
            "--steps",
            "2",
            "--pieces",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(flags);
        let o = sph(&args);
        assert_eq!(o.status.code(), Some(1), "{flags:?}");
        assert!(text(&o.stderr).contains(says), "{}", text(&o.stderr));
    }
}
