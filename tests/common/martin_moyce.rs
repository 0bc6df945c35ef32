//! The Martin & Moyce (1952) surge-front comparison shared by `tests/validation.rs` and
//! `examples/martin_moyce.rs`: the scene `validation/martin_moyce` run to the experiment's last
//! tabulated time, its front against the tabulated one.
#![allow(dead_code)] // each includer reads its own subset

use sph::scenes::{Overrides, Setup};
use sph::solver::{Method, Simulation};
use std::path::PathBuf;

const G: f64 = 9.81;
/// The column's width a (m).
const A: f64 = 0.2;

/// The tabulated Martin & Moyce (1952) surge front: (T, Z) with T = t √(2g/a), Z = front/a.
pub fn tabulated() -> Vec<(f64, f64)> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/martin_moyce_1952.csv");
    let text = std::fs::read_to_string(path).expect("data file");
    text.lines()
        .filter(|l| l.starts_with("tabulated,"))
        .map(|l| {
            let mut f = l
                .split(',')
                .skip(1)
                .map(|v| v.parse::<f64>().expect("number"));
            (f.next().unwrap(), f.next().unwrap())
        })
        .collect()
}

/// The scene at `spacing` with `method`, for the caller to adjust before [`front_rms`].
pub fn setup(method: Method, spacing: f32) -> Setup {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/validation/martin_moyce.ron");
    sph::scenes::load(path)
        .expect("bundled scene parses")
        .build(&Overrides {
            spacing: Some(spacing),
            method: Some(method),
        })
        .expect("bundled scene is valid")
}

/// Runs `setup` and returns the relative RMS deviation of the surge front from the tabulated
/// experiment and the front at each tabulated time (Z), the front read by
/// `sph::solver::diagnostics::surge_front` (the 99.8th percentile of x, so spray does not
/// count, plus half a spacing: the particle centre lies half a spacing inside the fluid's edge;
/// `cargo xtask accuracy` reads it the same way). `Err` carries a blow-up.
pub fn front_rms(setup: Setup) -> Result<(f64, Vec<f64>), String> {
    let spacing = setup.spacing;
    let mut sim = Simulation::new(setup.config, setup.positions, setup.velocities)
        .map_err(|e| e.to_string())?;
    let time_scale = (2.0 * G / A).sqrt();
    let mut squared = 0.0;
    let mut fronts = Vec::new();
    let data = tabulated();
    for &(t_nondim, z_exp) in &data {
        let t = t_nondim / time_scale;
        while sim.time() < t - 1e-12 {
            sim.step().map_err(|e| e.to_string())?;
        }
        let front = sph::solver::diagnostics::surge_front(&sim.particles().positions, spacing)
            .expect("particles");
        let z = front / A;
        fronts.push(z);
        squared += ((z - z_exp) / z_exp).powi(2);
    }
    Ok(((squared / data.len() as f64).sqrt(), fronts))
}
