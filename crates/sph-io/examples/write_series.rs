//! Writes a small VTK series (3 frames of 1000 particles on a 10×10×10 lattice) for checking
//! with external readers, e.g. `python3 scripts/check_vtk_meshio.py OUT_DIR`.
//!
//! Usage: `cargo run -p sph-io --example write_series -- OUT_DIR`

use std::process::ExitCode;

use glam::Vec3;
use sph_io::{Format, Frame, SeriesWriter};

fn main() -> ExitCode {
    let Some(out_dir) = std::env::args_os().nth(1) else {
        eprintln!("usage: write_series OUT_DIR");
        return ExitCode::from(2);
    };
    match run(out_dir.as_ref()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(out_dir: &std::path::Path) -> Result<(), sph_io::IoError> {
    const SIDE: usize = 10;
    const SPACING: f32 = 0.02;
    let base: Vec<Vec3> = (0..SIDE * SIDE * SIDE)
        .map(|i| {
            let (x, y, z) = (i % SIDE, (i / SIDE) % SIDE, i / (SIDE * SIDE));
            Vec3::new(x as f32, y as f32, z as f32) * SPACING
        })
        .collect();

    let mut writer = SeriesWriter::create(out_dir, Format::Vtk)?;
    for step in 0..3 {
        let time = step as f64 * 0.01;
        let velocities: Vec<Vec3> = base
            .iter()
            .map(|p| Vec3::new(0.0, 0.0, -9.81 * time as f32) + 0.1 * Vec3::new(p.y, p.z, p.x))
            .collect();
        let positions: Vec<Vec3> = base
            .iter()
            .zip(&velocities)
            .map(|(p, v)| *p + *v * time as f32)
            .collect();
        let densities: Vec<f32> = positions.iter().map(|p| 1000.0 + 10.0 * p.z).collect();
        let pressures: Vec<f32> = densities.iter().map(|rho| 7.0 * (rho - 1000.0)).collect();
        let path = writer.write_frame(&Frame {
            time,
            positions: &positions,
            velocities: &velocities,
            densities: &densities,
            pressures: &pressures,
        })?;
        println!("wrote {}", path.display());
    }
    if let Some(pvd) = writer.pvd_path() {
        println!("wrote {}", pvd.display());
    }
    Ok(())
}
