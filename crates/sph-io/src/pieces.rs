//! Frames written in pieces: one `.vtu` per process and a `.pvtu` that lists them.
//!
//! A distributed run too big to gather on one process writes frame `i` as
//! `frame_{i:06}/piece_{r:04}.vtu` (each process its own particles, the same layout as
//! [`crate::write_vtu`]) and `frame_{i:06}.pvtu`, VTK's parallel unstructured grid, which
//! names the pieces; `series.pvd` lists the `.pvtu` files. ParaView and VTK's
//! `vtkXMLPUnstructuredGridReader` read the frame as one grid; [`read_pvtu`] reads it back here.

use std::path::{Path, PathBuf};

use crate::{Frame, IoError, OwnedFrame, parse_err, read_to_string, read_vtu, write_atomic};

/// The file of piece `piece` of frame `frame`, relative to the series directory.
pub fn piece_name(frame: usize, piece: usize) -> String {
    format!("frame_{frame:06}/piece_{piece:04}.vtu")
}

/// Writes piece `piece` of frame `frame` into the series directory `dir` (creating the
/// frame's folder), atomically, and returns its path. Each process writes its own; the
/// `.pvtu` naming them all is [`crate::SeriesWriter::write_pieces`]'s.
pub fn write_piece(
    dir: impl AsRef<Path>,
    frame: usize,
    piece: usize,
    content: &Frame<'_>,
) -> Result<PathBuf, IoError> {
    let path = dir.as_ref().join(piece_name(frame, piece));
    if let Some(folder) = path.parent() {
        std::fs::create_dir_all(folder).map_err(|source| IoError::CreateDir {
            path: folder.to_path_buf(),
            source,
        })?;
    }
    crate::write_vtu(&path, content)?;
    Ok(path)
}

/// Writes a `.pvtu` naming `pieces` (file names relative to it) with the point arrays
/// [`crate::write_vtu`] writes, atomically.
pub fn write_pvtu(path: impl AsRef<Path>, pieces: &[String]) -> Result<(), IoError> {
    let mut text = String::from(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n\
         <PUnstructuredGrid GhostLevel=\"0\">\n\
         <PPointData Scalars=\"density\" Vectors=\"velocity\">\n\
         <PDataArray type=\"Float32\" Name=\"velocity\" NumberOfComponents=\"3\"/>\n\
         <PDataArray type=\"Float32\" Name=\"density\"/>\n\
         <PDataArray type=\"Float32\" Name=\"pressure\"/>\n\
         </PPointData>\n\
         <PPoints>\n\
         <PDataArray type=\"Float32\" NumberOfComponents=\"3\"/>\n\
         </PPoints>\n",
    );
    for piece in pieces {
        text.push_str(&format!(
            "<Piece Source=\"{}\"/>\n",
            crate::xml_escape(piece)
        ));
    }
    text.push_str("</PUnstructuredGrid>\n</VTKFile>\n");
    let path = path.as_ref();
    write_atomic(path, |out, tmp| {
        std::io::Write::write_all(out, text.as_bytes()).map_err(|source| IoError::Write {
            path: tmp.to_path_buf(),
            source,
        })
    })
}

/// Reads a `.pvtu` frame: its pieces, each read with [`read_vtu`], concatenated in the order
/// the file lists them. The returned `time` is NaN (the `.pvd` holds it).
pub fn read_pvtu(path: impl AsRef<Path>) -> Result<OwnedFrame, IoError> {
    let path = path.as_ref();
    let text = read_to_string(path)?;
    if !text.contains("<PUnstructuredGrid") {
        return Err(parse_err(
            path,
            "not a parallel unstructured grid (no <PUnstructuredGrid>)",
        ));
    }
    let base = path.parent().unwrap_or_else(|| Path::new(""));
    let mut frame = OwnedFrame {
        time: f64::NAN,
        positions: Vec::new(),
        velocities: Vec::new(),
        densities: Vec::new(),
        pressures: Vec::new(),
    };
    for attrs in crate::element_attributes(path, &text, "Piece")? {
        let source = attrs
            .iter()
            .find(|(k, _)| k == "Source")
            .map(|(_, v)| v)
            .ok_or_else(|| parse_err(path, "a <Piece> element has no `Source` attribute"))?;
        let piece = read_vtu(base.join(source))?;
        frame.positions.extend(piece.positions);
        frame.velocities.extend(piece.velocities);
        frame.densities.extend(piece.densities);
        frame.pressures.extend(piece.pressures);
    }
    Ok(frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn pieces_read_back_as_one_frame_in_their_order() {
        let dir = std::env::temp_dir().join(format!("sph-io-pieces-{}", std::process::id()));
        let part = |offset: f32, n: usize| -> Vec<Vec3> {
            (0..n)
                .map(|i| Vec3::new(offset + i as f32, 0.5, -1.0))
                .collect()
        };
        let pieces = [part(0.0, 3), part(10.0, 0), part(20.0, 2)];
        let mut names = Vec::new();
        for (r, positions) in pieces.iter().enumerate() {
            let n = positions.len();
            let densities: Vec<f32> = (0..n).map(|i| 1000.0 + (r * 10 + i) as f32).collect();
            write_piece(
                &dir,
                7,
                r,
                &Frame {
                    time: 0.5,
                    positions,
                    velocities: &vec![Vec3::X; n],
                    densities: &densities,
                    pressures: &vec![r as f32; n],
                },
            )
            .unwrap();
            names.push(piece_name(7, r));
        }
        let pvtu = dir.join("frame_000007.pvtu");
        write_pvtu(&pvtu, &names).unwrap();

        let frame = read_pvtu(&pvtu).unwrap();
        let expected: Vec<Vec3> = pieces.concat();
        assert_eq!(frame.positions, expected);
        assert_eq!(
            frame.densities,
            vec![1000.0, 1001.0, 1002.0, 1020.0, 1021.0]
        );
        assert_eq!(frame.pressures, vec![0.0, 0.0, 0.0, 2.0, 2.0]);

        std::fs::remove_file(dir.join(piece_name(7, 2))).unwrap();
        let missing = read_pvtu(&pvtu).unwrap_err().to_string();
        assert!(missing.contains("piece_0002.vtu"), "{missing}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
