//! Round-trip and failure-mode tests for the frame writers and readers.

use std::fs;
use std::path::Path;

use glam::Vec3;
use sph_io::{
    CSV_HEADER, Format, Frame, IoError, OwnedFrame, SeriesWriter, read_csv, read_pvd, read_series,
    read_vtu,
};

/// SplitMix64: a tiny deterministic generator, enough for test data.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Any finite f32, drawn either from raw bit patterns (all exponents, subnormals, -0.0) or
    /// from a "physical" range, so both exotic and ordinary values are exercised.
    fn f32(&mut self) -> f32 {
        loop {
            let r = self.next_u64();
            let v = if r & 1 == 0 {
                f32::from_bits((r >> 32) as u32)
            } else {
                ((r >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
            };
            if v.is_finite() {
                return v;
            }
        }
    }

    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.f32(), self.f32(), self.f32())
    }
}

fn random_frame(n: usize, seed: u64, time: f64) -> OwnedFrame {
    let mut rng = Rng(seed);
    let mut f = OwnedFrame {
        time,
        positions: (0..n).map(|_| rng.vec3()).collect(),
        velocities: (0..n).map(|_| rng.vec3()).collect(),
        densities: (0..n).map(|_| rng.f32()).collect(),
        pressures: (0..n).map(|_| rng.f32()).collect(),
    };
    // Make sure the awkward values are present whatever the seed.
    if n >= 6 {
        let specials = [
            -0.0,
            f32::MIN_POSITIVE,
            f32::from_bits(1), // smallest subnormal
            f32::MAX,
            f32::MIN,
            1.0 / 3.0,
        ];
        for (i, s) in specials.into_iter().enumerate() {
            f.positions[i].x = s;
            f.velocities[i].z = s;
            f.densities[i] = s;
            f.pressures[i] = s;
        }
    }
    f
}

fn bits3(v: &[Vec3]) -> Vec<[u32; 3]> {
    v.iter()
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn assert_bit_exact(expected: &OwnedFrame, got: &OwnedFrame) {
    assert_eq!(bits3(&expected.positions), bits3(&got.positions));
    assert_eq!(bits3(&expected.velocities), bits3(&got.velocities));
    assert_eq!(bits(&expected.densities), bits(&got.densities));
    assert_eq!(bits(&expected.pressures), bits(&got.pressures));
}

fn tmp_files(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".tmp"))
        .collect()
}

#[test]
fn vtk_round_trip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let frame = random_frame(317, 42, 0.125);
    let mut w = SeriesWriter::create(dir.path(), Format::Vtk).unwrap();
    let path = w.write_frame(&frame.as_frame()).unwrap();
    assert_eq!(path, dir.path().join("frame_000000.vtu"));
    let back = read_vtu(&path).unwrap();
    assert_eq!(back.len(), 317);
    assert!(back.time.is_nan(), "time is not stored in the .vtu");
    assert_bit_exact(&frame, &back);
}

#[test]
fn csv_round_trip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let frame = random_frame(293, 7, 1.5);
    let mut w = SeriesWriter::create(dir.path(), Format::Csv).unwrap();
    assert_eq!(w.pvd_path(), None);
    let path = w.write_frame(&frame.as_frame()).unwrap();
    assert_eq!(path, dir.path().join("frame_000000.csv"));

    let text = fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().next(), Some(CSV_HEADER));
    assert_eq!(CSV_HEADER, "x,y,z,vx,vy,vz,density,pressure");
    assert_eq!(text.lines().count(), 1 + 293);

    let back = read_csv(&path).unwrap();
    assert_bit_exact(&frame, &back);
    assert!(!dir.path().join("series.pvd").exists());
}

#[test]
fn pvd_lists_every_frame_after_each_write() {
    let dir = tempfile::tempdir().unwrap();
    let mut w = SeriesWriter::create(dir.path().join("nested/out"), Format::Vtk).unwrap();
    let pvd = w.pvd_path().unwrap();
    assert!(!pvd.exists(), "no collection before the first frame");

    // Times that need full precision to survive a text round trip.
    let times = [0.0, 0.1, 1.0 / 3.0, 1e-9, 12345.678901234567, 2.0e10];
    let frames: Vec<OwnedFrame> = times
        .iter()
        .enumerate()
        .map(|(i, &t)| random_frame(50 + i * 10, 100 + i as u64, t))
        .collect();

    for (k, frame) in frames.iter().enumerate() {
        let path = w.write_frame(&frame.as_frame()).unwrap();
        assert_eq!(w.frames_written(), k + 1);
        assert_eq!(
            path.file_name().unwrap().to_str().unwrap(),
            format!("frame_{k:06}.vtu")
        );

        let listed = read_pvd(&pvd).unwrap();
        assert_eq!(listed.len(), k + 1);
        for (j, (time, file)) in listed.iter().enumerate() {
            assert_eq!(time.to_bits(), times[j].to_bits(), "time of frame {j}");
            let back = read_vtu(file).unwrap();
            assert_bit_exact(&frames[j], &back);
        }
        assert!(tmp_files(w.dir()).is_empty());
    }

    let series = read_series(&pvd).unwrap();
    assert_eq!(series.len(), frames.len());
    for (a, b) in frames.iter().zip(&series) {
        assert_eq!(a.time, b.time);
        assert_bit_exact(a, b);
    }

    // The collection has the documented shape.
    let text = fs::read_to_string(&pvd).unwrap();
    assert!(text.starts_with("<?xml version=\"1.0\"?>"));
    assert!(
        text.contains("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">")
    );
    assert!(
        text.contains(
            "<DataSet timestep=\"0.1\" group=\"\" part=\"0\" file=\"frame_000001.vtu\"/>"
        )
    );
}

#[test]
fn zero_particle_frames_work() {
    for format in [Format::Vtk, Format::Csv] {
        let dir = tempfile::tempdir().unwrap();
        let mut w = SeriesWriter::create(dir.path(), format).unwrap();
        let empty = OwnedFrame::default();
        let path = w.write_frame(&empty.as_frame()).unwrap();
        let back = match format {
            Format::Vtk => read_vtu(&path).unwrap(),
            Format::Csv => read_csv(&path).unwrap(),
        };
        assert!(back.is_empty(), "{format}");
        assert!(back.velocities.is_empty() && back.densities.is_empty());
        assert!(back.pressures.is_empty());
        if let Some(pvd) = w.pvd_path() {
            assert_eq!(read_pvd(pvd).unwrap().len(), 1);
        }
    }
}

#[test]
fn length_mismatch_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    for format in [Format::Vtk, Format::Csv] {
        let mut w = SeriesWriter::create(dir.path().join(format.to_string()), format).unwrap();
        let positions = vec![Vec3::ZERO; 4];
        let velocities = vec![Vec3::ZERO; 4];
        let densities = vec![1.0; 3];
        let pressures = vec![0.0; 4];
        let frame = Frame {
            time: 0.0,
            positions: &positions,
            velocities: &velocities,
            densities: &densities,
            pressures: &pressures,
        };
        let err = w.write_frame(&frame).unwrap_err();
        match &err {
            IoError::LengthMismatch {
                field,
                expected,
                got,
            } => {
                assert_eq!(*field, "densities");
                assert_eq!((*expected, *got), (4, 3));
            }
            other => panic!("unexpected error {other:?}"),
        }
        assert!(err.to_string().contains("densities"));
        assert_eq!(w.frames_written(), 0);
        assert_eq!(fs::read_dir(w.dir()).unwrap().count(), 0, "nothing written");
    }
}

#[test]
fn parent_is_a_regular_file_gives_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("not_a_dir");
    fs::write(&file, b"x").unwrap();
    let target = file.join("out");
    let err = SeriesWriter::create(&target, Format::Vtk).unwrap_err();
    assert!(matches!(err, IoError::CreateDir { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains(&target.display().to_string()), "{msg}");

    // The directory path itself being a regular file is also an error, not a panic.
    let err = SeriesWriter::create(&file, Format::Csv).unwrap_err();
    assert!(err.to_string().contains("not_a_dir"), "{err}");
}

#[test]
fn no_tmp_files_remain_and_rewrites_replace_files() {
    let dir = tempfile::tempdir().unwrap();
    for format in [Format::Vtk, Format::Csv] {
        // Two writers in a row on the same directory: the second overwrites the first's files.
        for seed in [1, 2] {
            let mut w = SeriesWriter::create(dir.path(), format).unwrap();
            for i in 0..3 {
                let f = random_frame(20, seed * 10 + i, i as f64);
                let path = w.write_frame(&f.as_frame()).unwrap();
                let back = match format {
                    Format::Vtk => read_vtu(&path).unwrap(),
                    Format::Csv => read_csv(&path).unwrap(),
                };
                assert_bit_exact(&f, &back);
            }
        }
    }
    assert!(tmp_files(dir.path()).is_empty());
    let mut names: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "frame_000000.csv",
            "frame_000000.vtu",
            "frame_000001.csv",
            "frame_000001.vtu",
            "frame_000002.csv",
            "frame_000002.vtu",
            "series.pvd",
        ]
    );
}

#[test]
fn non_finite_time_is_rejected_for_vtk() {
    let dir = tempfile::tempdir().unwrap();
    let mut w = SeriesWriter::create(dir.path(), Format::Vtk).unwrap();
    let mut f = random_frame(3, 1, f64::NAN);
    assert!(matches!(
        w.write_frame(&f.as_frame()),
        Err(IoError::NonFiniteTime { .. })
    ));
    f.time = 0.5;
    w.write_frame(&f.as_frame()).unwrap();
    assert_eq!(w.frames_written(), 1);
}

#[test]
fn format_parses_and_displays() {
    assert_eq!("vtk".parse::<Format>().unwrap(), Format::Vtk);
    assert_eq!("csv".parse::<Format>().unwrap(), Format::Csv);
    assert_eq!("VTK".parse::<Format>().unwrap(), Format::Vtk);
    assert!("vtp".parse::<Format>().is_err());
    assert_eq!(Format::Vtk.to_string(), "vtk");
    assert_eq!(Format::Csv.to_string(), "csv");
    for f in [Format::Vtk, Format::Csv] {
        assert_eq!(f.to_string().parse::<Format>().unwrap(), f);
    }
}

#[test]
fn readers_report_bad_files_as_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.vtu");
    assert!(matches!(read_vtu(&missing), Err(IoError::Read { .. })));
    assert!(matches!(read_csv(&missing), Err(IoError::Read { .. })));
    assert!(matches!(read_pvd(&missing), Err(IoError::Read { .. })));

    let garbage = dir.path().join("garbage.vtu");
    fs::write(&garbage, "this is not xml <<<").unwrap();
    let err = read_vtu(&garbage).unwrap_err();
    assert!(matches!(err, IoError::Parse { .. }), "{err:?}");
    assert!(err.to_string().contains("garbage.vtu"));

    // A truncated copy of a real frame.
    let mut w = SeriesWriter::create(dir.path().join("s"), Format::Vtk).unwrap();
    let path = w.write_frame(&random_frame(30, 3, 0.0).as_frame()).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    let truncated = dir.path().join("truncated.vtu");
    fs::write(&truncated, &text[..text.len() / 2]).unwrap();
    assert!(matches!(read_vtu(&truncated), Err(IoError::Parse { .. })));

    // Base64 payload shorter than its size header: vtkio 0.7.0-rc2 panics on this (slice index
    // out of range); the reader must turn that into an error.
    let start = text
        .find("NumberOfComponents=\"3\" format=\"binary\"")
        .unwrap();
    let open = start + text[start..].find('>').unwrap() + 1;
    let close = open + text[open..].find('<').unwrap();
    let short = dir.path().join("short.vtu");
    fs::write(&short, format!("{}AAAA{}", &text[..open], &text[close..])).unwrap();
    let err = read_vtu(&short).unwrap_err();
    assert!(matches!(err, IoError::Parse { .. }), "{err:?}");

    let bad_csv = dir.path().join("bad.csv");
    fs::write(
        &bad_csv,
        format!("{CSV_HEADER}\n1,2,3,4,5,6,7,8\n1,2,x,4,5,6,7,8\n"),
    )
    .unwrap();
    let err = read_csv(&bad_csv).unwrap_err();
    assert!(err.to_string().contains("line 3"), "{err}");
    fs::write(&bad_csv, "a,b\n").unwrap();
    assert!(matches!(read_csv(&bad_csv), Err(IoError::Parse { .. })));
    fs::write(&bad_csv, format!("{CSV_HEADER}\n1,2,3\n")).unwrap();
    assert!(matches!(read_csv(&bad_csv), Err(IoError::Parse { .. })));

    let bad_pvd = dir.path().join("bad.pvd");
    fs::write(
        &bad_pvd,
        "<VTKFile><Collection><DataSet file=\"a.vtu\"/></Collection></VTKFile>",
    )
    .unwrap();
    let err = read_pvd(&bad_pvd).unwrap_err();
    assert!(err.to_string().contains("timestep"), "{err}");
}

#[test]
fn pvd_paths_resolve_relative_to_the_collection() {
    let dir = tempfile::tempdir().unwrap();
    let pvd = dir.path().join("c.pvd");
    fs::write(
        &pvd,
        "<?xml version=\"1.0\"?>\n<VTKFile type='Collection'>\n<Collection>\n\
         <DataSet timestep='2.5' part='0' file='sub/a&amp;b.vtu' />\n\
         <DataSet part=\"0\" file=\"/abs/x.vtu\" timestep=\"3\"></DataSet>\n\
         </Collection></VTKFile>",
    )
    .unwrap();
    let listed = read_pvd(&pvd).unwrap();
    assert_eq!(
        listed,
        vec![
            (2.5, dir.path().join("sub/a&b.vtu")),
            (3.0, Path::new("/abs/x.vtu").to_path_buf()),
        ]
    );
}
