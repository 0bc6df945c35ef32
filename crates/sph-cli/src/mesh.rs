//! `sph mesh`: water surfaces from particle frames, reconstructed with `splashsurf_lib` (the
//! SPlisHSPlasH group's marching-cubes reconstruction of the particles' SPH density field).
//!
//! Each frame of a series becomes one closed triangle mesh, `surface_NNNNNN.vtu` (listed with
//! its time in `surface.pvd` for ParaView), `.obj` or `.ply` (for Blender). The parameters
//! follow splashsurf's CLI: the particle radius (default half the series' particle spacing, so
//! that a particle's volume `(2r)³` is its share of the fluid), the smoothing length and the
//! marching-cubes cell size in multiples of the radius, and the iso-surface threshold as a
//! fraction of the rest density. This is output-side work: the solver knows nothing of it.

use crate::render::discover;
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use glam::Vec3;
use sph_io::{MeshFormat, SurfaceMesh};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Mesh file formats on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MeshFormatArg {
    /// VTK XML `.vtu` of triangles with a `surface.pvd` series (ParaView, meshio).
    Vtu,
    /// Wavefront `.obj` (Blender: File → Import → Wavefront).
    Obj,
    /// ASCII `.ply` (Blender: File → Import → Stanford PLY).
    Ply,
}

impl From<MeshFormatArg> for MeshFormat {
    fn from(f: MeshFormatArg) -> Self {
        match f {
            MeshFormatArg::Vtu => MeshFormat::Vtu,
            MeshFormatArg::Obj => MeshFormat::Obj,
            MeshFormatArg::Ply => MeshFormat::Ply,
        }
    }
}

/// Arguments of `sph mesh`.
#[derive(Args, Debug, Clone)]
pub struct MeshArgs {
    /// A directory holding `series.pvd` (VTK) or `frame_*.csv` files, or a `.pvd` file.
    pub input: PathBuf,
    /// Directory for the meshes [default: INPUT_DIR/surface].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Particle radius (m) [default: half the particle spacing of the first frame].
    #[arg(long)]
    pub radius: Option<f32>,
    /// Smoothing length in multiples of the radius; the kernel's support is twice it.
    #[arg(long, default_value_t = DEFAULT_SMOOTHING_LENGTH)]
    pub smoothing_length: f32,
    /// Marching-cubes cell size in multiples of the radius (smaller: finer and slower).
    #[arg(long, default_value_t = DEFAULT_CUBE_SIZE)]
    pub cube_size: f32,
    /// Iso-surface threshold, a fraction of the rest density.
    #[arg(long, default_value_t = DEFAULT_ISO)]
    pub iso: f32,
    /// Mesh format.
    #[arg(long, value_enum, default_value_t = MeshFormatArg::Vtu)]
    pub format: MeshFormatArg,
    /// No summary on stdout.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `sph mesh`'s default smoothing length, in particle radii.
pub const DEFAULT_SMOOTHING_LENGTH: f32 = 2.0;
/// `sph mesh`'s default marching-cubes cell, in particle radii.
pub const DEFAULT_CUBE_SIZE: f32 = 0.75;
/// `sph mesh`'s default iso-surface threshold (fraction of the rest density).
pub const DEFAULT_ISO: f32 = 0.6;

/// The reconstruction's parameters in absolute units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceParameters {
    /// Particle radius (m).
    pub radius: f32,
    /// The kernel's support (m): twice the smoothing length.
    pub support: f32,
    /// Marching-cubes cell size (m).
    pub cube_size: f32,
    /// Iso-surface threshold (fraction of the rest density).
    pub iso: f32,
}

impl SurfaceParameters {
    /// `sph mesh`'s defaults for particles `spacing` apart (the radius half of it).
    pub fn defaults(spacing: f32) -> Result<Self> {
        Self::new(
            0.5 * spacing,
            DEFAULT_SMOOTHING_LENGTH,
            DEFAULT_CUBE_SIZE,
            DEFAULT_ISO,
        )
    }

    /// From a particle radius and the CLI's relative settings.
    pub fn new(radius: f32, smoothing_length: f32, cube_size: f32, iso: f32) -> Result<Self> {
        for (name, v) in [
            ("--radius", radius),
            ("--smoothing-length", smoothing_length),
            ("--cube-size", cube_size),
            ("--iso", iso),
        ] {
            if !(v.is_finite() && v > 0.0) {
                bail!("{name} must be positive and finite, got {v}");
            }
        }
        Ok(Self {
            radius,
            support: 2.0 * smoothing_length * radius,
            cube_size: cube_size * radius,
            iso,
        })
    }
}

/// The typical particle spacing of `positions`: the median distance to the nearest other
/// particle (of up to 4096 particles spread over the set), found on a hash grid. `None` with
/// fewer than two particles.
pub fn particle_spacing(positions: &[Vec3]) -> Option<f32> {
    if positions.len() < 2 {
        return None;
    }
    let (lo, hi) = positions
        .iter()
        .fold((positions[0], positions[0]), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let extent = (hi - lo).max(Vec3::splat(1e-6));
    // A cell about the size of the spacing a compact block would have.
    let mut cell = (extent.x * extent.y * extent.z / positions.len() as f32).cbrt();
    for _ in 0..8 {
        let inv = 1.0 / cell;
        let key = |p: Vec3| ((p - lo) * inv).floor().as_ivec3();
        let mut grid: std::collections::HashMap<glam::IVec3, Vec<usize>> = Default::default();
        for (i, p) in positions.iter().enumerate() {
            grid.entry(key(*p)).or_default().push(i);
        }
        let stride = (positions.len() / 4096).max(1);
        let mut nearest: Vec<f32> = Vec::new();
        for i in (0..positions.len()).step_by(stride) {
            let (p, c) = (positions[i], key(positions[i]));
            let mut best = f32::INFINITY;
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(list) = grid.get(&(c + glam::IVec3::new(dx, dy, dz))) {
                            for &j in list {
                                let d = positions[j].distance(p);
                                if j != i && d < best && d > 0.0 {
                                    best = d;
                                }
                            }
                        }
                    }
                }
            }
            if best <= cell {
                nearest.push(best);
            }
        }
        if nearest.len() * 2 >= positions.len().div_ceil(stride) {
            nearest.sort_by(f32::total_cmp);
            return Some(nearest[nearest.len() / 2]);
        }
        cell *= 2.0; // most particles have no neighbour within one cell: a sparser set
    }
    None
}

/// The surface of the fluid the particles at `positions` sample.
pub fn reconstruct(positions: &[Vec3], parameters: &SurfaceParameters) -> Result<SurfaceMesh> {
    if positions.is_empty() {
        return Ok(SurfaceMesh::default());
    }
    let points: Vec<splashsurf_lib::nalgebra::Vector3<f32>> = positions
        .iter()
        .map(|p| splashsurf_lib::nalgebra::Vector3::new(p.x, p.y, p.z))
        .collect();
    let mut settings = splashsurf_lib::Parameters::new(
        parameters.radius,
        parameters.support,
        parameters.cube_size,
    );
    settings.iso_surface_threshold = parameters.iso;
    let reconstruction = splashsurf_lib::reconstruct_surface::<i64, f32>(&points, &settings)
        .map_err(|e| anyhow::anyhow!("the surface reconstruction failed: {e}"))?;
    let mesh = &reconstruction.mesh;
    Ok(SurfaceMesh {
        vertices: mesh
            .vertices
            .iter()
            .map(|v| Vec3::new(v.x, v.y, v.z))
            .collect(),
        triangles: mesh.triangles.iter().map(|t| t.map(|k| k as u32)).collect(),
    })
}

/// A series of surfaces: one mesh file per frame in `dir`, listed with its time in
/// `surface.pvd` for `.vtu` (written by `sph mesh` and by `sph run --mesh`).
pub(crate) struct SurfaceSeries {
    dir: PathBuf,
    parameters: SurfaceParameters,
    format: MeshFormat,
    entries: Vec<(f64, String)>,
    triangles: usize,
}

impl SurfaceSeries {
    /// A new series in `dir` (created).
    fn create(dir: PathBuf, parameters: SurfaceParameters, format: MeshFormat) -> Result<Self> {
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
        Ok(Self {
            dir,
            parameters,
            format,
            entries: Vec::new(),
            triangles: 0,
        })
    }

    /// `.vtu` surfaces into `dir` with the defaults of `sph mesh` for particles of `spacing`,
    /// continuing after the first `frames` entries of an existing `surface.pvd` (a resumed run).
    pub(crate) fn open(dir: PathBuf, spacing: f32, frames: usize) -> Result<Self> {
        let parameters = SurfaceParameters::defaults(spacing)?;
        let mut series = Self::create(dir, parameters, MeshFormat::Vtu)?;
        let dir = &series.dir;
        let pvd = dir.join("surface.pvd");
        series.entries = if frames > 0 && pvd.is_file() {
            sph_io::read_pvd(&pvd)?
                .into_iter()
                .map(|(t, path)| {
                    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
                    (t, name.unwrap_or_default())
                })
                .collect()
        } else {
            Vec::new()
        };
        series.entries.truncate(frames);
        Ok(series)
    }

    /// Meshes one frame and writes it (and, for `.vtu`, lists it in `surface.pvd`).
    pub(crate) fn write(&mut self, time: f64, positions: &[Vec3]) -> Result<()> {
        let mesh = reconstruct(positions, &self.parameters)?;
        self.triangles += mesh.triangles.len();
        let name = mesh_file_name(self.entries.len(), self.format);
        let path = self.dir.join(&name);
        sph_io::write_mesh(&path, &mesh, self.format)
            .with_context(|| format!("cannot write {}", path.display()))?;
        self.entries.push((time, name));
        if self.format == MeshFormat::Vtu {
            sph_io::write_pvd(&self.dir.join("surface.pvd"), &self.entries)?;
        }
        Ok(())
    }
}

/// The mesh file of frame `k` in `format`.
pub fn mesh_file_name(k: usize, format: MeshFormat) -> String {
    format!("surface_{k:06}.{}", format.extension())
}

pub(crate) fn mesh(args: &MeshArgs) -> Result<ExitCode> {
    let (sources, dir) = discover(&args.input)?;
    if sources.is_empty() {
        bail!("{} holds no frames", args.input.display());
    }
    let out = args.out.clone().unwrap_or_else(|| dir.join("surface"));
    let format: MeshFormat = args.format.into();
    let mut series: Option<SurfaceSeries> = None;
    let start = Instant::now();
    for (k, source) in sources.iter().enumerate() {
        let frame = source.read()?;
        let series = match &mut series {
            Some(series) => series,
            None => {
                let radius = match args.radius {
                    Some(r) => r,
                    None => {
                        0.5 * particle_spacing(&frame.positions).with_context(|| {
                            format!(
                                "cannot tell the particle spacing of {} (give --radius)",
                                source.path.display()
                            )
                        })?
                    }
                };
                let p = SurfaceParameters::new(
                    radius,
                    args.smoothing_length,
                    args.cube_size,
                    args.iso,
                )?;
                series.insert(SurfaceSeries::create(out.clone(), p, format)?)
            }
        };
        series
            .write(source.time.unwrap_or(k as f64), &frame.positions)
            .with_context(|| format!("meshing {}", source.path.display()))?;
    }
    let series = series.expect("at least one frame");
    if !args.quiet {
        let p = series.parameters;
        println!(
            "meshed {} frames in {:.2} s: {} triangles per frame on average, into {}",
            sources.len(),
            start.elapsed().as_secs_f64(),
            series.triangles / sources.len(),
            out.display()
        );
        println!(
            "radius {} m, kernel support {} m, cube size {} m, iso {}",
            p.radius, p.support, p.cube_size, p.iso
        );
    }
    Ok(ExitCode::SUCCESS)
}
