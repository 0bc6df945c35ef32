mod common;
use common::*;
use sph::solver::{Method, WallModel, rest_mass};

#[test]
#[ignore]
fn explore() {
    for method in [Method::Pcisph, Method::Dfsph, Method::Pbf] {
        for variant in [0, 3, 4] {
            for dt in [0.001f32, 0.002, 0.004, 0.008, 0.016] {
                if variant == 0 && dt > 0.004 {
                    continue;
                }
                let mut setup = setup_with("paper/case1_block", method);
                setup.config.time_step = dt;
                let c = &mut setup.config;
                if variant >= 3 {
                    c.support_radius = 2.0 * setup.spacing;
                    c.particle_mass =
                        rest_mass(method, c.rest_density, setup.spacing, c.support_radius);
                }
                if variant == 4 {
                    c.wall_model = WallModel::DensityMap;
                }
                let mass = c.particle_mass;
                let mut sim = simulation(setup);
                let mut vmax = 0.0f32;
                let mut err = 0.0;
                let mut n = 0;
                let mut it = 0.0;
                let mut out = String::from("ok");
                for _ in 0..(2.0 / dt).round() as usize {
                    match sim.step() {
                        Ok(s) => {
                            vmax = vmax.max(s.max_speed);
                            err += s.density_error_mean as f64;
                            n += 1;
                            it += s.solver_iterations as f64;
                        }
                        Err(e) => {
                            out = format!("{e}");
                            break;
                        }
                    }
                }
                eprintln!(
                    "{method:?} v{variant} dt {dt} mass {mass:.4}: vmax {vmax:.1} err {:.5} it {:.1} {out}",
                    err / n.max(1) as f64,
                    it / n.max(1) as f64
                );
            }
        }
    }
}
