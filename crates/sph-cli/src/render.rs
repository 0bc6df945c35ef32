//! `sph render`: particle frames to PNG images and an animated GIF, and the `--preview` of
//! `sph run`.
//!
//! Each frame is drawn with an orthographic camera as depth-sorted, shaded discs (sphere
//! impostors) coloured by speed, pressure or density with the viridis map, with a colour bar
//! (quantity, unit, range) and the simulated time. Camera and colour range are fixed over the
//! whole series, so an animation does not jump:
//!
//! - framing: the bounds of the particles over all frames (padded by half a spacing), fitted and
//!   centred in the plot area, the left 78 % of the image less small margins and a band at the
//!   top for the time label; the colour bar and its labels are in the right 22 %;
//! - disc diameter: one particle spacing, estimated from the first frame as the median
//!   nearest-neighbour distance over a sample of particles, at least 1 px in radius;
//! - colour range: 0 (speed) or the 0.5th percentile (pressure, density) to the 99.5th
//!   percentile over all frames (`--range` overrides it); the bar's end labels say ≤ or ≥ when
//!   values lie beyond them.
//!
//! With `--surface` each frame is drawn as its water surface instead: the triangle mesh of
//! `sph mesh` (read from `DIR/surface`) or one reconstructed here, smooth-shaded with a depth
//! buffer in the same camera, without the colour bar.
//!
//! Frames are read twice (a scan for the framing and the range, then the drawing) unless they
//! fit a memory budget; both passes run in parallel across frames with rayon.

mod animation;
mod draw;

pub use draw::View;

use animation::GifWriter;
use anyhow::{Context, Result, bail};
use draw::{Camera, ColorBar, Layout, Sprite};
use glam::Vec3;
use image::RgbImage;
use rayon::prelude::*;
use sph_io::{Frame, OwnedFrame};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Particle data kept from the scan when the whole series takes less than this (bytes).
const CACHE_BUDGET: usize = 512 << 20;

/// The quantity that colours the particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorBy {
    /// Magnitude of the velocity (m/s).
    Speed,
    /// Pressure (Pa).
    Pressure,
    /// Density (kg/m³).
    Density,
}

impl ColorBy {
    fn name(self) -> &'static str {
        match self {
            ColorBy::Speed => "speed",
            ColorBy::Pressure => "pressure",
            ColorBy::Density => "density",
        }
    }

    fn unit(self) -> &'static str {
        match self {
            ColorBy::Speed => "m/s",
            ColorBy::Pressure => "Pa",
            ColorBy::Density => "kg/m³",
        }
    }

    fn values(self, frame: &Frame<'_>) -> Vec<f32> {
        match self {
            ColorBy::Speed => frame.velocities.iter().map(|v| v.length()).collect(),
            ColorBy::Pressure => frame.pressures.to_vec(),
            ColorBy::Density => frame.densities.to_vec(),
        }
    }
}

/// Arguments of `sph render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// A directory holding `series.pvd` (VTK) or `frame_*.csv` files, or a `.pvd` file.
    pub input: PathBuf,
    /// Directory for the PNG frames [default: INPUT_DIR/png].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write an animated GIF of all frames to this file.
    #[arg(long)]
    pub gif: Option<PathBuf>,
    /// Quantity that colours the particles.
    #[arg(long, value_enum, default_value_t = ColorBy::Speed)]
    pub color: ColorBy,
    /// Camera direction.
    #[arg(long, value_enum, default_value_t = View::Iso)]
    pub view: View,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    pub size: String,
    /// Colour range MIN,MAX [default: from the data, fixed over all frames].
    #[arg(long, allow_hyphen_values = true)]
    pub range: Option<String>,
    /// Draw the water surface as a shaded mesh instead of the particles: the meshes of
    /// `sph mesh` / `sph run --mesh` in INPUT_DIR/surface when they cover the series, else
    /// reconstructed here with `sph mesh`'s defaults (the radius from the first frame).
    #[arg(long)]
    pub surface: bool,
    /// Frames per second of the GIF.
    #[arg(long, default_value_t = 20)]
    pub fps: u32,
    /// No summary on stdout.
    #[arg(long, short)]
    pub quiet: bool,
}

/// One frame file of the input series.
#[derive(Clone, Debug)]
pub(crate) struct Source {
    pub(crate) path: PathBuf,
    /// Simulated time, when the series records it (VTK `.pvd`).
    pub(crate) time: Option<f64>,
}

impl Source {
    pub(crate) fn read(&self) -> Result<OwnedFrame> {
        let frame = match self.path.extension().and_then(|e| e.to_str()) {
            Some("csv") => sph_io::read_csv(&self.path)?,
            _ => sph_io::read_vtu(&self.path)?,
        };
        Ok(frame)
    }
}

/// Finds the frames of `input`: a `.pvd` file, or a directory with `series.pvd`, `frame_*.csv`
/// or `frame_*.vtu`. Returns the frames and the directory they were found in.
pub(crate) fn discover(input: &Path) -> Result<(Vec<Source>, PathBuf)> {
    if !input.exists() {
        bail!("{} does not exist", input.display());
    }
    let from_pvd = |pvd: &Path| -> Result<Vec<Source>> {
        let entries = sph_io::read_pvd(pvd)?;
        Ok(entries
            .into_iter()
            .map(|(time, path)| Source {
                path,
                time: Some(time),
            })
            .collect())
    };
    if input.is_file() {
        if input.extension().and_then(|e| e.to_str()) != Some("pvd") {
            bail!(
                "{} is not a .pvd collection (give a directory with series.pvd or frame_*.csv, or a .pvd file)",
                input.display()
            );
        }
        let dir = input
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        return Ok((from_pvd(input)?, dir.to_path_buf()));
    }
    let pvd = input.join(sph_io::PVD_FILE_NAME);
    if pvd.is_file() {
        return Ok((from_pvd(&pvd)?, input.to_path_buf()));
    }
    let listing = std::fs::read_dir(input)
        .with_context(|| format!("cannot list the directory {}", input.display()))?;
    let mut csv = Vec::new();
    let mut vtu = Vec::new();
    for entry in listing {
        let path = entry
            .with_context(|| format!("cannot list the directory {}", input.display()))?
            .path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("frame_") && path.is_file() {
            if name.ends_with(".csv") {
                csv.push(path);
            } else if name.ends_with(".vtu") {
                vtu.push(path);
            }
        }
    }
    let files = if !csv.is_empty() { csv } else { vtu };
    if files.is_empty() {
        bail!(
            "no frames in {}: expected series.pvd (VTK) or frame_*.csv files (as `sph run` writes)",
            input.display()
        );
    }
    let mut files = files;
    files.sort();
    let sources = files
        .into_iter()
        .map(|path| Source { path, time: None })
        .collect();
    Ok((sources, input.to_path_buf()))
}

/// Parses `WIDTHxHEIGHT`.
fn parse_size(s: &str) -> Result<(u32, u32)> {
    let bad = || {
        anyhow::anyhow!(
            "--size must be WIDTHxHEIGHT in pixels, each from 16 to 8192 (e.g. 1280x720), got `{s}`"
        )
    };
    let (w, h) = s
        .split_once(['x', 'X', '×'])
        .ok_or_else(bad)
        .and_then(|(w, h)| {
            Ok((
                w.trim().parse::<u32>().map_err(|_| bad())?,
                h.trim().parse::<u32>().map_err(|_| bad())?,
            ))
        })?;
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// Parses `MIN,MAX`.
fn parse_range(s: &str) -> Result<(f32, f32)> {
    let bad = || anyhow::anyhow!("--range must be MIN,MAX with MIN < MAX (e.g. 0,4.5), got `{s}`");
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let lo: f32 = a.trim().parse().map_err(|_| bad())?;
    let hi: f32 = b.trim().parse().map_err(|_| bad())?;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad());
    }
    Ok((lo, hi))
}

/// Positions and colour values of one frame.
type Particles = (Vec<Vec3>, Vec<f32>);

/// What the scan of one frame keeps.
struct Scanned {
    lo: Vec3,
    hi: Vec3,
    min: f32,
    max: f32,
    particles: usize,
    /// An evenly strided sample of the finite values, for the percentiles.
    sample: Vec<f32>,
    /// Positions and values, when the series fits the cache budget.
    kept: Option<Particles>,
}

fn scan(positions: &[Vec3], values: &[f32]) -> Scanned {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for p in positions.iter().filter(|p| p.is_finite()) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let finite = || values.iter().copied().filter(|v| v.is_finite());
    let min = finite().fold(f32::INFINITY, f32::min);
    let max = finite().fold(f32::NEG_INFINITY, f32::max);
    let step = (values.len() / 4096).max(1);
    let sample = values
        .iter()
        .step_by(step)
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    Scanned {
        lo,
        hi,
        min,
        max,
        particles: positions.len(),
        sample,
        kept: None,
    }
}

/// Median distance to the nearest other particle over a sample of up to 256 particles: the
/// particle spacing of a lattice or of a fluid near rest density.
fn estimate_spacing(positions: &[Vec3]) -> Option<f32> {
    let finite: Vec<Vec3> = positions
        .iter()
        .copied()
        .filter(|p| p.is_finite())
        .collect();
    if finite.len() < 2 {
        return None;
    }
    let step = (finite.len() / 256).max(1);
    let mut nearest: Vec<f32> = finite
        .par_iter()
        .step_by(step)
        .filter_map(|a| {
            let d2 = finite
                .iter()
                .map(|b| a.distance_squared(*b))
                .filter(|d2| *d2 > 0.0)
                .fold(f32::INFINITY, f32::min);
            d2.is_finite().then(|| d2.sqrt())
        })
        .collect();
    if nearest.is_empty() {
        return None;
    }
    nearest.sort_unstable_by(f32::total_cmp);
    Some(nearest[nearest.len() / 2])
}

/// The value at quantile `q` of sorted `values`.
fn quantile(sorted: &[f32], q: f32) -> f32 {
    let i = ((sorted.len() - 1) as f32 * q).round() as usize;
    sorted[i]
}

/// The colour range (fixed over the series) and whether data lie beyond each end.
fn color_range(
    color: ColorBy,
    mut samples: Vec<f32>,
    min: f32,
    max: f32,
    forced: Option<(f32, f32)>,
) -> ((f32, f32), (bool, bool)) {
    let (mut lo, mut hi) = match forced {
        Some(r) => r,
        None if samples.is_empty() => (0.0, 1.0),
        None => {
            samples.sort_unstable_by(f32::total_cmp);
            let lo = match color {
                ColorBy::Speed => 0.0f32.min(min),
                _ => quantile(&samples, 0.005),
            };
            (lo, quantile(&samples, 0.995).max(lo))
        }
    };
    if hi - lo <= f32::EPSILON * lo.abs().max(hi.abs()).max(1e-30) {
        // A constant field (a lattice at rest): centre it in a small range.
        let half = (lo.abs() * 1e-3).max(1e-6);
        lo -= half;
        hi += half;
    }
    ((lo, hi), (min < lo, max > hi))
}

/// Everything fixed over a series: layout, camera, sprite, colours and the static parts.
struct Renderer {
    layout: Layout,
    camera: Camera,
    sprite: Sprite,
    lut: Vec<[f32; 3]>,
    font: ab_glyph::FontRef<'static>,
    range: (f32, f32),
    /// Background, box and colour bar, drawn once.
    base: RgbImage,
    /// Surfaces instead of particles (no colour bar).
    surface: bool,
}

impl Renderer {
    #[allow(clippy::too_many_arguments)]
    fn new(
        size: (u32, u32),
        view: View,
        color: ColorBy,
        bounds: (Vec3, Vec3),
        spacing: f32,
        range: (f32, f32),
        clipped: (bool, bool),
        surface: bool,
    ) -> Renderer {
        let layout = Layout::new(size.0, size.1);
        let camera = Camera::new(view, bounds.0, bounds.1, spacing, &layout);
        let sprite = Sprite::new(camera.radius_px);
        let lut = draw::viridis_lut();
        let font = draw::font();
        let mut base = draw::background(size.0, size.1);
        draw::draw_box(&mut base, &camera);
        if !surface {
            draw::draw_color_bar(
                &mut base,
                &font,
                &layout,
                &lut,
                &ColorBar {
                    name: color.name(),
                    unit: color.unit(),
                    range,
                    clipped,
                },
            );
        }
        Renderer {
            layout,
            camera,
            sprite,
            lut,
            font,
            range,
            base,
            surface,
        }
    }

    /// RGBA pixels that stand for what frames can contain (background, labels, every colour of
    /// the map under every shade of the disc), to train the GIF's global palette on.
    fn palette_sample(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let raw = self.base.as_raw();
        let pixels = raw.len() / 3;
        for i in (0..pixels).step_by((pixels / 16384).max(1)) {
            out.extend_from_slice(&[raw[3 * i], raw[3 * i + 1], raw[3 * i + 2], 255]);
        }
        if self.surface {
            for _ in 0..3 {
                for c in draw::surface_shades() {
                    out.extend_from_slice(&[c[0], c[1], c[2], 255]);
                }
            }
            return out;
        }
        let shades = self.sprite.shades();
        let step = (shades.len() / 48).max(1);
        for _ in 0..3 {
            for base in self.lut.iter().step_by(2) {
                for &(shade, spec) in shades.iter().step_by(step) {
                    let c = draw::shaded(*base, shade, spec);
                    out.extend_from_slice(&[c[0], c[1], c[2], 255]);
                }
            }
        }
        out
    }

    /// A frame's water surface, shaded, with its time label.
    fn draw_mesh(&self, mesh: &sph_io::SurfaceMesh, label: &str) -> RgbImage {
        let mut img = self.base.clone();
        draw::draw_surface(&mut img, &self.camera, mesh);
        self.label(&mut img, label);
        img
    }

    fn label(&self, img: &mut RgbImage, label: &str) {
        let size = self.layout.font_px;
        let pad = (size * 0.6).round();
        let baseline = pad + draw::ascent(&self.font, size);
        draw::draw_text(img, &self.font, size, pad, baseline.round(), label);
    }

    fn draw(&self, positions: &[Vec3], values: &[f32], label: &str) -> RgbImage {
        let mut img = self.base.clone();
        let (lo, hi) = self.range;
        let colors: Vec<u8> = values
            .iter()
            .map(|v| {
                let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
                if t.is_nan() {
                    0
                } else {
                    (t * 255.0).round() as u8
                }
            })
            .collect();
        draw::draw_particles(
            &mut img,
            &self.camera,
            &self.sprite,
            &self.lut,
            positions,
            &colors,
        );
        self.label(&mut img, label);
        img
    }
}

/// Encodes `img` as PNG and writes it atomically.
fn write_png(img: &RgbImage, path: &Path) -> Result<()> {
    let mut bytes = Vec::new();
    img.write_with_encoder(image::codecs::png::PngEncoder::new(&mut bytes))
        .with_context(|| format!("cannot encode {}", path.display()))?;
    sph_io::write_bytes_atomic(path, &bytes)?;
    Ok(())
}

/// The time label of a frame.
fn time_label(time: Option<f64>, index: usize) -> String {
    match time {
        Some(t) if t.is_finite() => format!("t = {t:.3} s"),
        _ => format!("frame {index}"),
    }
}

/// Where `--surface` takes each frame's mesh from.
enum Surfaces {
    /// The meshes `sph mesh` or `sph run --mesh` wrote (one per frame, in order).
    Stored(Vec<PathBuf>),
    /// None stored: reconstructed from the particles with `sph mesh`'s defaults.
    Reconstructed(crate::mesh::SurfaceParameters),
}

impl Surfaces {
    fn find(dir: &Path, frames: usize, first: &[Vec3]) -> Result<Self> {
        let pvd = dir.join("surface").join("surface.pvd");
        if pvd.is_file() {
            let entries = sph_io::read_pvd(&pvd)?;
            if entries.len() == frames {
                return Ok(Surfaces::Stored(
                    entries.into_iter().map(|(_, p)| p).collect(),
                ));
            }
            eprintln!(
                "note: {} lists {} surfaces for {frames} frames: reconstructing them instead",
                pvd.display(),
                entries.len()
            );
        }
        let spacing = crate::mesh::particle_spacing(first).context(
            "cannot tell the particle spacing of the first frame (fewer than 2 particles)",
        )?;
        Ok(Surfaces::Reconstructed(
            crate::mesh::SurfaceParameters::defaults(spacing)?,
        ))
    }

    fn mesh(&self, frame: usize, positions: &[Vec3]) -> Result<sph_io::SurfaceMesh> {
        match self {
            Surfaces::Stored(paths) => sph_io::read_surface(&paths[frame])
                .with_context(|| format!("cannot read the surface {}", paths[frame].display())),
            Surfaces::Reconstructed(parameters) => crate::mesh::reconstruct(positions, parameters),
        }
    }

    fn describe(&self) -> String {
        match self {
            Surfaces::Stored(paths) => format!(
                "{} meshes from {}",
                paths.len(),
                paths[0].parent().unwrap_or(Path::new(".")).display()
            ),
            Surfaces::Reconstructed(p) => format!(
                "reconstructed with splashsurf (radius {} m, support {} m, cubes {} m, iso {})",
                p.radius, p.support, p.cube_size, p.iso
            ),
        }
    }
}

/// `sph render`.
pub(crate) fn render(args: &RenderArgs) -> Result<ExitCode> {
    let start = Instant::now();
    let size = parse_size(&args.size)?;
    let forced = args.range.as_deref().map(parse_range).transpose()?;
    if !(1..=100).contains(&args.fps) {
        bail!("--fps must be from 1 to 100, got {}", args.fps);
    }
    let (sources, dir) = discover(&args.input)?;
    if sources.is_empty() {
        bail!("the series {} lists no frames", args.input.display());
    }
    let out_dir = args.out.clone().unwrap_or_else(|| dir.join("png"));
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("cannot create the output directory {}", out_dir.display()))?;
    let timed = sources.iter().all(|s| s.time.is_some());
    if !timed && !args.quiet {
        eprintln!("note: CSV frames carry no time: frames are labelled by their index");
    }

    // Pass 1: bounds, value range, spacing (and the data, if it fits the budget).
    let first = sources[0].read()?;
    let spacing = estimate_spacing(&first.positions);
    let surfaces = if args.surface {
        Some(Surfaces::find(&dir, sources.len(), &first.positions)?)
    } else {
        None
    };
    let budget_per_frame = CACHE_BUDGET / sources.len();
    let keep = first.len() * 16 <= budget_per_frame;
    drop(first);
    let mut scanned: Vec<Scanned> = sources
        .par_iter()
        .map(|source| {
            let frame = source.read()?;
            let values = args.color.values(&frame.as_frame());
            let mut s = scan(&frame.positions, &values);
            if keep {
                s.kept = Some((frame.positions, values));
            }
            Ok(s)
        })
        .collect::<Result<_>>()?;
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    let (mut min, mut max) = (f32::INFINITY, f32::NEG_INFINITY);
    let mut samples = Vec::new();
    let mut particles = 0usize;
    for s in &mut scanned {
        lo = lo.min(s.lo);
        hi = hi.max(s.hi);
        min = min.min(s.min);
        max = max.max(s.max);
        samples.append(&mut s.sample);
        particles = particles.max(s.particles);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        bail!(
            "the series {} has no particle with a finite position",
            args.input.display()
        );
    }
    let extent = (hi - lo).max_element();
    let spacing = spacing
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or(if extent > 0.0 { extent / 50.0 } else { 1.0 });
    let (range, clipped) = color_range(args.color, samples, min, max, forced);
    let renderer = Renderer::new(
        size,
        args.view,
        args.color,
        (lo, hi),
        spacing,
        range,
        clipped,
        args.surface,
    );

    // Pass 2: draw, write the PNGs, quantise the GIF frames; in chunks, so that the GIF can be
    // written in order without holding every frame.
    let mut gif = match &args.gif {
        Some(path) => Some(GifWriter::create(
            path,
            size,
            args.fps,
            &renderer.palette_sample(),
        )?),
        None => None,
    };
    let chunk = (2 * rayon::current_num_threads()).max(4);
    let mut kept: Vec<Option<Particles>> = scanned.into_iter().map(|s| s.kept).collect();
    let indices: Vec<usize> = (0..sources.len()).collect();
    for range_of_chunk in indices.chunks(chunk) {
        let work: Vec<(usize, Option<Particles>)> = range_of_chunk
            .iter()
            .map(|&i| (i, kept[i].take()))
            .collect();
        let frames: Vec<Option<gif::Frame<'static>>> = work
            .into_par_iter()
            .map(|(i, data)| {
                let (positions, values) = match data {
                    Some(d) => d,
                    None => {
                        let frame = sources[i].read()?;
                        let values = args.color.values(&frame.as_frame());
                        (frame.positions, values)
                    }
                };
                let label = time_label(sources[i].time, i);
                let img = match &surfaces {
                    Some(surfaces) => renderer.draw_mesh(&surfaces.mesh(i, &positions)?, &label),
                    None => renderer.draw(&positions, &values, &label),
                };
                write_png(&img, &out_dir.join(format!("frame_{i:06}.png")))?;
                Ok(gif.as_ref().map(|g| g.quantise(&img)))
            })
            .collect::<Result<_>>()?;
        if let Some(g) = gif.as_mut() {
            for frame in frames.into_iter().flatten() {
                g.write(frame)?;
            }
        }
    }
    if let Some(g) = gif {
        g.finish()?;
    }
    let seconds = start.elapsed().as_secs_f64();
    if !args.quiet {
        println!(
            "rendered {} frames of up to {particles} particles ({}x{}, {} view, {} {}–{} {}, disc radius {:.1} px) to {} in {seconds:.2} s ({:.1} frames/s)",
            sources.len(),
            size.0,
            size.1,
            format!("{:?}", args.view).to_lowercase(),
            args.color.name(),
            draw::format_value(range.0),
            draw::format_value(range.1),
            args.color.unit(),
            renderer.camera.radius_px,
            out_dir.display(),
            sources.len() as f64 / seconds,
        );
        if let Some(surfaces) = &surfaces {
            println!("surfaces             {}", surfaces.describe());
        }
        if let Some(path) = &args.gif {
            println!("animation            {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Draws one frame to `path` (`sph run --preview`): speed colours, iso view, 1280×720, framed
/// on `bounds` (the container) when given, else on the particles.
pub(crate) fn write_preview(
    frame: &Frame<'_>,
    bounds: Option<(Vec3, Vec3)>,
    spacing: Option<f32>,
    path: &Path,
) -> Result<()> {
    let values = ColorBy::Speed.values(frame);
    let s = scan(frame.positions, &values);
    let bounds = match bounds {
        Some(b) => b,
        None if s.lo.is_finite() && s.hi.is_finite() => (s.lo, s.hi),
        None => (Vec3::ZERO, Vec3::ONE),
    };
    let extent = (bounds.1 - bounds.0).max_element();
    let spacing = spacing
        .or_else(|| estimate_spacing(frame.positions))
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or(if extent > 0.0 { extent / 50.0 } else { 1.0 });
    let (range, clipped) = color_range(ColorBy::Speed, s.sample, s.min, s.max, None);
    let renderer = Renderer::new(
        (1280, 720),
        View::Iso,
        ColorBy::Speed,
        bounds,
        spacing,
        range,
        clipped,
        false,
    );
    let img = renderer.draw(frame.positions, &values, &time_label(Some(frame.time), 0));
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create the directory {}", parent.display()))?;
    }
    write_png(&img, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_bad_ones_are_refused() {
        assert_eq!(parse_size("320x240").unwrap(), (320, 240));
        assert_eq!(parse_size("64X48").unwrap(), (64, 48));
        for bad in ["", "320", "x240", "320x", "0x0", "-3x4", "9000x100", "axb"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn ranges_parse() {
        assert_eq!(parse_range("-1,2.5").unwrap(), (-1.0, 2.5));
        for bad in ["1", "2,1", "1,1", "a,b", "nan,1"] {
            assert!(parse_range(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn spacing_of_a_lattice_is_its_pitch() {
        let mut p = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                for k in 0..10 {
                    p.push(Vec3::new(i as f32, j as f32, k as f32) * 0.05);
                }
            }
        }
        let s = estimate_spacing(&p).unwrap();
        assert!((s - 0.05).abs() < 1e-5, "{s}");
        assert_eq!(estimate_spacing(&p[..1]), None);
    }

    #[test]
    fn values_format_with_three_digits() {
        assert_eq!(draw::format_value(0.0), "0");
        assert_eq!(draw::format_value(4.3712), "4.37");
        assert_eq!(draw::format_value(1012.4), "1012");
        assert_eq!(draw::format_value(0.0123), "0.0123");
        assert_eq!(draw::format_value(2.0), "2");
        assert_eq!(draw::format_value(123456.0), "1.23e5");
        assert_eq!(draw::format_value(46108.0), "4.61e4");
    }

    #[test]
    fn a_constant_field_gets_a_nonempty_range() {
        let ((lo, hi), _) = color_range(ColorBy::Density, vec![15.0; 10], 15.0, 15.0, None);
        assert!(lo < 15.0 && hi > 15.0);
        let ((lo, hi), clipped) = color_range(ColorBy::Speed, vec![0.0; 10], 0.0, 0.0, None);
        assert!(lo <= 0.0 && hi > 0.0, "{lo} {hi}");
        assert_eq!(clipped, (false, false));
    }
}
