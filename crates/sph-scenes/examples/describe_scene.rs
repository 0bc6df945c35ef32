//! The scene crate on its own: load a scene file, validate it, and describe what it would
//! simulate, or print the error with its file:line:column.
//! Run: `cargo run -p sph-scenes --example describe_scene -- scenes/dam_break.ron [SPACING]`
fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenes/dam_break.ron".into());
    let spacing = std::env::args().nth(2).and_then(|s| s.parse().ok());
    let result = sph_scenes::load(&path).and_then(|scene| {
        scene.build(&sph_scenes::Overrides {
            spacing,
            ..Default::default()
        })
    });
    match result {
        Ok(setup) => {
            let c = &setup.config;
            println!(
                "{}: {} particles at spacing {} m",
                setup.name,
                setup.positions.len(),
                setup.spacing
            );
            println!(
                "  h = {} m, m = {:.6} kg, ρ0 = {} kg/m³, μ = {} Pa·s",
                c.support_radius, c.particle_mass, c.rest_density, c.viscosity
            );
            println!(
                "  {} with {}, Δt = {} s for {} s, a frame every {} steps",
                c.method.name(),
                c.integrator.name(),
                c.time_step,
                setup.duration,
                setup.output_every
            );
        }
        Err(error) => {
            eprintln!("error: {error}");
            std::process::exit(1);
        }
    }
}
