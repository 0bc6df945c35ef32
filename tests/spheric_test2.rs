//! SPHERIC Test 2 (`scenes/validation/spheric_test2.ron`), CI-sized: the scene puts the tank,
//! the water, the box and the 12 probes where the benchmark (Kleefsman et al. 2005, as in
//! `tests/data/kleefsman_2005/README.md`) puts them, and a coarse run (0.05 m, 5 500 particles)
//! reaches the box with P1 rising only after the water arrives. The comparison with the
//! experiment over 6 s is `cargo xtask validate` (docs/validation/spheric_test2/).

mod common;

use sph::scenes::Overrides;
use sph::solver::Solid;
use sph::solver::probes::{ProbeKind, ProbeSet};

#[test]
fn the_scene_puts_tank_water_box_and_probes_where_the_benchmark_does() {
    let setup = common::setup("validation/spheric_test2");
    let container = setup.config.container.as_ref().unwrap();
    assert_eq!(container.min.to_array(), [0.0, 0.0, 0.0]);
    assert_eq!(container.max.to_array(), [3.22, 1.0, 1.0]);
    let obstacle = container.obstacles[0];
    assert_eq!(obstacle.min.to_array(), [0.6635, 0.2985, 0.0]);
    assert_eq!(obstacle.max.to_array(), [0.8245, 0.7015, 0.161]);
    assert_eq!(setup.config.gravity.to_array(), [0.0, 0.0, -9.81]);
    // The water: x from 1.992 to the back wall (8 mm short at this spacing), 0.55 m deep (one
    // half spacing more: 27.5 layers round up), full width.
    let (lo, hi) = setup.positions.iter().fold(
        (glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let s = setup.spacing;
    assert!((lo.x - s / 2.0 - 1.992).abs() < 1e-4, "front {}", lo.x);
    assert!((3.22 - (hi.x + s / 2.0)) < s, "back {}", hi.x);
    assert!(
        (hi.z + s / 2.0 - 0.55).abs() <= s / 2.0 + 1e-3,
        "depth {}",
        hi.z
    );
    assert!(lo.y - s / 2.0 < 1e-4 && 1.0 - (hi.y + s / 2.0) < 1e-4);

    let expected_heights = [("H1", 0.496), ("H2", 0.992), ("H3", 1.488), ("H4", 2.638)];
    let expected_pressures = [
        ("P1", [0.8245, 0.5, 0.021]),
        ("P2", [0.8245, 0.5, 0.061]),
        ("P3", [0.8245, 0.5, 0.101]),
        ("P4", [0.8245, 0.5, 0.141]),
        ("P5", [0.8035, 0.5, 0.161]),
        ("P6", [0.7635, 0.5, 0.161]),
        ("P7", [0.7235, 0.5, 0.161]),
        ("P8", [0.6835, 0.5, 0.161]),
    ];
    let probe = |name: &str| {
        setup
            .probes
            .iter()
            .find(|p| p.name == name)
            .unwrap_or_else(|| panic!("no probe {name}"))
            .kind
    };
    for (name, x) in expected_heights {
        match probe(name) {
            ProbeKind::Height {
                foot, axis, length, ..
            } => {
                assert_eq!(foot.to_array(), [x, 0.5, 0.0], "{name}");
                assert_eq!(
                    (axis, length),
                    (2, 1.0),
                    "{name}: a vertical line to the lid"
                );
            }
            other => panic!("{name} is {other:?}"),
        }
    }
    for (name, at) in expected_pressures {
        assert_eq!(
            probe(name),
            ProbeKind::Pressure {
                at: glam::Vec3::from_array(at)
            },
            "{name}"
        );
    }
    assert_eq!(
        probe("box"),
        ProbeKind::Force {
            solid: Solid::Obstacle(0)
        }
    );
    assert_eq!(
        setup.probe_every_s, 0.001,
        "sampled at the experiment's 1 kHz"
    );
}

#[test]
fn a_coarse_run_reaches_the_box_and_p1_rises_after_the_water_arrives() {
    let setup = common::scene("validation/spheric_test2")
        .build(&Overrides {
            spacing: Some(0.05),
            ..Overrides::default()
        })
        .expect("the scene builds at 0.05 m");
    let probes = ProbeSet::new(&setup.config, setup.probes.clone()).unwrap();
    let columns = probes.columns();
    let column = |name: &str| columns.iter().position(|c| c == name).unwrap();
    let (p1, h4, box_x) = (column("P1_Pa"), column("H4_m"), column("box_x_N"));
    let mut sim = common::simulation(setup);
    let face = 0.8245f32;
    let (mut arrival, mut p1_rise, mut p1_max, mut push) = (None, None, 0.0f64, 0.0f64);
    let mut h4_start = None;
    while sim.time() < 0.6 {
        sim.step().expect("the coarse run stays stable");
        let values = probes.read(&sim);
        h4_start.get_or_insert(values[h4]);
        let front = sim
            .particles()
            .positions
            .iter()
            .filter(|p| p.z < 0.161)
            .map(|p| p.x)
            .fold(f32::MAX, f32::min);
        if arrival.is_none() && front < face + 0.05 {
            arrival = Some(sim.time());
        }
        if p1_rise.is_none() && values[p1] > 1000.0 {
            p1_rise = Some(sim.time());
        }
        p1_max = p1_max.max(values[p1]);
        push = push.min(values[box_x]);
    }
    let h4_start = h4_start.unwrap();
    assert!(
        (h4_start - 0.55).abs() < 0.05,
        "H4 in the reservoir reads {h4_start} m at the start (the water is 0.55 m deep)"
    );
    let arrival = arrival.expect("the water reaches the box within 0.6 s");
    let rise = p1_rise.expect("P1 rises above 1 kPa");
    eprintln!(
        "front at the box {arrival:.3} s, P1 above 1 kPa at {rise:.3} s (experiment 0.394 s), \
         P1 peak {p1_max:.0} Pa, box pushed with {:.0} N along −x",
        -push
    );
    assert!(
        rise >= arrival,
        "P1 rose at {rise} s, before the water arrived at {arrival} s"
    );
    assert!(
        (0.25..0.55).contains(&rise),
        "P1 rises at {rise} s; the experiment's water needs 0.394 s"
    );
    assert!(push < 0.0, "the water pushes the box towards −x");
}
