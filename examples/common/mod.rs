//! What the scene-running examples share: a scene named on the command line, built with the
//! overrides from the environment, and settings read from the environment.
#![allow(dead_code)] // each example reads its own subset

/// Builds `name` (a bundled scene such as `dam_break`, or a `.ron` path) with the overrides
/// `SPACING` and `METHOD` from the environment; prints the scene error and exits 1 if it fails.
pub fn setup_from_env(name: &str) -> sph::scenes::Setup {
    let path = if name.ends_with(".ron") {
        name.to_owned()
    } else {
        format!("{}/scenes/{name}.ron", env!("CARGO_MANIFEST_DIR"))
    };
    let overrides = sph::scenes::Overrides {
        spacing: std::env::var("SPACING").ok().and_then(|v| v.parse().ok()),
        method: std::env::var("METHOD")
            .ok()
            .and_then(|m| sph::solver::Method::from_name(&m)),
    };
    match sph::scenes::load(&path).and_then(|s| s.build(&overrides)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}

/// `WALL_PRESSURE` from the environment: `akinci`, or the extrapolated wall pressure's filter
/// time in seconds (e.g. `0.2`); `None` when unset (the scene's own).
pub fn wall_pressure_from_env() -> Option<sph::solver::WallPressure> {
    let value = std::env::var("WALL_PRESSURE").ok()?;
    Some(if value == "akinci" {
        sph::solver::WallPressure::Akinci
    } else {
        let filter_time = value
            .parse()
            .unwrap_or_else(|_| panic!("WALL_PRESSURE is akinci or seconds, got {value:?}"));
        sph::solver::WallPressure::Extrapolated { filter_time }
    })
}

/// The variable `name` parsed, `None` when unset; panics naming `what` it should be otherwise.
pub fn from_env<T: std::str::FromStr>(name: &str, what: &str) -> Option<T> {
    let value = std::env::var(name).ok()?;
    Some(
        value
            .parse()
            .unwrap_or_else(|_| panic!("{name} is {what}, got {value:?}")),
    )
}
