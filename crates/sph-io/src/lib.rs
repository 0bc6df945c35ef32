//! Particle frame writers and readers for SPH output.
//!
//! `sph-io` turns a snapshot of particle state (a [`Frame`]: time, positions, velocities,
//! densities, pressures) into files on disk, and reads them back:
//!
//! - **VTK XML** ([`Format::Vtk`]): one `.vtu` unstructured grid per frame, each particle a
//!   `Vertex` cell, with point data `velocity` (3 × f32), `density` and `pressure` (f32), plus a
//!   `series.pvd` ParaView collection listing every frame with its time. ParaView, VTK and meshio
//!   read these files.
//! - **CSV** ([`Format::Csv`]): one `.csv` per frame with the header
//!   `x,y,z,vx,vy,vz,density,pressure`, floats in shortest round-trip form (bit-exact on reading).
//!
//! The main entry point is [`SeriesWriter`]: create it on a directory, then call
//! [`SeriesWriter::write_frame`] once per output step. Every file is written atomically (temporary
//! file in the same directory, `sync_all`, rename), so a series on disk is valid after every
//! frame, even if the process is killed mid-write. [`read_vtu`], [`read_csv`], [`read_pvd`] and
//! [`read_series`] read the files back.
//!
//! - **Pieces** ([`write_piece`], [`SeriesWriter::write_pieces`], [`read_pvtu`]): a frame of a
//!   distributed run as one `.vtu` per process and a `.pvtu` naming them.
//!
//! - **Probes** ([`ProbeWriter`]): one `probes.csv` time series of gauges and sensors, `t_s` then
//!   one column per probe value, appended row by row as a run goes; [`read_probes`] reads it.
//!
//! - **Surfaces** ([`SurfaceMesh`], [`write_mesh`]): triangle meshes as `.vtu`, `.obj` or `.ply`.
//!
//! What it is not: it knows nothing about scenes, solvers or units, never decides *when* to write,
//! and is not a general VTK library (it writes exactly one layout and reads that layout back).
//! All failures are reported as [`IoError`] values naming the path involved; nothing panics on
//! bad input or a failing file system.
//!
//! # Example
//!
//! ```
//! use glam::Vec3;
//! use sph_io::{Format, Frame, SeriesWriter, read_pvd, read_vtu};
//!
//! let dir = std::env::temp_dir().join(format!("sph-io-doc-{}", std::process::id()));
//! let mut writer = SeriesWriter::create(&dir, Format::Vtk)?;
//!
//! let positions = vec![Vec3::ZERO, Vec3::new(0.1, 0.0, 0.0)];
//! let velocities = vec![Vec3::ZERO; 2];
//! let densities = vec![1000.0_f32; 2];
//! let pressures = vec![0.0_f32; 2];
//! for step in 0..3 {
//!     let frame = Frame {
//!         time: step as f64 * 0.01,
//!         positions: &positions,
//!         velocities: &velocities,
//!         densities: &densities,
//!         pressures: &pressures,
//!     };
//!     writer.write_frame(&frame)?;
//! }
//!
//! let series = read_pvd(writer.pvd_path().expect("VTK series have a .pvd"))?;
//! assert_eq!(series.len(), 3);
//! assert_eq!(series[2].0, 0.02);
//! let last = read_vtu(&series[2].1)?;
//! assert_eq!(last.positions, positions);
//!
//! std::fs::remove_dir_all(&dir).ok();
//! # Ok::<(), sph_io::IoError>(())
//! ```

#![warn(missing_docs)]

mod pieces;
mod probes;
mod surface;

pub use pieces::{piece_name, read_pvtu, write_piece, write_pvtu};
pub use probes::{PROBES_FILE_NAME, ProbeSeries, ProbeWriter, read_probes};
pub use surface::{MeshFormat, SurfaceMesh, read_surface, write_mesh};

use std::fmt;
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use glam::Vec3;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, ElementType, IOBuffer,
    Piece, ScalarType, UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};

/// The header line of every CSV frame file.
pub const CSV_HEADER: &str = "x,y,z,vx,vy,vz,density,pressure";

/// File name of the ParaView collection written next to VTK frames.
pub const PVD_FILE_NAME: &str = "series.pvd";

/// Errors from writing or reading particle frames. Every variant names the path involved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The output directory could not be created.
    #[error("could not create output directory {}: {source}", path.display())]
    CreateDir {
        /// Directory that was being created.
        path: PathBuf,
        /// Underlying OS error.
        source: std::io::Error,
    },
    /// The output directory exists but a file could not be created in it.
    #[error("output directory {} is not writable: {source}", path.display())]
    NotWritable {
        /// Directory that was probed.
        path: PathBuf,
        /// Underlying OS error.
        source: std::io::Error,
    },
    /// Writing, flushing or syncing a (temporary) file failed.
    #[error("could not write {}: {source}", path.display())]
    Write {
        /// File being written (the temporary file when writing atomically).
        path: PathBuf,
        /// Underlying OS error.
        source: std::io::Error,
    },
    /// Renaming the finished temporary file over its target failed.
    #[error("could not rename {} to {}: {source}", from.display(), to.display())]
    Rename {
        /// Temporary file.
        from: PathBuf,
        /// Target file.
        to: PathBuf,
        /// Underlying OS error.
        source: std::io::Error,
    },
    /// vtkio could not encode a frame.
    #[error("could not encode VTK data for {}: {message}", path.display())]
    Encode {
        /// Target file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A file could not be read.
    #[error("could not read {}: {source}", path.display())]
    Read {
        /// File being read.
        path: PathBuf,
        /// Underlying OS error.
        source: std::io::Error,
    },
    /// A file was read but its content is not what this crate writes.
    #[error("could not parse {}: {message}", path.display())]
    Parse {
        /// File being parsed.
        path: PathBuf,
        /// What is wrong with it (with a line number where that applies).
        message: String,
    },
    /// The slices of a [`Frame`] do not all have the same length.
    #[error("frame field `{field}` has {got} entries but positions has {expected}")]
    LengthMismatch {
        /// Name of the offending field (`velocities`, `densities` or `pressures`).
        field: &'static str,
        /// Number of positions.
        expected: usize,
        /// Length of the offending field.
        got: usize,
    },
    /// The frame time is NaN or infinite, which a `.pvd` collection cannot represent.
    #[error("frame time {time} is not finite and cannot be written to {}", path.display())]
    NonFiniteTime {
        /// The offending time.
        time: f64,
        /// Series directory or target file.
        path: PathBuf,
    },
}

/// A borrowed view of one output frame. All slices must have the same length (one entry per
/// particle); a mismatch is reported as [`IoError::LengthMismatch`] by the writers.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    /// Simulation time of the frame.
    pub time: f64,
    /// Particle positions.
    pub positions: &'a [Vec3],
    /// Particle velocities.
    pub velocities: &'a [Vec3],
    /// Particle densities.
    pub densities: &'a [f32],
    /// Particle pressures.
    pub pressures: &'a [f32],
}

impl Frame<'_> {
    /// Checks that all slices have the same length and returns the number of particles.
    pub fn particle_count(&self) -> Result<usize, IoError> {
        let n = self.positions.len();
        let check = |field: &'static str, got: usize| {
            if got == n {
                Ok(())
            } else {
                Err(IoError::LengthMismatch {
                    field,
                    expected: n,
                    got,
                })
            }
        };
        check("velocities", self.velocities.len())?;
        check("densities", self.densities.len())?;
        check("pressures", self.pressures.len())?;
        Ok(n)
    }
}

/// An owned frame, as returned by the readers.
///
/// Files do not always carry the time: [`read_vtu`] and [`read_csv`] return `time = NaN`
/// (the time lives in the `.pvd` collection; [`read_series`] fills it in from there).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OwnedFrame {
    /// Simulation time of the frame (NaN when the file did not store it).
    pub time: f64,
    /// Particle positions.
    pub positions: Vec<Vec3>,
    /// Particle velocities.
    pub velocities: Vec<Vec3>,
    /// Particle densities.
    pub densities: Vec<f32>,
    /// Particle pressures.
    pub pressures: Vec<f32>,
}

impl OwnedFrame {
    /// Borrows this frame as a [`Frame`] view, e.g. to write it again.
    pub fn as_frame(&self) -> Frame<'_> {
        Frame {
            time: self.time,
            positions: &self.positions,
            velocities: &self.velocities,
            densities: &self.densities,
            pressures: &self.pressures,
        }
    }

    /// Number of particles (length of `positions`).
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the frame holds no particles.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// Output file format of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// VTK XML unstructured grid (`.vtu`) per frame plus a `series.pvd` collection.
    Vtk,
    /// Plain CSV (`.csv`) per frame.
    Csv,
}

impl Format {
    /// File extension of frame files in this format, without the dot (`vtu` or `csv`).
    pub fn extension(self) -> &'static str {
        match self {
            Format::Vtk => "vtu",
            Format::Csv => "csv",
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Vtk => "vtk",
            Format::Csv => "csv",
        })
    }
}

/// Error returned when parsing an unknown [`Format`] name.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown output format {0:?}: expected \"vtk\" or \"csv\"")]
pub struct ParseFormatError(pub String);

impl FromStr for Format {
    type Err = ParseFormatError;

    /// Parses `vtk` or `csv` (ASCII case-insensitive).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("vtk") {
            Ok(Format::Vtk)
        } else if s.eq_ignore_ascii_case("csv") {
            Ok(Format::Csv)
        } else {
            Err(ParseFormatError(s.to_owned()))
        }
    }
}

/// Writes a numbered series of frames into one directory.
///
/// Frame `i` goes to `frame_{i:06}.vtu` or `frame_{i:06}.csv`. For [`Format::Vtk`] the
/// `series.pvd` collection is rewritten after every frame, so the series is valid at all times.
///
/// [`SeriesWriter::create`] starts at index 0 ([`SeriesWriter::resume`] continues a series):
/// files of an earlier series in the same directory are overwritten as new frames are written,
/// and higher-numbered leftovers are not removed (the `.pvd` only lists the frames of this
/// writer).
///
/// If a write fails, the frame index does not advance; writing again retries the same index.
#[derive(Debug)]
pub struct SeriesWriter {
    dir: PathBuf,
    format: Format,
    /// `(time, file name)` of every frame written so far.
    entries: Vec<(f64, String)>,
}

impl SeriesWriter {
    /// Creates `dir` (and its parents) if needed and checks that files can be created in it.
    pub fn create(dir: impl AsRef<Path>, format: Format) -> Result<Self, IoError> {
        let dir = dir.as_ref().to_path_buf();
        fs::create_dir_all(&dir).map_err(|source| IoError::CreateDir {
            path: dir.clone(),
            source,
        })?;
        let probe = dir.join(format!(".sph-io-probe-{}.tmp", std::process::id()));
        match File::create(&probe) {
            Ok(file) => {
                drop(file);
                fs::remove_file(&probe).map_err(|source| IoError::NotWritable {
                    path: dir.clone(),
                    source,
                })?;
            }
            Err(source) => {
                return Err(IoError::NotWritable { path: dir, source });
            }
        }
        Ok(SeriesWriter {
            dir,
            format,
            entries: Vec::new(),
        })
    }

    /// Continues the series in `dir` after its first `frames` frames (a resumed run): the next
    /// frame written is number `frames`, and the `.pvd` keeps the first `frames` entries of the
    /// existing one (later entries, from a run killed after its last checkpoint, are dropped and
    /// their files overwritten). For CSV, the first `frames` frame files must exist.
    pub fn resume(dir: impl AsRef<Path>, format: Format, frames: usize) -> Result<Self, IoError> {
        let mut writer = Self::create(dir, format)?;
        let listed: Vec<(f64, String)> = match format {
            Format::Vtk if frames == 0 => Vec::new(),
            Format::Vtk => {
                let pvd = writer.dir.join(PVD_FILE_NAME);
                read_pvd(&pvd)?
                    .into_iter()
                    .map(|(time, path)| {
                        let name = path
                            .file_name()
                            .map(|n| n.to_string_lossy().into_owned())
                            .unwrap_or_default();
                        (time, name)
                    })
                    .collect()
            }
            Format::Csv => (0..frames)
                .map(|i| (f64::NAN, format!("frame_{i:06}.csv")))
                .filter(|(_, name)| writer.dir.join(name).is_file())
                .collect(),
        };
        if listed.len() < frames {
            return Err(IoError::Parse {
                path: writer.dir.join(match format {
                    Format::Vtk => PVD_FILE_NAME,
                    Format::Csv => "frame_*.csv",
                }),
                message: format!(
                    "the series has {} frames, the resumed run expects at least {frames}",
                    listed.len()
                ),
            });
        }
        writer.entries = listed.into_iter().take(frames).collect();
        Ok(writer)
    }

    /// Writes the next frame and returns the path of its file. For VTK, also rewrites the
    /// `series.pvd` collection.
    pub fn write_frame(&mut self, frame: &Frame<'_>) -> Result<PathBuf, IoError> {
        frame.particle_count()?;
        let index = self.entries.len();
        let name = format!("frame_{index:06}.{}", self.format.extension());
        let path = self.dir.join(&name);
        match self.format {
            Format::Csv => write_csv(&path, frame)?,
            Format::Vtk => {
                if !frame.time.is_finite() {
                    return Err(IoError::NonFiniteTime {
                        time: frame.time,
                        path,
                    });
                }
                write_vtu(&path, frame)?;
                self.entries.push((frame.time, name));
                let pvd = self.dir.join(PVD_FILE_NAME);
                if let Err(e) = write_pvd(&pvd, &self.entries) {
                    self.entries.pop();
                    return Err(e);
                }
                return Ok(path);
            }
        }
        self.entries.push((frame.time, name));
        Ok(path)
    }

    /// Writes the next frame as the `.pvtu` naming `pieces` pieces
    /// ([`piece_name`]`(frame, 0..pieces)`, which their processes wrote with [`write_piece`]
    /// first) and rewrites the `series.pvd` to list it; returns the `.pvtu`'s path. VTK only.
    pub fn write_pieces(&mut self, time: f64, pieces: usize) -> Result<PathBuf, IoError> {
        let index = self.entries.len();
        let name = format!("frame_{index:06}.pvtu");
        let path = self.dir.join(&name);
        if self.format != Format::Vtk {
            return Err(IoError::Encode {
                path,
                message: "frames in pieces are VTK files; CSV series are written whole".into(),
            });
        }
        if !time.is_finite() {
            return Err(IoError::NonFiniteTime { time, path });
        }
        let names: Vec<String> = (0..pieces).map(|r| piece_name(index, r)).collect();
        write_pvtu(&path, &names)?;
        self.entries.push((time, name));
        if let Err(e) = write_pvd(&self.dir.join(PVD_FILE_NAME), &self.entries) {
            self.entries.pop();
            return Err(e);
        }
        Ok(path)
    }

    /// Number of frames written successfully so far.
    pub fn frames_written(&self) -> usize {
        self.entries.len()
    }

    /// The output directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The output format.
    pub fn format(&self) -> Format {
        self.format
    }

    /// Path of the `series.pvd` collection (`Some` for [`Format::Vtk`], `None` for CSV). The file
    /// exists once the first frame has been written.
    pub fn pvd_path(&self) -> Option<PathBuf> {
        match self.format {
            Format::Vtk => Some(self.dir.join(PVD_FILE_NAME)),
            Format::Csv => None,
        }
    }
}

/// Writes `path` atomically: `fill` writes the content into a temporary file next to it, which is
/// then flushed, synced and renamed over `path`. The temporary file is removed on any error.
fn write_atomic<F>(path: &Path, fill: F) -> Result<(), IoError>
where
    F: FnOnce(&mut BufWriter<File>, &Path) -> Result<(), IoError>,
{
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let file_name = path.file_name().ok_or_else(|| IoError::Write {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name"),
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(".tmp");
    let tmp = dir.join(tmp_name);

    let result = (|| {
        let file = File::create(&tmp).map_err(|source| IoError::Write {
            path: tmp.clone(),
            source,
        })?;
        let mut out = BufWriter::new(file);
        fill(&mut out, &tmp)?;
        let write_err = |source| IoError::Write {
            path: tmp.clone(),
            source,
        };
        let file = out.into_inner().map_err(|e| write_err(e.into_error()))?;
        file.sync_all().map_err(write_err)?;
        drop(file);
        fs::rename(&tmp, path).map_err(|source| IoError::Rename {
            from: tmp.clone(),
            to: path.to_path_buf(),
            source,
        })
    })();

    match result {
        Ok(()) => {
            // Best effort: make the rename itself durable. Failure here does not lose data
            // already written, so it is not reported.
            #[cfg(unix)]
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
            Ok(())
        }
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Writes `bytes` to `path` atomically (temporary file, sync, rename): readers see the old file or
/// the whole new one, never a part. For small side files such as run summaries.
pub fn write_bytes_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic(path.as_ref(), |out, tmp| {
        out.write_all(bytes).map_err(|source| IoError::Write {
            path: tmp.to_path_buf(),
            source,
        })
    })
}

/// Writes one frame as a VTK XML unstructured grid (`.vtu`), atomically.
///
/// Each particle is a `Vertex` cell; point data arrays are `velocity` (3 components), `density`
/// and `pressure` (1 component), all f32, uncompressed inline base64. The time is not stored in
/// the file (vtkio 0.7.0-rc2 does not write XML `FieldData`); it goes into the `.pvd`.
pub fn write_vtu(path: impl AsRef<Path>, frame: &Frame<'_>) -> Result<(), IoError> {
    let path = path.as_ref();
    let n = frame.particle_count()?;
    if u32::try_from(n).is_err() {
        return Err(IoError::Encode {
            path: path.to_path_buf(),
            message: format!("{n} particles exceed the u32 point count a .vtu piece can hold"),
        });
    }
    let vtk = build_vtk(frame, n);
    write_atomic(path, |out, tmp| {
        vtk.write_xml(&mut *out).map_err(|e| IoError::Encode {
            path: tmp.to_path_buf(),
            message: e.to_string(),
        })
    })
}

fn flatten(v: &[Vec3]) -> Vec<f32> {
    v.iter().flat_map(|p| p.to_array()).collect()
}

fn build_vtk(frame: &Frame<'_>, n: usize) -> Vtk {
    let n64 = n as u64;
    let piece = UnstructuredGridPiece {
        points: IOBuffer::F32(flatten(frame.positions)),
        cells: Cells {
            cell_verts: VertexNumbers::XML {
                connectivity: (0..n64).collect(),
                offsets: (1..=n64).collect(),
            },
            types: vec![CellType::Vertex; n],
        },
        data: Attributes {
            point: vec![
                Attribute::DataArray(DataArray {
                    name: "velocity".to_owned(),
                    elem: ElementType::Vectors,
                    data: IOBuffer::F32(flatten(frame.velocities)),
                }),
                Attribute::DataArray(DataArray {
                    name: "density".to_owned(),
                    elem: ElementType::Scalars {
                        num_comp: 1,
                        lookup_table: None,
                    },
                    data: IOBuffer::F32(frame.densities.to_vec()),
                }),
                Attribute::DataArray(DataArray {
                    name: "pressure".to_owned(),
                    elem: ElementType::Generic(1),
                    data: IOBuffer::F32(frame.pressures.to_vec()),
                }),
            ],
            cell: Vec::new(),
        },
    };
    Vtk {
        version: Version::new_xml(1, 0),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::inline(piece),
        file_path: None,
    }
}

/// Writes one frame as CSV (header [`CSV_HEADER`], one row per particle), atomically.
///
/// Floats use Rust's shortest round-trip formatting, so [`read_csv`] gives back the exact bits.
/// The time is not stored in the file.
pub fn write_csv(path: impl AsRef<Path>, frame: &Frame<'_>) -> Result<(), IoError> {
    let path = path.as_ref();
    let n = frame.particle_count()?;
    write_atomic(path, |out, tmp| {
        let io = |source| IoError::Write {
            path: tmp.to_path_buf(),
            source,
        };
        writeln!(out, "{CSV_HEADER}").map_err(io)?;
        for i in 0..n {
            let p = frame.positions[i];
            let v = frame.velocities[i];
            writeln!(
                out,
                "{},{},{},{},{},{},{},{}",
                p.x, p.y, p.z, v.x, v.y, v.z, frame.densities[i], frame.pressures[i]
            )
            .map_err(io)?;
        }
        Ok(())
    })
}

/// Writes a ParaView `.pvd` collection listing `entries` (`(time, file name relative to the
/// collection)`), atomically: the series file of any set of frames (particles or surfaces).
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> Result<(), IoError> {
    let mut text = String::from(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n\
         <Collection>\n",
    );
    for (time, file) in entries {
        // `{}` on f64 is the shortest representation that round-trips exactly.
        text.push_str(&format!(
            "<DataSet timestep=\"{time}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
            xml_escape(file)
        ));
    }
    text.push_str("</Collection>\n</VTKFile>\n");
    write_atomic(path, |out, tmp| {
        out.write_all(text.as_bytes())
            .map_err(|source| IoError::Write {
                path: tmp.to_path_buf(),
                source,
            })
    })
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

fn xml_unescape(s: &str) -> Option<String> {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let end = rest[i..].find(';')? + i;
        let entity = &rest[i + 1..end];
        let c = match entity {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let code = if let Some(hex) = entity.strip_prefix("#x") {
                    u32::from_str_radix(hex, 16).ok()?
                } else {
                    entity.strip_prefix('#')?.parse().ok()?
                };
                char::from_u32(code)?
            }
        };
        out.push(c);
        rest = &rest[end + 1..];
    }
    out.push_str(rest);
    Some(out)
}

fn read_to_string(path: &Path) -> Result<String, IoError> {
    fs::read_to_string(path).map_err(|source| IoError::Read {
        path: path.to_path_buf(),
        source,
    })
}

fn parse_err(path: &Path, message: impl Into<String>) -> IoError {
    IoError::Parse {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads a `.vtu` frame written by [`write_vtu`] (or any serial unstructured grid with f32/f64
/// points and point data arrays `velocity` (3 components), `density` and `pressure`).
///
/// The returned `time` is NaN: the time is stored in the `.pvd`, not in the frame file.
///
/// vtkio can panic on some malformed inputs; that panic is caught and reported as
/// [`IoError::Parse`] (when built with `panic = "unwind"`, the default).
pub fn read_vtu(path: impl AsRef<Path>) -> Result<OwnedFrame, IoError> {
    let path = path.as_ref();
    let bytes = fs::read(path).map_err(|source| IoError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        Vtk::parse_xml(bytes.as_slice())
    }))
    .map_err(|_| parse_err(path, "the VTK XML parser panicked on this file"))?
    .map_err(|e| parse_err(path, format!("not a readable VTK XML file ({e})")))?;

    let piece = match parsed.data {
        DataSet::UnstructuredGrid { pieces, .. } => match pieces.into_iter().next() {
            Some(Piece::Inline(p)) => *p,
            Some(_) => {
                return Err(parse_err(
                    path,
                    "the unstructured grid piece is not stored inline",
                ));
            }
            None => return Err(parse_err(path, "the unstructured grid has no piece")),
        },
        _ => return Err(parse_err(path, "the file is not an UnstructuredGrid")),
    };

    let n = piece.num_points();
    let coords = buffer_to_f32(piece.points)
        .ok_or_else(|| parse_err(path, "points are not floating-point numbers"))?;
    if coords.len() != 3 * n {
        return Err(parse_err(
            path,
            "points array length is not a multiple of 3",
        ));
    }
    let positions = to_vec3(&coords);

    let mut velocities = None;
    let mut densities = None;
    let mut pressures = None;
    for attr in piece.data.point {
        if let Attribute::DataArray(DataArray { name, elem, data }) = attr {
            let slot = match name.as_str() {
                "velocity" => &mut velocities,
                "density" => &mut densities,
                "pressure" => &mut pressures,
                _ => continue,
            };
            let comps = elem.num_comp() as usize;
            let values = buffer_to_f32(data).ok_or_else(|| {
                parse_err(path, format!("point array `{name}` is not floating-point"))
            })?;
            *slot = Some((name, comps, values));
        }
    }
    let take = |slot: Option<(String, usize, Vec<f32>)>, field: &str, comps: usize| {
        let (_, got_comps, values) =
            slot.ok_or_else(|| parse_err(path, format!("point array `{field}` is missing")))?;
        if got_comps != comps || values.len() != comps * n {
            return Err(parse_err(
                path,
                format!(
                    "point array `{field}` has {} values in {got_comps} components, \
                     expected {n} points of {comps} components",
                    values.len()
                ),
            ));
        }
        Ok(values)
    };
    let velocities = to_vec3(&take(velocities, "velocity", 3)?);
    let densities = take(densities, "density", 1)?;
    let pressures = take(pressures, "pressure", 1)?;

    Ok(OwnedFrame {
        time: f64::NAN,
        positions,
        velocities,
        densities,
        pressures,
    })
}

fn buffer_to_f32(buf: IOBuffer) -> Option<Vec<f32>> {
    match buf.scalar_type() {
        ScalarType::F32 => buf.into_vec::<f32>(),
        ScalarType::F64 => buf.cast_into::<f32>(),
        _ => None,
    }
}

fn to_vec3(flat: &[f32]) -> Vec<Vec3> {
    flat.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect()
}

/// Reads a CSV frame written by [`write_csv`]. The header must be exactly [`CSV_HEADER`].
///
/// The returned `time` is NaN: CSV frames do not store the time.
pub fn read_csv(path: impl AsRef<Path>) -> Result<OwnedFrame, IoError> {
    let path = path.as_ref();
    let text = read_to_string(path)?;
    let mut lines = text.lines();
    match lines.next() {
        Some(h) if h.trim_end_matches('\r') == CSV_HEADER => {}
        Some(h) => {
            return Err(parse_err(
                path,
                format!("line 1: expected header `{CSV_HEADER}`, found `{h}`"),
            ));
        }
        None => return Err(parse_err(path, "the file is empty (no header line)")),
    }
    let mut frame = OwnedFrame {
        time: f64::NAN,
        ..OwnedFrame::default()
    };
    for (i, line) in lines.enumerate() {
        let line_no = i + 2;
        let line = line.trim_end_matches('\r');
        if line.is_empty() {
            continue;
        }
        let mut values = [0.0_f32; 8];
        let mut fields = line.split(',');
        for (k, slot) in values.iter_mut().enumerate() {
            let field = fields.next().ok_or_else(|| {
                parse_err(
                    path,
                    format!("line {line_no}: expected 8 fields, found {k}"),
                )
            })?;
            *slot = field.trim().parse().map_err(|_| {
                parse_err(path, format!("line {line_no}: `{field}` is not a number"))
            })?;
        }
        if fields.next().is_some() {
            return Err(parse_err(
                path,
                format!("line {line_no}: more than 8 fields"),
            ));
        }
        let [x, y, z, vx, vy, vz, rho, p] = values;
        frame.positions.push(Vec3::new(x, y, z));
        frame.velocities.push(Vec3::new(vx, vy, vz));
        frame.densities.push(rho);
        frame.pressures.push(p);
    }
    Ok(frame)
}

/// Reads a `.pvd` collection and returns `(time, path)` for every `DataSet` entry, in file order.
/// Relative file names are resolved against the directory holding the `.pvd`.
///
/// This is a small parser for the collections [`SeriesWriter`] writes (and ones like them), not a
/// general XML parser.
pub fn read_pvd(path: impl AsRef<Path>) -> Result<Vec<(f64, PathBuf)>, IoError> {
    let path = path.as_ref();
    let text = read_to_string(path)?;
    if !text.contains("<VTKFile") || !text.contains("<Collection") {
        return Err(parse_err(
            path,
            "not a VTK collection (no <VTKFile> with a <Collection>)",
        ));
    }
    let base = path.parent().unwrap_or_else(|| Path::new(""));
    let mut out = Vec::new();
    for attrs in element_attributes(path, &text, "DataSet")? {
        let get = |key: &str| {
            attrs
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.as_str())
                .ok_or_else(|| {
                    parse_err(
                        path,
                        format!("a <DataSet> element has no `{key}` attribute"),
                    )
                })
        };
        let ts = get("timestep")?;
        let time: f64 = ts
            .trim()
            .parse()
            .map_err(|_| parse_err(path, format!("timestep `{ts}` is not a number")))?;
        out.push((time, base.join(get("file")?)));
    }
    Ok(out)
}

/// The attributes of every `<tag …>` element of `text`, in order (`path` names the file in
/// errors). A small scanner for the files this crate writes, not a general XML parser.
fn element_attributes(
    path: &Path,
    text: &str,
    tag: &str,
) -> Result<Vec<Vec<(String, String)>>, IoError> {
    let open = format!("<{tag}");
    let mut elements = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find(&open) {
        let after = &rest[start + open.len()..];
        let end = after
            .find('>')
            .ok_or_else(|| parse_err(path, format!("unterminated <{tag}> element")))?;
        let attrs = parse_attributes(after[..end].trim_end_matches('/'))
            .ok_or_else(|| parse_err(path, format!("malformed attributes in a <{tag}> element")))?;
        elements.push(attrs);
        rest = &after[end..];
    }
    Ok(elements)
}

/// Parses `key="value" key2='value2'` pairs; `None` on malformed input.
fn parse_attributes(s: &str) -> Option<Vec<(String, String)>> {
    let mut out = Vec::new();
    let mut rest = s.trim_start();
    while !rest.is_empty() {
        let eq = rest.find('=')?;
        let key = rest[..eq].trim();
        if key.is_empty() || key.contains(char::is_whitespace) {
            return None;
        }
        let after = rest[eq + 1..].trim_start();
        let quote = after.chars().next().filter(|c| *c == '"' || *c == '\'')?;
        let close = after[1..].find(quote)? + 1;
        out.push((key.to_owned(), xml_unescape(&after[1..close])?));
        rest = after[close + 1..].trim_start();
    }
    Some(out)
}

/// Reads a whole VTK series: every frame named by the `.pvd` at `pvd_path` (`.vtu`, or `.pvtu`
/// in pieces), with its time taken from the collection.
pub fn read_series(pvd_path: impl AsRef<Path>) -> Result<Vec<OwnedFrame>, IoError> {
    read_pvd(pvd_path)?
        .into_iter()
        .map(|(time, file)| {
            let mut frame = if file.extension().is_some_and(|e| e == "pvtu") {
                read_pvtu(&file)?
            } else {
                read_vtu(&file)?
            };
            frame.time = time;
            Ok(frame)
        })
        .collect()
}
