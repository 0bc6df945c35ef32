//! `sph mesh`: the water surface of a resting block is a closed mesh holding the block's volume
//! and bounded like it; a dam-break frame meshes into every format.

mod common;

use common::{ok, sph, text};
use glam::Vec3;
use sph_io::{Format, Frame, SeriesWriter};

/// A series of one frame: a lattice block of `counts` particles at spacing `s` from the origin.
fn block_series(dir: &std::path::Path, counts: [u32; 3], s: f32) -> Vec<Vec3> {
    let mut positions = Vec::new();
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                positions.push((Vec3::new(i as f32, j as f32, k as f32) + 0.5) * s);
            }
        }
    }
    let n = positions.len();
    let mut writer = SeriesWriter::create(dir, Format::Vtk).unwrap();
    writer
        .write_frame(&Frame {
            time: 0.0,
            positions: &positions,
            velocities: &vec![Vec3::ZERO; n],
            densities: &vec![1000.0; n],
            pressures: &vec![0.0; n],
        })
        .unwrap();
    positions
}

#[test]
fn a_resting_blocks_surface_is_closed_and_holds_its_volume() {
    let tmp = tempfile::tempdir().unwrap();
    let series = tmp.path().join("block");
    let s = 0.02;
    let counts = [25, 15, 20];
    let positions = block_series(&series, counts, s);
    let spacing = sph_cli::particle_spacing(&positions).unwrap();
    assert!(
        (spacing - s).abs() < 1e-5 * s,
        "estimated spacing {spacing}"
    );
    let o = sph(&["mesh", series.to_str().unwrap()]);
    ok(&o);
    assert!(
        text(&o.stdout).contains("meshed 1 frames"),
        "{}",
        text(&o.stdout)
    );
    let mesh = sph_io::read_surface(series.join("surface/surface_000000.vtu")).expect("the mesh");
    assert!(mesh.is_closed(), "the surface of a block is watertight");
    let volume = (counts[0] * counts[1] * counts[2]) as f64 * (s as f64).powi(3);
    let relative = mesh.volume() / volume - 1.0;
    eprintln!(
        "{} triangles, volume {:.5} m³ vs {volume:.5} m³ ({:+.2} %)",
        mesh.triangles.len(),
        mesh.volume(),
        100.0 * relative
    );
    assert!(
        relative.abs() < 0.05,
        "volume off by {:.1} %",
        100.0 * relative
    );
    let (lo, hi) = mesh.bounds().unwrap();
    let extent = Vec3::new(counts[0] as f32, counts[1] as f32, counts[2] as f32) * s;
    assert!(
        lo.abs().max_element() < s && (hi - extent).abs().max_element() < s,
        "bounds {lo} to {hi}, the block spans 0 to {extent}"
    );
    let pvd = std::fs::read_to_string(series.join("surface/surface.pvd")).unwrap();
    assert!(pvd.contains("file=\"surface_000000.vtu\""), "{pvd}");
}

#[test]
fn a_dam_break_frame_meshes_to_every_format() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("dam");
    ok(&sph(&[
        "run",
        "dam_break",
        "--steps",
        "400",
        "--every",
        "400",
        "--quiet",
        "--out",
        run.to_str().unwrap(),
    ]));
    for (format, file) in [
        ("vtu", "surface_000001.vtu"),
        ("obj", "surface_000001.obj"),
        ("ply", "surface_000001.ply"),
    ] {
        let out = tmp.path().join(format);
        let o = sph(&[
            "mesh",
            run.to_str().unwrap(),
            "--format",
            format,
            "--out",
            out.to_str().unwrap(),
        ]);
        ok(&o);
        eprintln!("{format}: {}", text(&o.stdout).trim());
        let bytes = std::fs::metadata(out.join(file))
            .expect("the second frame's mesh")
            .len();
        assert!(bytes > 1000, "{format}: {bytes} bytes");
    }
    let mesh = sph_io::read_surface(tmp.path().join("vtu/surface_000001.vtu")).unwrap();
    // The water (1 m³ at t = 0.1 s) is still one body away from the walls' edges.
    assert!(mesh.is_closed());
    assert!(
        (mesh.volume() - 1.0).abs() < 0.1,
        "volume {}",
        mesh.volume()
    );
}

#[test]
fn bad_mesh_settings_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let series = tmp.path().join("block");
    block_series(&series, [4, 4, 4], 0.1);
    let o = sph(&["mesh", series.to_str().unwrap(), "--cube-size", "0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("--cube-size must be positive"),
        "{}",
        text(&o.stderr)
    );
    let o = sph(&["mesh", tmp.path().join("nothing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("does not exist"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn run_with_mesh_writes_a_surface_beside_every_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("dam");
    ok(&sph(&[
        "run",
        "dam_break",
        "--steps",
        "200",
        "--every",
        "100",
        "--mesh",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]));
    let frames = sph_io::read_pvd(out.join("series.pvd")).unwrap();
    let surfaces = sph_io::read_pvd(out.join("surface/surface.pvd")).unwrap();
    assert_eq!(frames.len(), 3);
    assert_eq!(
        frames.iter().map(|f| f.0).collect::<Vec<_>>(),
        surfaces.iter().map(|s| s.0).collect::<Vec<_>>(),
        "one surface per frame, at its time"
    );
    for (_, path) in surfaces {
        assert!(
            sph_io::read_surface(&path).unwrap().is_closed(),
            "{}",
            path.display()
        );
    }
    let o = sph(&[
        "run",
        "dam_break",
        "--steps",
        "1",
        "--format",
        "none",
        "--mesh",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("--mesh meshes the frames written"),
        "{}",
        text(&o.stderr)
    );
}

/// The pixels of `img` that show the shaded water of `sph render --surface` (blue, not grey).
fn water_pixels(img: &image::RgbImage) -> Vec<(u32, u32)> {
    img.enumerate_pixels()
        .filter(|(_, _, p)| {
            let [r, g, b] = p.0.map(i32::from);
            b > r + 50 && b > g + 20
        })
        .map(|(x, y, _)| (x, y))
        .collect()
}

#[test]
fn render_surface_draws_the_blocks_mesh_where_the_block_is() {
    let tmp = tempfile::tempdir().unwrap();
    let series = tmp.path().join("block");
    let s = 0.02;
    block_series(&series, [25, 15, 20], s); // 0.5 × 0.3 × 0.4 m
    let render = |out: &str| {
        let o = sph(&[
            "render",
            series.to_str().unwrap(),
            "--surface",
            "--view",
            "front",
            "--size",
            "800x450",
            "--out",
            tmp.path().join(out).to_str().unwrap(),
        ]);
        ok(&o);
        let img = image::open(tmp.path().join(out).join("frame_000000.png"))
            .expect("a PNG")
            .to_rgb8();
        (text(&o.stdout), img)
    };
    // No meshes stored yet: reconstructed on the fly.
    let (stdout, img) = render("reconstructed");
    assert!(stdout.contains("reconstructed with splashsurf"), "{stdout}");
    let water = water_pixels(&img);
    assert!(water.len() > 10_000, "{} water pixels", water.len());
    // Seen from the front the block is 0.5 m wide and 0.3 m tall: so is its picture.
    let (x0, x1) = (
        water.iter().map(|p| p.0).min(),
        water.iter().map(|p| p.0).max(),
    );
    let (y0, y1) = (
        water.iter().map(|p| p.1).min(),
        water.iter().map(|p| p.1).max(),
    );
    let width = (x1.unwrap() - x0.unwrap()) as f32;
    let height = (y1.unwrap() - y0.unwrap()) as f32;
    let aspect = width / height;
    assert!(
        (aspect - 0.5 / 0.3).abs() < 0.1 * 0.5 / 0.3,
        "the surface spans {width} × {height} px"
    );
    // With the meshes of `sph mesh` beside the series, those are drawn: the same surface.
    ok(&sph(&["mesh", series.to_str().unwrap(), "--quiet"]));
    let (stdout, stored) = render("stored");
    assert!(stdout.contains("meshes from"), "{stdout}");
    let again = water_pixels(&stored).len() as f64;
    assert!(
        (again / water.len() as f64 - 1.0).abs() < 0.01,
        "{again} water pixels from the stored mesh, {} reconstructed",
        water.len()
    );
}
