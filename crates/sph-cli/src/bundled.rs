//! Scenes compiled into the binary, so `sph run dam_break` works from any directory.

/// A scene shipped with `sph`: its short name, its path in the repository and its text.
pub struct BundledScene {
    /// Short name (`dam_break`, `paper/case1_block`).
    pub name: &'static str,
    /// Path relative to the repository root.
    pub path: &'static str,
    /// The RON text.
    pub source: &'static str,
}

macro_rules! bundled {
    ($($name:literal => $path:literal),* $(,)?) => {
        /// Every bundled scene.
        pub const BUNDLED: &[BundledScene] = &[$(BundledScene {
            name: $name,
            path: $path,
            source: include_str!(concat!("../../../", $path)),
        }),*];
    };
}

bundled! {
    "dam_break" => "scenes/dam_break.ron",
    "dam_break_obstacle" => "scenes/dam_break_obstacle.ron",
    "paper/case1_block" => "scenes/paper/case1_block.ron",
    "paper/case2_front_collision" => "scenes/paper/case2_front_collision.ron",
    "paper/case3_side_collision" => "scenes/paper/case3_side_collision.ron",
    "validation/hydrostatic_tank" => "scenes/validation/hydrostatic_tank.ron",
    "validation/martin_moyce" => "scenes/validation/martin_moyce.ron",
    "validation/spheric_test2" => "scenes/validation/spheric_test2.ron",
}

/// The bundled scene with this short name (also accepted without its folder: `case1_block`).
pub fn find(name: &str) -> Option<&'static BundledScene> {
    BUNDLED
        .iter()
        .find(|s| s.name == name || s.name.rsplit('/').next() == Some(name))
}
