//! Property tests of the scene loader: no input makes `parse` + `build` panic.
//!
//! - arbitrary bytes and strings, and a valid scene with random edits, are parsed and built;
//! - structurally valid scenes with random numbers in every numeric field (zero, negative, huge,
//!   NaN, infinite, or ordinary) either build a sane setup or return a `SceneError`;
//! - a scene asking for 10¹² particles is refused at once, without allocating them.
//!
//! Particle counts are capped (counts up to 4 per axis, spacings ≥ 0.05 for blocks given by their
//! extent, or spacings so small that the particle cap refuses them) so the whole file runs in a
//! few seconds.

use proptest::prelude::*;
use sph_scenes::{MAX_PARTICLES, Overrides};
use std::time::{Duration, Instant};

const VALID: &str = r#"Scene(
    name: "base",
    domain: (min: (0, 0, 0), max: (1, 1, 1)),
    fluid: [(min: (0, 0, 0), counts: (4, 4, 4))],
    particles: (spacing: 0.05),
    material: (rest_density: 1000, eos: Tait(stiffness: 2e5)),
    kernel: (support: 0.1),
    time: (dt: 0.0005, duration: 0.01),
)"#;

/// Parses and builds; on success checks the setup is sane, and that the solver accepts or
/// refuses it without panicking (for small setups).
fn load_and_build(text: &str) {
    let Ok(loaded) = sph_scenes::parse(text, None) else {
        return;
    };
    match loaded.build(&Overrides::default()) {
        Err(e) => assert!(!e.to_string().is_empty()),
        Ok(setup) => {
            assert!(!setup.positions.is_empty());
            assert!(setup.positions.len() as u64 <= MAX_PARTICLES);
            assert_eq!(setup.positions.len(), setup.velocities.len());
            assert!(setup.positions.iter().all(|p| p.is_finite()));
            assert!(setup.config.particle_mass.is_finite() && setup.config.particle_mass > 0.0);
            assert!(setup.output_every >= 1);
            if setup.positions.len() <= 2000 {
                let _ = sph_solver::Simulation::new(
                    setup.config.clone(),
                    setup.positions,
                    setup.velocities,
                );
            }
        }
    }
}

/// Every kind of bad float: zero, negative, NaN, infinite, huge, tiny.
fn bad() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(0.0f32),
        Just(-0.0),
        Just(-1.0),
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(1e30),
        Just(1e-30),
        Just(f32::MAX),
        Just(f32::MIN_POSITIVE),
        -1e3f32..1e3,
    ]
}

/// A value from the sensible range `good`, or now and then a bad one, so that about a third of
/// the generated scenes are valid and the rest fail on some field.
fn num(good: std::ops::Range<f32>) -> impl Strategy<Value = f32> {
    prop_oneof![40 => good, 1 => bad()]
}

fn float(x: f32) -> String {
    // `{:?}` writes NaN, inf, -inf and exponents, all of which RON reads.
    format!("{x:?}")
}

fn vector(good: std::ops::Range<f32>) -> impl Strategy<Value = String> {
    (num(good.clone()), num(good.clone()), num(good))
        .prop_map(|(x, y, z)| format!("({}, {}, {})", float(x), float(y), float(z)))
}

/// `field: value, ` one time in `1 / (1 + weight)`, else nothing.
fn optional<T: std::fmt::Debug + Clone + 'static>(
    field: &'static str,
    value: impl Strategy<Value = T> + 'static,
    show: fn(T) -> String,
) -> impl Strategy<Value = String> {
    proptest::option::weighted(0.3, value)
        .prop_map(move |v| v.map_or(String::new(), |v| format!("{field}: {}, ", show(v))))
}

fn count() -> impl Strategy<Value = u32> {
    prop_oneof![30 => 1u32..=4, 1 => Just(0u32), 1 => Just(u32::MAX)]
}

fn block() -> impl Strategy<Value = String> {
    let counts =
        (count(), count(), count()).prop_map(|(a, b, c)| format!("counts: ({a}, {b}, {c}), "));
    let extent = vector(0.5..0.8).prop_map(|v| format!("max: {v}, "));
    let size = prop_oneof![6 => counts, 3 => extent, 1 => Just(String::new())];
    (
        vector(0.0..0.5),
        size,
        optional("velocity", vector(-2.0..2.0), |v| v),
    )
        .prop_map(|(min, size, velocity)| format!("(min: {min}, {size}{velocity})"))
}

fn scene() -> impl Strategy<Value = String> {
    let domain = proptest::option::weighted(
        0.8,
        (
            vector(-1.0..0.0),
            vector(1.0..3.0),
            num(0.0..1.0),
            num(0.0..1.0),
            any::<bool>(),
        ),
    );
    let fluid = prop_oneof![1 => Just(vec![]), 20 => proptest::collection::vec(block(), 1..=3)];
    let sampling = (num(0.05..0.1), optional("mass", num(0.01..1.0), float));
    let viscosity = (
        optional("viscosity", num(0.0..1.0), float),
        optional("kinematic_viscosity", num(0.0..0.01), float),
    );
    let eos = prop_oneof![
        num(1.0..1e4).prop_map(|k| format!("Linear(stiffness: {})", float(k))),
        (num(1e3..1e5), optional("exponent", num(1.0..7.0), float))
            .prop_map(|(k, e)| format!("Tait(stiffness: {}, {e})", float(k))),
    ];
    let material = (num(500.0..2000.0), viscosity, eos, any::<bool>());
    let time = (
        num(1e-4..1e-2),
        num(0.01..1.0),
        optional("cfl", num(0.1..1.0), float),
        optional("min_dt", num(1e-6..1e-4), float),
        optional("settling", (num(-0.1..1.0), num(-0.01..0.2)), |(d, tau)| {
            format!("(duration: {}, time_constant: {})", float(d), float(tau))
        }),
    );
    let iterations = || prop_oneof![10 => 1u32..6, 1 => Just(0u32), 1 => Just(u32::MAX)];
    let solver = (
        optional("tolerance", num(1e-4..0.1), float),
        optional("divergence_tolerance", num(1e-4..0.1), float),
        optional("min_iterations", iterations(), |v| v.to_string()),
        optional("max_iterations", iterations(), |v| v.to_string()),
        optional("pbf_iterations", iterations(), |v| v.to_string()),
        optional("pbf_relaxation", num(0.0..0.1), float),
        optional("xsph_viscosity", num(0.0..0.1), float),
    );
    let method = prop_oneof![Just("Wcsph"), Just("Pcisph"), Just("Dfsph"), Just("Pbf")];
    let integrator = prop_oneof![
        Just("ForwardEuler"),
        Just("SymplecticEuler"),
        Just("LeapFrog")
    ];
    let rest = (
        num(0.11..0.2),
        vector(-10.0..10.0),
        method,
        integrator,
        optional("every", iterations(), |v| v.to_string()),
    );
    (domain, fluid, sampling, material, time, solver, rest).prop_map(
        |(
            domain,
            fluid,
            (spacing, mass),
            (density, (mu, nu), eos, clamp),
            (dt, duration, cfl, min_dt, settling),
            s,
            (support, gravity, method, integrator, every),
        )| {
            let domain = domain.map_or(String::new(), |(min, max, r, f, walls)| {
                format!(
                    "domain: (min: {min}, max: {max}, restitution: {}, friction: {}, walls: {}),",
                    float(r),
                    float(f),
                    if walls { "DensityMap" } else { "Projection" }
                )
            });
            format!(
                "Scene(name: \"fuzz\", {domain} fluid: [{}], particles: (spacing: {}, {mass}), \
                 material: (rest_density: {}, {mu}{nu}eos: {eos}, clamp_negative_pressure: {clamp}), \
                 kernel: (support: {}), gravity: {gravity}, method: {method}, \
                 solver: ({}{}{}{}{}{}{}), integrator: {integrator}, \
                 time: (dt: {}, duration: {}, {cfl}{min_dt}{settling}), output: ({every}))",
                fluid.join(", "),
                float(spacing),
                float(density),
                float(support),
                s.0,
                s.1,
                s.2,
                s.3,
                s.4,
                s.5,
                s.6,
                float(dt),
                float(duration),
            )
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        load_and_build(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn arbitrary_strings_never_panic(text in "\\PC{0,300}") {
        load_and_build(&text);
    }

    #[test]
    fn edits_of_a_valid_scene_never_panic(
        at in 0usize..VALID.len(),
        cut in 0usize..20,
        insert in "[-0-9a-zA-Z.,:()\\[\\]\" e]{0,8}",
    ) {
        let mut text: Vec<char> = VALID.chars().collect();
        let at = at.min(text.len());
        let end = (at + cut).min(text.len());
        text.splice(at..end, insert.chars());
        load_and_build(&text.into_iter().collect::<String>());
    }

    #[test]
    fn random_numbers_in_a_valid_structure_never_panic(text in scene()) {
        // The text is always well-formed RON of the scene format: it must parse.
        let loaded = sph_scenes::parse(&text, None);
        prop_assert!(loaded.is_ok(), "{text}\n{}", loaded.unwrap_err());
        load_and_build(&text);
    }
}

#[test]
fn a_trillion_particles_are_refused_without_allocating() {
    let text = VALID
        .replace("    domain: (min: (0, 0, 0), max: (1, 1, 1)),\n", "")
        .replace("counts: (4, 4, 4)", "counts: (10000, 10000, 10000)");
    let start = Instant::now();
    let loaded = sph_scenes::parse(&text, None).unwrap();
    assert_eq!(
        loaded.particle_count(&Overrides::default()).unwrap(),
        1_000_000_000_000
    );
    let error = loaded.build(&Overrides::default()).unwrap_err().to_string();
    assert!(error.contains("1000000000000 particles"), "{error}");
    assert!(
        error.contains(&format!("at most {MAX_PARTICLES}")),
        "{error}"
    );
    // Allocating (let alone sampling) 10¹² particles would take far longer than this.
    assert!(
        start.elapsed() < Duration::from_secs(1),
        "{:?}",
        start.elapsed()
    );
    // A spacing override that refines a valid scene past the cap is refused the same way.
    let refined = sph_scenes::parse(VALID, None)
        .unwrap()
        .build(&Overrides {
            spacing: Some(1e-5),
            method: None,
        })
        .unwrap_err()
        .to_string();
    assert!(refined.contains("particles"), "{refined}");
}
