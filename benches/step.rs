//! Cost of one time step of the dam break and of each of its passes, at 8k and 64k particles
//! (`cargo bench --bench step`): the full WCSPH step, the neighbour build, the density pass, the
//! force pass, the integration, and a full DFSPH step at 0.05 % density tolerance (its pressure
//! solve is most of it). Throughput is reported in particles, so criterion's "elements/s" is
//! particle-steps per second for the step rows. The density and force rows use the scene's own
//! kernel pair (the cubic spline for density and pressure gradient, Müller's viscosity
//! Laplacian), as the full step does.
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use sph::kernels::{CubicSpline, Kernel, MuellerKernels};
use sph::neighbors::{NeighborLists, NeighborSearch, UniformGrid};
use sph::scenes::Overrides;
use sph::solver::Simulation;
use sph::solver::passes::{ForceInputs, ForceScratch, compute_densities, wcsph_accelerations};

fn dam_break(spacing: f32) -> sph::scenes::Setup {
    sph::scenes::load(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/dam_break.ron"))
        .and_then(|s| {
            s.build(&Overrides {
                spacing: Some(spacing),
                ..Default::default()
            })
        })
        .expect("bundled scene")
}

fn step(c: &mut Criterion) {
    let mut group = c.benchmark_group("dam_break");
    group.sample_size(10);
    for spacing in [0.05f32, 0.025] {
        let setup = dam_break(spacing);
        let n = setup.positions.len();
        group.throughput(Throughput::Elements(n as u64));
        let config = setup.config.clone();
        let mut sim = Simulation::new(
            setup.config.clone(),
            setup.positions.clone(),
            setup.velocities.clone(),
        )
        .unwrap();
        // Let the column start to move, so neighbourhoods are not a perfect lattice.
        for _ in 0..50 {
            sim.step().unwrap();
        }
        group.bench_function(BenchmarkId::new("full_step", n), |b| {
            b.iter(|| sim.step().unwrap())
        });

        let mut dfsph_config = config.clone();
        dfsph_config.method = sph::solver::Method::Dfsph;
        dfsph_config.time_step = 0.001;
        dfsph_config.solver.tolerance = 0.0005;
        dfsph_config.particle_mass = sph::solver::rest_mass(
            dfsph_config.kernel,
            config.rest_density,
            spacing,
            config.support_radius,
        );
        let mut dfsph = Simulation::new(
            dfsph_config,
            setup.positions.clone(),
            setup.velocities.clone(),
        )
        .unwrap();
        for _ in 0..12 {
            dfsph.step().unwrap();
        }
        group.bench_function(BenchmarkId::new("dfsph_step_0.05%", n), |b| {
            b.iter(|| dfsph.step().unwrap())
        });

        let mut particles = sim.particles().clone();
        let container = config.container.clone();
        group.bench_function(BenchmarkId::new("integration", n), |b| {
            b.iter(|| {
                sph::solver::integrator::symplectic_euler(&mut particles, 1e-7, container.as_ref())
            })
        });

        let positions: Vec<Vec3> = sim.particles().positions.clone();
        let velocities = sim.particles().velocities.clone();
        let mut grid = UniformGrid::new();
        let mut lists = NeighborLists::new();
        group.bench_function(BenchmarkId::new("neighbor_search", n), |b| {
            b.iter(|| grid.search(&positions, config.support_radius, &mut lists))
        });
        assert_eq!(
            config.kernel,
            sph::solver::KernelFamily::CubicSpline,
            "the dam break's kernel family"
        );
        let kernels = MuellerKernels::new(config.support_radius);
        let cubic = CubicSpline::new(config.support_radius);
        let mut densities = vec![0.0; n];
        group.bench_function(BenchmarkId::new("density", n), |b| {
            b.iter(|| {
                compute_densities(
                    &positions,
                    &lists,
                    &cubic,
                    config.particle_mass,
                    None,
                    &mut densities,
                )
            })
        });
        let terms: Vec<f32> = densities
            .iter()
            .map(|&rho| config.eos.pressure(rho, config.rest_density, true) / (rho * rho))
            .collect();
        let mut accelerations = vec![Vec3::ZERO; n];
        group.bench_function(BenchmarkId::new("forces", n), |b| {
            b.iter(|| {
                wcsph_accelerations(
                    &ForceInputs {
                        positions: &positions,
                        velocities: &velocities,
                        densities: &densities,
                        pressure_terms: &terms,
                        neighbors: &lists,
                        gradient_kernel: cubic,
                        viscosity_kernel: kernels.viscosity,
                        mass: config.particle_mass,
                        viscosity: config.viscosity,
                        gravity: config.gravity,
                    },
                    &mut ForceScratch::default(),
                    &mut accelerations,
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
