//! The Martin & Moyce (1952) surge front with each viscosity model, the table of
//! docs/validation.md ("Viscosity models"): relative RMS of the front against the experiment.
//!
//! Run with `cargo run --release --example martin_moyce -- [SPACINGS] [MODELS] [METHOD]`
//! (defaults `0.02,0.01,0.005` = a/10, a/20, a/40, i.e. 1k, 8k and 64k particles; models
//! `laplacian,laminar,artificial:0.02,artificial:0.1`; `wcsph`). `laplacian` keeps the scene's
//! ν = 1e-4 m²/s, `laminar` uses water's 1e-6 m²/s, `artificial:α` Monaghan's α. One markdown
//! row per run. `FRICTION=f` sets the walls' contact friction (the fraction of tangential speed
//! a particle touching a wall loses per step; the scene has 0), to test how much bed friction
//! could slow the front.

mod common;
#[path = "../tests/common/martin_moyce.rs"]
mod martin_moyce;

use sph::solver::{Method, ViscosityModel};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let spacings: Vec<f32> = args.first().map_or(vec![0.02, 0.01, 0.005], |s| {
        s.split(',')
            .map(|v| v.parse().expect("spacing in m"))
            .collect()
    });
    let models: Vec<String> = args
        .get(1)
        .map_or(
            "laplacian,laminar,artificial:0.02,artificial:0.1",
            String::as_str,
        )
        .split(',')
        .map(str::to_owned)
        .collect();
    let method = args.get(2).map_or(Method::Wcsph, |m| {
        Method::from_name(m).expect("wcsph|pcisph|dfsph|pbf")
    });
    let friction: Option<f32> = common::from_env("FRICTION", "a fraction in [0, 1]");
    let times: Vec<String> = martin_moyce::tabulated()
        .iter()
        .map(|(t, _)| format!("Z(T={t:.2})"))
        .collect();
    println!(
        "| spacing | particles | method | viscosity | ν (m²/s) | RMS | {} | wall s |",
        times.join(" | ")
    );
    println!("|{}", "---|".repeat(7 + times.len()));
    for &spacing in &spacings {
        for model in &models {
            let mut setup = martin_moyce::setup(method, spacing);
            let config = &mut setup.config;
            let sound = config.eos.sound_speed(config.rest_density);
            let (viscosity_model, mu) = match model.as_str() {
                "laplacian" => (ViscosityModel::MuellerLaplacian, config.viscosity),
                "laminar" => (ViscosityModel::Laminar, 1.0e-6 * config.rest_density),
                other => {
                    let alpha: f32 = other
                        .strip_prefix("artificial:")
                        .and_then(|a| a.parse().ok())
                        .expect("laplacian|laminar|artificial:ALPHA");
                    (ViscosityModel::Artificial { alpha }, 0.0)
                }
            };
            config.viscosity_model = viscosity_model;
            if let (Some(friction), Some(container)) = (friction, config.container.as_mut()) {
                container.friction = friction;
            }
            config.viscosity = mu;
            let nu = viscosity_model
                .equivalent_kinematic_viscosity(config.support_radius, sound)
                .unwrap_or(mu / config.rest_density);
            let particles = setup.positions.len();
            let start = std::time::Instant::now();
            let result = martin_moyce::front_rms(setup);
            let wall = start.elapsed().as_secs_f64();
            match result {
                Ok((rms, fronts)) => println!(
                    "| {spacing} | {particles} | {} | {model} | {nu:.2e} | {:.1} % | {} | {wall:.0} |",
                    method.name(),
                    rms * 100.0,
                    fronts
                        .iter()
                        .map(|z| format!("{z:.3}"))
                        .collect::<Vec<_>>()
                        .join(" | ")
                ),
                Err(e) => println!(
                    "| {spacing} | {particles} | {} | {model} | {nu:.2e} | {e} | | {wall:.0} |",
                    method.name()
                ),
            }
        }
    }
}
