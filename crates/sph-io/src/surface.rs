//! Triangle surface meshes (the water surfaces `sph mesh` reconstructs) and their writers:
//! VTK XML unstructured grids of triangle cells (`.vtu`, which ParaView and meshio read — meshio
//! does not read PolyData `.vtp`), listed in a `.pvd` series, Wavefront `.obj` and ASCII `.ply`
//! (for Blender and other renderers).

use crate::{IoError, write_atomic};
use glam::{DVec3, Vec3};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use vtkio::model::{
    Attributes, ByteOrder, CellType, Cells, DataSet, IOBuffer, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

/// A triangle mesh: vertex positions and triangles as vertex index triples (counter-clockwise
/// seen from outside, so normals point out).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceMesh {
    /// Vertex positions.
    pub vertices: Vec<Vec3>,
    /// Triangles (indices into `vertices`).
    pub triangles: Vec<[u32; 3]>,
}

/// Mesh file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// VTK XML unstructured grid of triangles (`.vtu`), with a `surface.pvd` series.
    Vtu,
    /// Wavefront OBJ (`.obj`).
    Obj,
    /// ASCII PLY (`.ply`).
    Ply,
}

impl MeshFormat {
    /// The file extension (without the dot).
    pub fn extension(self) -> &'static str {
        match self {
            MeshFormat::Vtu => "vtu",
            MeshFormat::Obj => "obj",
            MeshFormat::Ply => "ply",
        }
    }
}

impl SurfaceMesh {
    /// The enclosed volume by the divergence theorem, `Σ (a · (b × c)) / 6` (positive for a closed
    /// mesh with outward normals), in `f64`.
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| self.vertices[k as usize].as_dvec3());
                a.dot(b.cross(c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// True when every edge is shared by exactly two triangles, once in each direction: a closed,
    /// consistently oriented (watertight) surface.
    pub fn is_closed(&self) -> bool {
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let (key, sign) = if a < b { ((a, b), 1) } else { ((b, a), -1) };
                let entry = edges.entry(key).or_insert(0);
                *entry += sign * 1000 + 1; // count in the units, orientation in the thousands
            }
        }
        !self.triangles.is_empty() && edges.values().all(|&v| v == 2)
    }

    /// The vertices' bounding box, `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.vertices.first()?;
        Some(
            self.vertices
                .iter()
                .fold((first, first), |(lo, hi), v| (lo.min(*v), hi.max(*v))),
        )
    }

    /// The total area (m²).
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c]: [DVec3; 3] = t.map(|k| self.vertices[k as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}

/// Writes `mesh` to `path` in `format`, atomically.
pub fn write_mesh(
    path: impl AsRef<Path>,
    mesh: &SurfaceMesh,
    format: MeshFormat,
) -> Result<(), IoError> {
    let path = path.as_ref();
    match format {
        MeshFormat::Vtu => write_vtu_mesh(path, mesh),
        MeshFormat::Obj => write_text(path, &obj_text(mesh)),
        MeshFormat::Ply => write_text(path, &ply_text(mesh)),
    }
}

fn write_text(path: &Path, text: &str) -> Result<(), IoError> {
    write_atomic(path, |out, tmp| {
        out.write_all(text.as_bytes())
            .map_err(|source| IoError::Write {
                path: tmp.to_path_buf(),
                source,
            })
    })
}

fn write_vtu_mesh(path: &Path, mesh: &SurfaceMesh) -> Result<(), IoError> {
    let n = mesh.triangles.len() as u64;
    let piece = UnstructuredGridPiece {
        points: IOBuffer::F32(mesh.vertices.iter().flat_map(|v| v.to_array()).collect()),
        cells: Cells {
            cell_verts: VertexNumbers::XML {
                connectivity: mesh
                    .triangles
                    .iter()
                    .flat_map(|t| t.map(u64::from))
                    .collect(),
                offsets: (1..=n).map(|k| 3 * k).collect(),
            },
            types: vec![CellType::Triangle; mesh.triangles.len()],
        },
        data: Attributes::new(),
    };
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::inline(piece),
        file_path: None,
    };
    write_atomic(path, |out, tmp| {
        vtk.write_xml(&mut *out).map_err(|e| IoError::Encode {
            path: tmp.to_path_buf(),
            message: e.to_string(),
        })
    })
}

fn obj_text(mesh: &SurfaceMesh) -> String {
    let mut s = String::with_capacity(40 * (mesh.vertices.len() + mesh.triangles.len()));
    s.push_str("# water surface written by sph (https://github.com/sph)\n");
    for v in &mesh.vertices {
        s.push_str(&format!("v {} {} {}\n", v.x, v.y, v.z));
    }
    for t in &mesh.triangles {
        s.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    s
}

fn ply_text(mesh: &SurfaceMesh) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\ncomment water surface written by sph\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\nelement face {}\n\
         property list uchar uint vertex_indices\nend_header\n",
        mesh.vertices.len(),
        mesh.triangles.len()
    );
    for v in &mesh.vertices {
        s.push_str(&format!("{} {} {}\n", v.x, v.y, v.z));
    }
    for t in &mesh.triangles {
        s.push_str(&format!("3 {} {} {}\n", t[0], t[1], t[2]));
    }
    s
}

/// Reads back a surface `.vtu` written by [`write_mesh`] (for tests and tools).
pub fn read_surface(path: impl AsRef<Path>) -> Result<SurfaceMesh, IoError> {
    let path = path.as_ref();
    let parse = |message: String| IoError::Parse {
        path: path.to_path_buf(),
        message,
    };
    let vtk = Vtk::import(path).map_err(|e| parse(e.to_string()))?;
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        return Err(parse("not an unstructured grid".into()));
    };
    let piece = pieces
        .into_iter()
        .next()
        .ok_or_else(|| parse("no piece".into()))?
        .into_loaded_piece_data(None)
        .map_err(|e| parse(e.to_string()))?;
    let points: Vec<f32> = piece
        .points
        .cast_into()
        .ok_or_else(|| parse("points are not numbers".into()))?;
    let vertices = points
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect();
    if piece.cells.types.iter().any(|t| *t != CellType::Triangle) {
        return Err(parse("a cell that is not a triangle".into()));
    }
    let (connectivity, _offsets) = piece.cells.cell_verts.into_xml();
    let triangles = connectivity
        .chunks_exact(3)
        .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32])
        .collect();
    Ok(SurfaceMesh {
        vertices,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube, outward triangles.
    fn cube() -> SurfaceMesh {
        let vertices = (0..8)
            .map(|k| Vec3::new((k & 1) as f32, ((k >> 1) & 1) as f32, ((k >> 2) & 1) as f32))
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        SurfaceMesh {
            vertices,
            triangles,
        }
    }

    #[test]
    fn a_cube_is_closed_with_unit_volume_and_six_of_area() {
        let c = cube();
        assert!(c.is_closed());
        assert!((c.volume() - 1.0).abs() < 1e-12);
        assert!((c.area() - 6.0).abs() < 1e-12);
        let mut open = c.clone();
        open.triangles.pop();
        assert!(!open.is_closed());
        let mut flipped = c;
        flipped.triangles[0].swap(0, 1);
        assert!(!flipped.is_closed(), "inconsistent orientation");
    }

    #[test]
    fn meshes_round_trip_through_vtu_and_the_text_formats_list_everything() {
        let dir = std::env::temp_dir().join(format!("sph-io-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let c = cube();
        let path = dir.join("cube.vtu");
        write_mesh(&path, &c, MeshFormat::Vtu).unwrap();
        assert_eq!(read_surface(&path).unwrap(), c);
        let obj = obj_text(&c);
        assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 8);
        assert_eq!(obj.lines().filter(|l| l.starts_with("f ")).count(), 12);
        let ply = ply_text(&c);
        assert!(ply.contains("element vertex 8\n") && ply.contains("element face 12\n"));
        assert_eq!(ply.lines().count(), 10 + 8 + 12);
    }
}
