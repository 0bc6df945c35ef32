//! Probes read the state they sample, and the physics in it: in the resting tank of
//! `scenes/validation/hydrostatic_tank.ron` the pressure probe at mid-depth reads what the
//! particles around it carry, the height gauge the top of the particles under it, the force probe
//! on the floor the fluid's weight; and `sph run` writes them as `probes.csv` (with `--format
//! none` too), which `sph resume` continues row for row.

mod common;
#[path = "common/hydrostatic.rs"]
mod hydrostatic;

use sph::scenes::Overrides;
use sph::solver::Method;
use sph::solver::diagnostics::column_height;
use sph::solver::probes::ProbeSet;

/// Time averages over the last `window` s of `duration` s of the resting tank (every step).
struct Readings {
    /// The pressure probe at (0.2, 0.3, 0.2) (Pa).
    probe_mid: f64,
    /// The mean pressure of the particles in the slab |y − 0.3| < s/2 around the probe (Pa).
    particles_mid: f64,
    /// The weight of the water above y = 0.3 per floor area (Pa): the hydrostatic pressure there
    /// whatever the density profile.
    hydrostatic_mid: f64,
    probe_floor: f64,
    /// The height gauge (m).
    gauge: f64,
    /// The top of the particles next to the gauge's line plus half a spacing (m).
    particles_top: f64,
    /// The height of the column at rest density (m).
    incompressible_height: f64,
    floor_force: [f64; 3],
    weight: f64,
    speed: f64,
    spacing: f32,
}

fn rest_in_tank(method: Method, duration: f64, window: f64) -> Readings {
    rest_in_configured_tank(method, duration, window, |_| {})
}

/// [`rest_in_tank`] with `configure` applied to the scene's solver configuration.
fn rest_in_configured_tank(
    method: Method,
    duration: f64,
    window: f64,
    configure: impl FnOnce(&mut sph::solver::SolverConfig),
) -> Readings {
    let mut setup = common::scene("validation/hydrostatic_tank")
        .build(&Overrides {
            method: Some(method),
            ..Overrides::default()
        })
        .expect("bundled scene is valid");
    setup.config.time_step = hydrostatic::tank_time_step(method, setup.spacing);
    configure(&mut setup.config);
    let config = setup.config.clone();
    let probes = ProbeSet::new(&config, setup.probes.clone()).expect("the tank's probes");
    let columns = probes.columns();
    let column = |name: &str| columns.iter().position(|c| c == name).expect(name);
    let container = config.container.clone().unwrap();
    let n = setup.positions.len();
    let area = ((container.max.x - container.min.x) * (container.max.z - container.min.z)) as f64;
    let g = config.gravity.length() as f64;
    let s = setup.spacing;
    let mut sim = common::simulation(setup);
    let dt = config.time_step as f64;
    let mut sums = vec![0.0; columns.len()];
    let (mut slab, mut above, mut top, mut speed, mut samples) = (0.0, 0.0, 0.0, 0.0f64, 0usize);
    for _ in 1..=(duration / dt).round() as u64 {
        sim.step().expect("the resting tank stays stable");
        if sim.time() <= duration - window {
            continue;
        }
        let values = probes.read(&sim);
        for (sum, v) in sums.iter_mut().zip(&values) {
            *sum += v;
        }
        let v = [0, 1, 2].map(|c| values[column("v_mid_x_m_s") + c]);
        speed = speed.max((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
        let p = sim.particles();
        let in_slab: Vec<f64> = p
            .positions
            .iter()
            .zip(&p.pressures)
            .filter(|(x, _)| {
                (x.y - 0.3).abs() < 0.5 * s && (x.x - 0.2).abs() < 0.1 && (x.z - 0.2).abs() < 0.1
            })
            .map(|(_, &pressure)| pressure as f64)
            .collect();
        slab += in_slab.iter().sum::<f64>() / in_slab.len().max(1) as f64;
        let over = p.positions.iter().filter(|x| x.y > 0.3).count();
        above += over as f64 * config.particle_mass as f64 * g / area;
        let highest = p
            .positions
            .iter()
            .filter(|x| (x.x - 0.2).hypot(x.z - 0.2) < s)
            .map(|x| x.y)
            .fold(f32::NEG_INFINITY, f32::max);
        top += (highest + 0.5 * s) as f64;
        samples += 1;
    }
    let k = samples as f64;
    let mean = |name: &str| sums[column(name)] / k;
    Readings {
        probe_mid: mean("p_mid_Pa"),
        particles_mid: slab / k,
        hydrostatic_mid: above / k,
        probe_floor: mean("p_floor_Pa"),
        gauge: mean("surface_m"),
        particles_top: top / k,
        incompressible_height: column_height(n, config.particle_mass, config.rest_density, area),
        floor_force: [mean("floor_x_N"), mean("floor_y_N"), mean("floor_z_N")],
        weight: n as f64 * config.particle_mass as f64 * g,
        speed,
        spacing: s,
    }
}

fn report(method: Method, r: &Readings) {
    eprintln!(
        "{:<6} p_mid probe {:.0} Pa, particles {:.0} Pa, weight above {:.0} Pa; p_floor {:.0} Pa; \
         gauge {:.4} m, particles' top {:.4} m, incompressible column {:.4} m; \
         floor force {:.1} N, weight {:.1} N; |v_mid| ≤ {:.4} m/s",
        method.name(),
        r.probe_mid,
        r.particles_mid,
        r.hydrostatic_mid,
        r.probe_floor,
        r.gauge,
        r.particles_top,
        r.incompressible_height,
        -r.floor_force[1],
        r.weight,
        r.speed
    );
}

const METHODS: [Method; 3] = [Method::Wcsph, Method::Dfsph, Method::Pcisph];

#[test]
fn probes_read_the_particles_they_sample_and_the_floor_carries_the_weight() {
    for method in METHODS {
        let r = rest_in_tank(method, 1.0, 0.3);
        report(method, &r);
        let name = method.name();
        // The Shepard interpolation at the probe agrees with the particles around it (DFSPH's
        // per-particle pressure is the noisiest; 5 % holds every method).
        assert!(
            (r.probe_mid / r.particles_mid - 1.0).abs() < 0.05,
            "{name}: the probe reads {:.0} Pa, the particles around it {:.0} Pa",
            r.probe_mid,
            r.particles_mid
        );
        assert!(
            (r.gauge - r.particles_top).abs() < 0.5 * r.spacing as f64,
            "{name}: the gauge reads {:.4} m, the particles' top is at {:.4} m",
            r.gauge,
            r.particles_top
        );
        // The floor carries the weight (the 5 % of tests/hydrostatic.rs's floor force), pushed
        // down and not sideways.
        assert!(
            (-r.floor_force[1] / r.weight - 1.0).abs() < 0.05,
            "{name}: floor force {:?} N vs weight {:.1} N",
            r.floor_force,
            r.weight
        );
        assert!(
            r.floor_force[0].abs() < 1e-3 * r.weight && r.floor_force[2].abs() < 1e-3 * r.weight,
            "{name}: sideways force on the floor {:?}",
            r.floor_force
        );
        assert!(
            r.probe_floor > r.probe_mid,
            "{name}: deeper is higher pressure"
        );
    }
}

/// Issue 15's targets on the tank: the mid-depth probe within 2 % of the weight of the water
/// above it, the gauge within half a spacing of the column's height at rest density.
fn target_failures(method: Method, r: &Readings) -> Vec<String> {
    let mut failures = Vec::new();
    if (r.probe_mid / r.hydrostatic_mid - 1.0).abs() >= 0.02 {
        failures.push(format!(
            "{}: p_mid {:.0} Pa vs {:.0} Pa",
            method.name(),
            r.probe_mid,
            r.hydrostatic_mid
        ));
    }
    if (r.gauge - r.incompressible_height).abs() >= 0.5 * r.spacing as f64 {
        failures.push(format!(
            "{}: surface {:.4} m vs {:.4} m",
            method.name(),
            r.gauge,
            r.incompressible_height
        ));
    }
    failures
}

/// The physical targets (issues 14 and 15): the mid-depth pressure within 2 % of the weight of the
/// water above it, and the free surface where the column's mass at rest density puts it (within
/// half a spacing). Not met (see docs/validation.md, "Probes"): the mid-depth pressure is 3–7 %
/// low, and the column stands about a spacing lower, much of it because the bottom layer sinks
/// into the wall's range (the walls' single `p_i/ρ_i²` term supports it only there; Adami et al.
/// 2012's extrapolated wall pressure is the fix: both are met with it, the test below).
#[test]
#[ignore = "issue 14/15 targets, not met yet: run with --ignored to see the table"]
fn issue_targets_mid_depth_pressure_is_hydrostatic_and_the_surface_is_where_the_mass_puts_it() {
    let mut failures = Vec::new();
    for method in METHODS {
        let r = rest_in_tank(method, 1.0, 0.3);
        report(method, &r);
        failures.extend(target_failures(method, &r));
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Issue 15's probe targets with Adami et al. 2012's extrapolated wall pressure
/// (`wall_pressure: Extrapolated`), which keeps the bottom layer on its lattice: after 1 s the
/// mid-depth probe reads the weight of the water above it within 2 % and the height gauge the
/// column's height within half a spacing, for every method that applies that wall pressure
/// (PBF does not). Measured: p_mid / weight above 0.991 / 0.999 / 1.006 and the gauge 4.2 / 3.2 /
/// 2.0 mm low (WCSPH, PCISPH, DFSPH), where Akinci's default term leaves the column about a
/// spacing (40 mm) low (the ignored test above). The floor's force probe then reads 0.94-0.95 of
/// the weight (printed, not asserted): the side walls' extrapolated pressure rises with depth, so
/// they push the particles within h of them up as well (the vertical force of all walls together
/// is the weight within 0.2-2.1 % here, docs/validation.md); that share shrinks with h over the
/// tank's width.
#[test]
fn with_the_extrapolated_wall_pressure_the_probes_read_the_hydrostatic_pressure_and_the_surface() {
    let mut failures = Vec::new();
    for method in METHODS {
        let r = rest_in_configured_tank(method, 1.0, 0.3, |config| {
            config.wall_pressure = sph::solver::WallPressure::Extrapolated { filter_time: 0.2 };
        });
        report(method, &r);
        eprintln!(
            "{}: p_mid / weight above {:.4}, gauge - column {:+.4} m, floor force / weight {:.4}",
            method.name(),
            r.probe_mid / r.hydrostatic_mid,
            r.gauge - r.incompressible_height,
            -r.floor_force[1] / r.weight
        );
        failures.extend(target_failures(method, &r));
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
