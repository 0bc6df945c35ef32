//! `sph render` and `sph run --preview` end to end: frames are drawn where the particles are,
//! the right way up, with a fixed camera; the GIF decodes; bad input exits 1 without a panic.
//!
//! Particle pixels are told from the background, the box edges and the labels by their colour:
//! viridis colours are saturated, the rest of the image is grey. The colour bar is in the right
//! 22 % of the image (the documented layout), so only the left 78 % is searched.

mod common;

use common::{ok, sph, text};
use glam::Vec3;
use image::{AnimationDecoder, RgbImage};
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Share of the width where particles may be drawn (left of the colour bar).
const PLOT_SHARE: f32 = 0.78;

fn is_particle(p: &image::Rgb<u8>) -> bool {
    let [r, g, b] = p.0;
    r.max(g).max(b) - r.min(g).min(b) > 40
}

/// Pixels of the plot area that are particles, as `(x, y)` pixel centres.
fn particle_pixels(img: &RgbImage, keep: impl Fn(&image::Rgb<u8>) -> bool) -> Vec<(f32, f32)> {
    let limit = (img.width() as f32 * PLOT_SHARE) as u32;
    img.enumerate_pixels()
        .filter(|(x, _, p)| *x < limit && is_particle(p) && keep(p))
        .map(|(x, y, _)| (x as f32 + 0.5, y as f32 + 0.5))
        .collect()
}

fn centroid(points: &[(f32, f32)]) -> (f32, f32) {
    assert!(!points.is_empty(), "no particle pixels");
    let n = points.len() as f32;
    (
        points.iter().map(|p| p.0).sum::<f32>() / n,
        points.iter().map(|p| p.1).sum::<f32>() / n,
    )
}

fn load(path: &Path) -> RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

#[test]
fn render_draws_the_block_where_it_is_with_a_fixed_camera() {
    let dir = tempfile::tempdir().unwrap();
    let tmp = dir.path();
    let o = sph(&[
        "run",
        "paper/case1_block",
        "--steps",
        "10",
        "--every",
        "5",
        "--out",
        s(tmp),
        "-q",
    ]);
    ok(&o);
    let png = tmp.join("png");
    let gif = tmp.join("anim.gif");
    let o = sph(&[
        "render",
        s(tmp),
        "--out",
        s(&png),
        "--gif",
        s(&gif),
        "--view",
        "front",
        "--size",
        "320x240",
    ]);
    ok(&o);
    let (w, h) = (320.0f32, 240.0f32);

    let images: Vec<RgbImage> = (0..3)
        .map(|i| load(&png.join(format!("frame_{i:06}.png"))))
        .collect();
    assert!(!png.join("frame_000003.png").exists(), "3 frames only");
    for img in &images {
        assert_eq!(img.dimensions(), (320, 240));
        let coloured = particle_pixels(img, |_| true).len();
        assert!(
            coloured > (w * h) as usize / 20,
            "only {coloured} particle pixels"
        );
    }

    // Where the block should be: the framing is the bounds over all frames (padded by half a
    // spacing), fitted and centred in the plot area (about x < 0.78 W, below a band of 8 % H).
    let frames = sph_io::read_series(tmp.join("series.pvd")).unwrap();
    assert_eq!(frames.len(), 3);
    let spacing = 0.2554f32;
    let mut lo = Vec3::splat(f32::MAX);
    let mut hi = Vec3::splat(f32::MIN);
    for f in &frames {
        for p in &f.positions {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    let (lo, hi) = (lo - 0.5 * spacing, hi + 0.5 * spacing);
    let plot = [0.0, 0.08 * h, PLOT_SHARE * w, h];
    let scale = ((plot[2] - plot[0]) / (hi.x - lo.x)).min((plot[3] - plot[1]) / (hi.y - lo.y));
    let project = |p: Vec3| {
        (
            0.5 * (plot[0] + plot[2]) + (p.x - 0.5 * (lo.x + hi.x)) * scale,
            0.5 * (plot[1] + plot[3]) - (p.y - 0.5 * (lo.y + hi.y)) * scale,
        )
    };
    let mean = |f: &sph_io::OwnedFrame| {
        f.positions.iter().copied().sum::<Vec3>() / f.positions.len() as f32
    };
    let expected = project(mean(&frames[0]));
    let pixels = particle_pixels(&images[0], |_| true);
    let got = centroid(&pixels);
    assert!(
        (got.0 - expected.0).abs() < 0.05 * w && (got.1 - expected.1).abs() < 0.05 * h,
        "particle pixels centred at {got:?}, the block projects to {expected:?}"
    );
    // The block's top edge in pixels: nothing coloured above it.
    let top = project(Vec3::new(
        0.0,
        frames[0]
            .positions
            .iter()
            .map(|p| p.y)
            .fold(f32::MIN, f32::max),
        0.0,
    ))
    .1 - 0.5 * spacing * scale;
    let highest = pixels.iter().map(|p| p.1).fold(f32::MAX, f32::min);
    assert!(
        highest > top - 0.04 * h,
        "a particle pixel at y = {highest}, above the block's top at {top}"
    );
    assert!(highest > 0.07 * h, "the band above the block is empty");
    // The extent of the coloured region matches the block's (10 spacings wide and high).
    let (xmin, xmax) = pixels
        .iter()
        .fold((f32::MAX, f32::MIN), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let width = xmax - xmin;
    let block = 10.0 * spacing * scale;
    assert!(
        (width - block).abs() < 0.1 * block + 3.0,
        "coloured region {width} px wide, the block projects to {block} px"
    );

    // A fixed camera: the block falls between frames 0 and 2 and so do its pixels. (Drawn again
    // in one colour: which pixels of a shaded disc pass the colour test depends on its colour.)
    let fixed = tmp.join("one_colour");
    let o = sph(&[
        "render",
        s(tmp),
        "--out",
        s(&fixed),
        "--view",
        "front",
        "--size",
        "320x240",
        "--range",
        "10,20",
        "-q",
    ]);
    ok(&o);
    let y_of = |i: usize| {
        let img = load(&fixed.join(format!("frame_{i:06}.png")));
        centroid(&particle_pixels(&img, |_| true)).1
    };
    let fall_px = (mean(&frames[0]).y - mean(&frames[2]).y) * scale;
    let moved = y_of(2) - y_of(0);
    assert!(fall_px > 1.0, "the block falls {fall_px} px");
    assert!(
        (moved - fall_px).abs() < 0.5 * fall_px,
        "particle pixels moved {moved} px down, the block fell {fall_px} px"
    );

    // The GIF: three 320×240 frames.
    let reader = std::io::BufReader::new(std::fs::File::open(&gif).unwrap());
    let decoded = image::codecs::gif::GifDecoder::new(reader)
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap();
    assert_eq!(decoded.len(), 3);
    for f in &decoded {
        assert_eq!(f.buffer().dimensions(), (320, 240));
    }
}

/// Writes a two-frame series: a slow 10³ cluster at low x, high y, low z and a fast 3³ cluster
/// at high x, low y, high z.
fn write_two_clusters(dir: &Path, format: sph_io::Format) {
    let mut positions = Vec::new();
    let mut velocities = Vec::new();
    for (n, origin, speed) in [
        (10, Vec3::new(0.0, 2.0, 0.0), 0.0f32),
        (3, Vec3::new(2.8, 0.0, 2.8), 1.0),
    ] {
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    positions.push(origin + Vec3::new(i as f32, j as f32, k as f32) * 0.1);
                    velocities.push(Vec3::new(speed, 0.0, 0.0));
                }
            }
        }
    }
    let n = positions.len();
    let densities = vec![1000.0f32; n];
    let pressures = vec![0.0f32; n];
    let mut writer = sph_io::SeriesWriter::create(dir, format).unwrap();
    for time in [0.0, 0.35] {
        writer
            .write_frame(&sph_io::Frame {
                time,
                positions: &positions,
                velocities: &velocities,
                densities: &densities,
                pressures: &pressures,
            })
            .unwrap();
    }
}

#[test]
fn render_puts_particles_the_right_way_up_in_every_view() {
    let dir = tempfile::tempdir().unwrap();
    let series = dir.path().join("series");
    write_two_clusters(&series, sph_io::Format::Vtk);
    // Slow particles are purple (blue above green), fast ones yellow (green above blue).
    let slow = |p: &image::Rgb<u8>| p.0[2] > p.0[1];
    let fast = |p: &image::Rgb<u8>| p.0[1] > p.0[2];
    // (view, slow cluster left of the fast one, slow cluster above the fast one). In the top
    // view the far side (low z) is at the top.
    for (view, left, above) in [
        ("front", true, true),
        ("top", true, true),
        ("iso", true, true),
    ] {
        let out = dir.path().join(view);
        let pvd = series.join("series.pvd");
        let o = sph(&[
            "render",
            s(&pvd),
            "--out",
            s(&out),
            "--view",
            view,
            "--size",
            "400x300",
            "-q",
        ]);
        ok(&o);
        let img = load(&out.join("frame_000001.png"));
        let a = centroid(&particle_pixels(&img, slow));
        let b = centroid(&particle_pixels(&img, fast));
        assert_eq!(a.0 < b.0, left, "{view}: slow at {a:?}, fast at {b:?}");
        assert_eq!(a.1 < b.1, above, "{view}: slow at {a:?}, fast at {b:?}");
    }
    // The default output directory is beside the series.
    let o = sph(&["render", s(&series), "--view", "top", "-q"]);
    ok(&o);
    let img = load(&series.join("png").join("frame_000000.png"));
    assert_eq!(img.dimensions(), (1280, 720));
}

#[test]
fn render_reads_csv_frames_and_labels_them_by_index() {
    let dir = tempfile::tempdir().unwrap();
    write_two_clusters(dir.path(), sph_io::Format::Csv);
    let o = sph(&["render", s(dir.path()), "--size", "200x150"]);
    ok(&o);
    assert!(
        text(&o.stderr).contains("no time"),
        "stderr: {}",
        text(&o.stderr)
    );
    for i in 0..2 {
        let img = load(&dir.path().join("png").join(format!("frame_{i:06}.png")));
        assert_eq!(img.dimensions(), (200, 150));
        assert!(particle_pixels(&img, |_| true).len() > 100);
    }
}

#[test]
fn run_preview_writes_preview_png_beside_the_output() {
    let dir = tempfile::tempdir().unwrap();
    for format in ["vtk", "none"] {
        let out = dir.path().join(format);
        let o = sph(&[
            "run",
            "paper/case1_block",
            "--steps",
            "3",
            "--format",
            format,
            "--out",
            s(&out),
            "--preview",
        ]);
        ok(&o);
        let preview = out.join("preview.png");
        assert!(
            text(&o.stdout).contains("preview.png"),
            "stdout: {}",
            text(&o.stdout)
        );
        let img = load(&preview);
        assert_eq!(img.dimensions(), (1280, 720));
        assert!(particle_pixels(&img, |_| true).len() > 10_000);
    }
}

#[test]
fn bad_render_input_exits_1_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let not_pvd = dir.path().join("notes.txt");
    std::fs::write(&not_pvd, "hello").unwrap();
    let bad_pvd = dir.path().join("bad.pvd");
    std::fs::write(&bad_pvd, "<VTKFile type=\"Collection\"><Collection>").unwrap();
    let series = dir.path().join("series");
    write_two_clusters(&series, sph_io::Format::Vtk);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["render", s(&missing)], "does not exist"),
        (vec!["render", s(&empty)], "no frames"),
        (vec!["render", s(&not_pvd)], "not a .pvd"),
        (vec!["render", s(&bad_pvd)], "lists no frames"),
        (vec!["render", s(&series), "--size", "320by240"], "--size"),
        (vec!["render", s(&series), "--size", "0x0"], "--size"),
        (vec!["render", s(&series), "--range", "5,1"], "--range"),
    ];
    for (args, message) in cases {
        let o = sph(&args);
        let stderr = text(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
