//! Issue 16's correctness goal, on in-process ranks: a fluid split over 1, 2 or 3 ranks steps to
//! the same bits as one process, for every method (WCSPH, PCISPH, DFSPH with its warm start,
//! PBF), every wall model, the wall pressure that carries state between steps, leap-frog (whose
//! half-step velocities migrate with their particles) and obstacles; particles migrate across
//! every rank boundary without being lost or duplicated, and the balancer keeps the load within
//! 10 % of the mean.

use glam::Vec3;
use sph_distributed::run_on_threads;
use sph_solver::{
    Integrator, Method, Simulation, SolverConfig, StepStats, WallModel, WallPressure,
};

struct Fluid {
    config: SolverConfig,
    positions: Vec<Vec3>,
    velocities: Vec<Vec3>,
}

fn scene(file: &str, spacing: Option<f32>) -> Fluid {
    scene_with(file, spacing, Method::Wcsph)
}

fn scene_with(file: &str, spacing: Option<f32>, method: Method) -> Fluid {
    let path = format!("{}/../../scenes/{file}", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("a bundled scene");
    let setup = sph_scenes::parse(&source, None)
        .expect("it parses")
        .build(&sph_scenes::Overrides {
            spacing,
            method: Some(method),
        })
        .expect("it builds");
    Fluid {
        config: setup.config,
        positions: setup.positions,
        velocities: setup.velocities,
    }
}

/// Every step's statistics and the final state (positions, velocities, densities, pressures as
/// bits, in id order) of one process.
fn serial(fluid: &Fluid, steps: usize) -> (Vec<StepStats>, Vec<[u32; 8]>) {
    let mut sim = Simulation::new(
        fluid.config.clone(),
        fluid.positions.clone(),
        fluid.velocities.clone(),
    )
    .expect("a valid scene");
    let stats = (0..steps).map(|_| sim.step().expect("stable")).collect();
    (stats, bits(&sim.snapshot()))
}

fn bits(s: &sph_solver::Snapshot) -> Vec<[u32; 8]> {
    (0..s.positions.len())
        .map(|i| {
            let (x, v) = (s.positions[i], s.velocities[i]);
            [x.x, x.y, x.z, v.x, v.y, v.z, s.densities[i], s.pressures[i]].map(f32::to_bits)
        })
        .collect()
}

/// The same on `ranks` ranks; every rank starts with every `ranks`-th particle (so the first
/// step moves most of them), and `check` runs on each rank after every step.
fn distributed(
    fluid: &Fluid,
    ranks: usize,
    steps: usize,
    check: impl Fn(&mut Simulation) + Sync,
) -> Vec<(Vec<StepStats>, Vec<[u32; 8]>)> {
    run_on_threads(ranks, |domain| {
        use sph_solver::Domain;
        let rank = domain.rank();
        let mine: Vec<usize> = (0..fluid.positions.len())
            .filter(|i| i % ranks == rank)
            .collect();
        let mut sim = Simulation::new_part(
            fluid.config.clone(),
            mine.iter().map(|&i| i as u32).collect(),
            mine.iter().map(|&i| fluid.positions[i]).collect(),
            mine.iter().map(|&i| fluid.velocities[i]).collect(),
            Box::new(domain),
        )
        .expect("a valid part");
        let stats = (0..steps)
            .map(|_| {
                let stats = sim.step().expect("stable");
                check(&mut sim);
                stats
            })
            .collect();
        (stats, bits(&sim.gathered_snapshot()))
    })
}

fn assert_identical(name: &str, fluid: &Fluid, steps: usize) {
    let (stats, state) = serial(fluid, steps);
    for ranks in 1..=3 {
        for (rank, (part_stats, part_state)) in distributed(fluid, ranks, steps, |_| {})
            .into_iter()
            .enumerate()
        {
            for (step, (a, b)) in stats.iter().zip(&part_stats).enumerate() {
                assert_eq!(
                    a, b,
                    "{name}: step {step}'s statistics on rank {rank} of {ranks}"
                );
            }
            if let Some(id) = (0..state.len()).find(|&i| state[i] != part_state[i]) {
                panic!(
                    "{name}: particle {id} after {steps} steps differs on rank {rank} of {ranks}: \
                     {:?} against one process's {:?}",
                    part_state[id].map(f32::from_bits),
                    state[id].map(f32::from_bits)
                );
            }
        }
    }
}

#[test]
fn wcsph_dam_break_is_bit_identical_on_one_two_and_three_ranks() {
    // 8000 particles, 50 steps; the walls as a density map with Akinci's pressure term.
    assert_identical("dam break", &scene("dam_break.ron", None), 50);
}

#[test]
fn every_wall_model_leap_frog_and_obstacles_are_bit_identical() {
    let mut particles = scene("dam_break.ron", Some(0.1));
    particles.config.wall_model = WallModel::Particles;
    assert_identical("boundary particles", &particles, 60);

    // The extrapolated wall pressure keeps a filtered pressure per particle, and leap-frog a
    // half-step velocity: both must travel with their particles.
    let mut stateful = scene("dam_break.ron", Some(0.1));
    stateful.config.wall_model = WallModel::DensityMap;
    stateful.config.wall_pressure = WallPressure::Extrapolated { filter_time: 0.2 };
    stateful.config.integrator = Integrator::LeapFrog;
    assert_identical("extrapolated wall pressure, leap-frog", &stateful, 60);

    assert_identical("obstacle", &scene("dam_break_obstacle.ron", Some(0.1)), 60);
}

#[test]
fn migration_loses_and_duplicates_no_particle_and_keeps_the_balance() {
    // The coarse dam break (~1000 particles) for 2000 steps (0.5 s): the water runs across the
    // tank, through every slab. After every step each rank's owned ids are gathered: together
    // they are 0..n exactly once, and no rank holds more than 10 % over the mean (+1).
    let fluid = scene("dam_break.ron", Some(0.1));
    let n = fluid.positions.len();
    let steps = 2000;
    let (stats, state) = serial(&fluid, steps);
    let parts = distributed(&fluid, 3, steps, |sim| {
        let owned = sim.owned();
        let ids: Vec<u8> = sim.particles().ids[..owned]
            .iter()
            .flat_map(|id| id.to_le_bytes())
            .collect();
        let all = sim.domain_mut().expect("distributed").all_gather(ids);
        let mut seen = vec![0u32; n];
        for part in &all {
            for id in part.chunks_exact(4) {
                seen[u32::from_le_bytes([id[0], id[1], id[2], id[3]]) as usize] += 1;
            }
        }
        let step = sim.steps();
        if let Some(id) = seen.iter().position(|&c| c != 1) {
            panic!("step {step}: particle {id} is owned {} times", seen[id]);
        }
        let counts: Vec<usize> = all.iter().map(|part| part.len() / 4).collect();
        let mean = n as f64 / counts.len() as f64;
        let busiest = *counts.iter().max().unwrap_or(&0) as f64;
        assert!(
            busiest <= 1.10 * mean + 1.0,
            "step {step}: {counts:?} particles per rank"
        );
    });
    // The water crossed the slabs: the cuts were recomputed as it moved.
    for (part_stats, part_state) in &parts {
        assert_eq!(&stats, part_stats);
        assert!(state == *part_state, "the final state is one process's");
    }
    let front = state
        .iter()
        .map(|b| f32::from_bits(b[0]))
        .fold(f32::NEG_INFINITY, f32::max);
    assert!(
        front > 2.0,
        "the front reached {front} m: the water must cross the slabs for the test to mean anything"
    );
}

#[test]
fn a_rank_that_owns_nothing_takes_part() {
    // Two particles on three ranks: the quantile cuts leave rank 0 empty.
    let mut config = SolverConfig::paper();
    config.clamp_negative_pressure = true;
    config.container = Some(sph_solver::BoxContainer::new(Vec3::ZERO, Vec3::splat(1.0)));
    let fluid = Fluid {
        config,
        positions: vec![Vec3::new(0.40, 0.5, 0.5), Vec3::new(0.43, 0.5, 0.5)],
        velocities: vec![Vec3::new(0.1, 0.0, 0.0), Vec3::ZERO],
    };
    let owned_counts = std::sync::Mutex::new(Vec::new());
    let (stats, state) = serial(&fluid, 20);
    for (part_stats, part_state) in distributed(&fluid, 3, 20, |sim| {
        if sim.steps() == 1 {
            owned_counts.lock().expect("no panic").push(sim.owned());
        }
    }) {
        assert_eq!(stats, part_stats);
        assert_eq!(state, part_state);
    }
    let mut counts = owned_counts.into_inner().expect("no panic");
    counts.sort_unstable();
    assert_eq!(counts, [0, 1, 1], "one rank owns nothing");
}

#[test]
fn every_method_is_bit_identical_on_one_two_and_three_ranks() {
    // The iterative methods exchange inside their iterations (PCISPH: predicted positions and
    // pressures; DFSPH: κ and velocities in both solves; PBF: λ and positions, with a halo
    // widened by the step's reach) and test convergence on every rank's particles together.
    for method in [Method::Pcisph, Method::Dfsph, Method::Pbf] {
        let fluid = scene_with("dam_break.ron", None, method);
        assert_identical(&format!("{method:?} dam break"), &fluid, 25);
        let mut walls = scene_with("dam_break_obstacle.ron", Some(0.1), method);
        walls.config.wall_model = WallModel::Particles;
        assert_identical(
            &format!("{method:?} obstacle, boundary particles"),
            &walls,
            60,
        );
    }
}
