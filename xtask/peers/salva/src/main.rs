//! The dam break in salva3d 0.11, for `cargo xtask bench-peers`.
//!
//! A box of fluid particles on the lattice `block_min + (i + ½)·spacing` (the rule the sph scenes
//! use), in a closed tank whose walls are one layer of salva boundary particles on the same
//! lattice, half a spacing outside each wall (so the first fluid layer sees the wall layer where a
//! fluid lattice would put its next layer). DFSPH with the cubic spline, salva's artificial
//! viscosity for the viscous term, a fixed time step (salva's one substep per step), all on a
//! rayon pool of `--threads` threads (salva's `parallel` feature).
//!
//! Prints one JSON line: particle counts, timings, the surge front (99.8th percentile of x) at
//! half and at the end of the run, the fastest particle, particles that left the tank, and the
//! peak resident memory (`VmHWM`).
//!
//! Every flag takes a value; vectors are `x,y,z`:
//! `--domain-min --domain-max --block-min --block-max --spacing --rest-density --mass --support
//! --kinematic-viscosity --gravity --dt --steps --tolerance --divergence-tolerance
//! --min-iterations --max-iterations --threads`.

use salva3d::kernel::{CubicSplineKernel, Kernel};
use salva3d::math::Vector;
use salva3d::object::interaction_groups::InteractionGroups;
use salva3d::object::{Boundary, Fluid};
use salva3d::solver::{ArtificialViscosity, DFSPHSolver, DfsphParameters};
use salva3d::LiquidWorld;
use std::collections::HashMap;
use std::process::ExitCode;
use std::time::Instant;

/// The speed of sound salva's `ArtificialViscosity::new` uses (m/s).
const SALVA_SPEED_OF_SOUND: f32 = 10.0;

struct Params {
    domain_min: [f32; 3],
    domain_max: [f32; 3],
    block_min: [f32; 3],
    block_max: [f32; 3],
    spacing: f32,
    rest_density: f32,
    mass: f32,
    support: f32,
    kinematic_viscosity: f32,
    gravity: [f32; 3],
    dt: f32,
    steps: usize,
    tolerance: f32,
    divergence_tolerance: f32,
    min_iterations: usize,
    max_iterations: usize,
    threads: usize,
    /// Distance of the boundary layer outside each wall, in spacings; `None`: calibrated (see
    /// [`calibrated_wall_offset`]).
    wall_offset: Option<f32>,
    /// Simulated times at which to read the surge front (ascending).
    front_times: Vec<f64>,
}

fn parse_args() -> Result<Params, String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut map = HashMap::new();
    let mut it = args.iter();
    while let Some(key) = it.next() {
        let Some(name) = key.strip_prefix("--") else {
            return Err(format!("unexpected argument {key:?}"));
        };
        let value = it.next().ok_or_else(|| format!("{key} needs a value"))?;
        map.insert(name.to_owned(), value.clone());
    }
    let get = |name: &str| -> Result<String, String> {
        map.get(name)
            .cloned()
            .ok_or_else(|| format!("missing --{name}"))
    };
    let num = |name: &str| -> Result<f32, String> {
        let v = get(name)?;
        v.parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("--{name}: not a number: {v:?}"))
    };
    let int = |name: &str| -> Result<usize, String> {
        let v = get(name)?;
        v.parse::<usize>()
            .map_err(|_| format!("--{name}: not a count: {v:?}"))
    };
    let vec3 = |name: &str| -> Result<[f32; 3], String> {
        let v = get(name)?;
        let parts: Vec<f32> = v
            .split(',')
            .map(|p| p.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("--{name}: expected x,y,z, got {v:?}"))?;
        <[f32; 3]>::try_from(parts).map_err(|_| format!("--{name}: expected x,y,z, got {v:?}"))
    };
    let known = [
        "domain-min",
        "domain-max",
        "block-min",
        "block-max",
        "spacing",
        "rest-density",
        "mass",
        "support",
        "kinematic-viscosity",
        "gravity",
        "dt",
        "steps",
        "tolerance",
        "divergence-tolerance",
        "min-iterations",
        "max-iterations",
        "threads",
        "wall-offset",
        "front-times",
    ];
    if let Some(unknown) = map.keys().find(|k| !known.contains(&k.as_str())) {
        return Err(format!("unknown flag --{unknown}"));
    }
    let p = Params {
        domain_min: vec3("domain-min")?,
        domain_max: vec3("domain-max")?,
        block_min: vec3("block-min")?,
        block_max: vec3("block-max")?,
        spacing: num("spacing")?,
        rest_density: num("rest-density")?,
        mass: num("mass")?,
        support: num("support")?,
        kinematic_viscosity: num("kinematic-viscosity")?,
        gravity: vec3("gravity")?,
        dt: num("dt")?,
        steps: int("steps")?,
        tolerance: num("tolerance")?,
        divergence_tolerance: num("divergence-tolerance")?,
        min_iterations: int("min-iterations")?,
        max_iterations: int("max-iterations")?,
        threads: int("threads")?,
        wall_offset: match map.get("wall-offset").map(String::as_str) {
            None | Some("auto") => None,
            Some(_) => Some(num("wall-offset")?),
        },
        front_times: match map.get("front-times") {
            None => Vec::new(),
            Some(list) => list
                .split(',')
                .map(|t| t.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("--front-times: expected t1,t2,…, got {list:?}"))?,
        },
    };
    for (name, v) in [
        ("spacing", p.spacing),
        ("rest-density", p.rest_density),
        ("mass", p.mass),
        ("support", p.support),
        ("dt", p.dt),
        ("tolerance", p.tolerance),
        ("divergence-tolerance", p.divergence_tolerance),
    ] {
        if v <= 0.0 {
            return Err(format!("--{name} must be positive, got {v}"));
        }
    }
    if p.support <= p.spacing {
        return Err("--support must exceed --spacing".into());
    }
    if p.steps == 0 || p.threads == 0 || p.max_iterations == 0 {
        return Err("--steps, --threads and --max-iterations must be at least 1".into());
    }
    Ok(p)
}

/// Lattice points per axis of a block `[min, max]` at `spacing` (the sph scenes' rule).
fn counts(min: [f32; 3], max: [f32; 3], spacing: f32) -> [usize; 3] {
    [0, 1, 2].map(|a| ((max[a] - min[a]) as f64 / spacing as f64).round().max(0.0) as usize)
}

/// Fluid particles at the cell centres `min + (i + ½)·spacing`.
fn fluid_lattice(p: &Params) -> Vec<Vector<f32>> {
    let n = counts(p.block_min, p.block_max, p.spacing);
    let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
    for i in 0..n[0] {
        for j in 0..n[1] {
            for k in 0..n[2] {
                let c = |a: usize, idx: usize| p.block_min[a] + (idx as f32 + 0.5) * p.spacing;
                out.push(Vector::new(c(0, i), c(1, j), c(2, k)));
            }
        }
    }
    out
}

/// One closed layer of boundary particles half a spacing outside the domain's walls: the shell
/// of the lattice `domain_min + (i − ½)·spacing`, i = 0..=n+1, where some index is 0 or n+1.
fn boundary_shell(p: &Params, wall_offset: f32) -> Vec<Vector<f32>> {
    let n = counts(p.domain_min, p.domain_max, p.spacing);
    let mut out = Vec::new();
    for i in 0..=n[0] + 1 {
        for j in 0..=n[1] + 1 {
            for k in 0..=n[2] + 1 {
                let on_shell =
                    i == 0 || j == 0 || k == 0 || i == n[0] + 1 || j == n[1] + 1 || k == n[2] + 1;
                if on_shell {
                    let c = |a: usize, idx: usize| {
                        let inside = p.domain_min[a] + (idx as f32 - 0.5) * p.spacing;
                        // Push the wall layers out to `wall_offset` spacings.
                        let extra = (wall_offset - 0.5) * p.spacing;
                        if idx == 0 {
                            inside - extra
                        } else if idx == n[a] + 1 {
                            inside + extra
                        } else {
                            inside
                        }
                    };
                    out.push(Vector::new(c(0, i), c(1, j), c(2, k)));
                }
            }
        }
    }
    out
}

/// Density of a fluid particle in the first layer above a flat wall of salva boundary particles
/// `offset` spacings below the wall plane, relative to the density of a particle inside the
/// lattice: salva's boundary density `ρ0 · V_b · Σ W` with Akinci's volume `V_b = 1 / Σ_b W`
/// over the wall's own particles.
fn wall_density_ratio(p: &Params, offset: f32) -> f32 {
    let s = p.spacing;
    let h = p.support;
    let reach = (h / s).ceil() as i32 + 1;
    let w = |x: f32, y: f32, z: f32| CubicSplineKernel::apply(Vector::new(x, y, z), h);
    let mut plane = 0.0;
    let mut interior = 0.0;
    let mut above = 0.0;
    let mut wall = 0.0;
    for i in -reach..=reach {
        for k in -reach..=reach {
            let (x, z) = (i as f32 * s, k as f32 * s);
            plane += w(x, 0.0, z);
            wall += w(x, (0.5 + offset) * s, z);
            for j in -reach..=reach {
                let weight = w(x, j as f32 * s, z);
                interior += weight;
                if j >= 0 {
                    above += weight;
                }
            }
        }
    }
    let volume = 1.0 / plane;
    (p.mass * above + p.rest_density * volume * wall) / (p.mass * interior)
}

/// The wall offset (in spacings, between 0.5 and 2) that puts the first fluid layer above a flat
/// wall at the interior's density, so the block starts at rest (the hand-matching of the wall
/// position that SPlisHSPlasH needs too). One layer of Akinci boundary particles half a spacing
/// out, where a fluid lattice would put its next layer, counts for more than the missing fluid
/// (at h = 2 spacings the first layer starts 6 % over-dense, more along edges and corners), and
/// salva's DFSPH then throws the water off the walls in the first step: on the 8000-particle dam
/// break the front ran 50 % ahead after 0.3 s. The calibrated offset is about 0.6 spacings.
fn calibrated_wall_offset(p: &Params) -> f32 {
    let (mut lo, mut hi) = (0.5f32, 2.0f32);
    if wall_density_ratio(p, lo) <= 1.0 {
        return lo;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if wall_density_ratio(p, mid) > 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The value at quantile `q` (nearest rank on `(n − 1)·q`), the same rule xtask uses.
fn quantile(values: &mut [f32], q: f64) -> f32 {
    if values.is_empty() {
        return f32::NAN;
    }
    values.sort_by(f32::total_cmp);
    let i = ((values.len() - 1) as f64 * q).round() as usize;
    values[i.min(values.len() - 1)]
}

/// The surge front by sph's rule (`sph_solver::diagnostics::surge_front`): the x of the
/// ⌊0.998 n⌋-th particle in x order, plus half a spacing.
fn surge_front(fluid: &Fluid, spacing: f32) -> f64 {
    let mut xs: Vec<f32> = fluid.positions.iter().map(|x| x.x).collect();
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.sort_by(f32::total_cmp);
    let index = ((xs.len() as f64 * 0.998) as usize).min(xs.len() - 1);
    f64::from(xs[index]) + f64::from(spacing) / 2.0
}

fn front(fluid: &Fluid) -> f32 {
    let mut xs: Vec<f32> = fluid.positions.iter().map(|x| x.x).collect();
    quantile(&mut xs, 0.998)
}

/// Kinetic plus gravitational potential energy `Σ ½ m |v|² − Σ m g·x` (J; zero potential at the
/// origin, as sph's statistics count it).
fn energy(fluid: &Fluid, gravity: &Vector<f32>) -> f64 {
    (0..fluid.num_particles())
        .map(|i| {
            let m = f64::from(fluid.particle_mass(i));
            let v = fluid.velocities[i];
            let x = fluid.positions[i];
            0.5 * m * f64::from(v.norm_squared()) - m * f64::from(gravity.dot(&x))
        })
        .sum()
}

/// A field of `/proc/self/status` in bytes (`VmHWM`, `VmRSS`), where readable.
fn proc_status_bytes(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn json_opt(v: Option<u64>) -> String {
    v.map_or("null".to_owned(), |v| v.to_string())
}

fn json_f(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "null".to_owned()
    }
}

fn run(p: &Params) -> Result<String, String> {
    let baseline_rss = proc_status_bytes("VmRSS:");
    rayon::ThreadPoolBuilder::new()
        .num_threads(p.threads)
        .build_global()
        .map_err(|e| format!("building the rayon pool: {e}"))?;

    // salva derives h = 2 · particle_radius · smoothing_factor; the particle radius is half the
    // spacing, so the smoothing factor is h / spacing.
    let particle_radius = p.spacing / 2.0;
    let smoothing_factor = p.support / p.spacing;
    let solver: DFSPHSolver = DFSPHSolver::with_parameters(DfsphParameters {
        // salva iterates `for i in 0..max { error; if error <= tol && i >= min { break }; correct }`;
        // sph counts error evaluations, so salva's minimum is one less.
        min_pressure_iter: p.min_iterations.saturating_sub(1),
        max_pressure_iter: p.max_iterations,
        // Both: the mean over all particles of max(ρ*/ρ0 − 1, 0).
        max_density_error: p.tolerance,
        min_divergence_iter: 0,
        max_divergence_iter: p.max_iterations,
        // salva compares the mean positive density rate / ρ0 with this × 0.01 / dt; sph compares
        // it times dt with its divergence tolerance.
        max_divergence_error: p.divergence_tolerance * 100.0,
    });
    let mut world = LiquidWorld::new(solver, particle_radius, smoothing_factor, 1.0);

    let positions = fluid_lattice(p);
    let fluid_count = positions.len();
    let mut fluid = Fluid::new(
        positions,
        particle_radius,
        p.rest_density,
        InteractionGroups::default(),
    );
    // salva gives each particle 0.8 (2r)³ of volume (SPlisHSPlasH's rule), which starts the
    // block at 0.8 ρ0; the same particle mass as sph's starts it at rest density instead.
    let volume = p.mass / p.rest_density;
    fluid.volumes.iter_mut().for_each(|v| *v = volume);
    if p.kinematic_viscosity > 0.0 {
        // Monaghan's artificial viscosity gives ν = α c h_s / 10 in 3D (h_s the smoothing
        // length); salva's form uses the support radius (= 2 h_s) where Monaghan's uses h_s, so
        // ν = coefficient · α · c · support / 10 with α = 1 and c = 10 m/s (salva's defaults).
        // No viscosity against the walls: the sph walls are frictionless too.
        let coefficient = 10.0 * p.kinematic_viscosity / (SALVA_SPEED_OF_SOUND * p.support);
        fluid
            .nonpressure_forces
            .push(Box::new(ArtificialViscosity::new(coefficient, 0.0)));
    }
    let fluid_handle = world.add_fluid(fluid);
    let wall_offset = p.wall_offset.unwrap_or_else(|| calibrated_wall_offset(p));
    let walls = boundary_shell(p, wall_offset);
    let boundary_count = walls.len();
    let _ = world.add_boundary(Boundary::new(walls, InteractionGroups::default()));

    let initial_front = front(&world.fluids()[fluid_handle]);
    let gravity = Vector::new(p.gravity[0], p.gravity[1], p.gravity[2]);
    let initial_energy = energy(&world.fluids()[fluid_handle], &gravity);
    let mut step_s = Vec::with_capacity(p.steps);
    let mut half_front = f32::NAN;
    let (mut fronts, mut energies) = (Vec::new(), Vec::new());
    let mut reading = 0;
    let mut wall_s = 0.0;
    for step in 0..p.steps {
        let t = Instant::now();
        world.step(p.dt, &gravity);
        let elapsed = t.elapsed().as_secs_f64();
        step_s.push(elapsed);
        wall_s += elapsed; // the step loop only: the readings below are not salva's cost
        if step + 1 == p.steps / 2 {
            half_front = front(&world.fluids()[fluid_handle]);
        }
        // sph steps while its time is below the reading's: read after the step that reaches it.
        let time = (step + 1) as f64 * f64::from(p.dt);
        while reading < p.front_times.len() && time >= p.front_times[reading] - 1e-12 {
            let fluid = &world.fluids()[fluid_handle];
            fronts.push(json_f(surge_front(fluid, p.spacing)));
            energies.push(json_f(energy(fluid, &gravity)));
            reading += 1;
        }
    }
    let peak_rss = proc_status_bytes("VmHWM:");

    let fluid = &world.fluids()[fluid_handle];
    let final_front = front(fluid);
    let max_speed = fluid
        .velocities
        .iter()
        .map(|v| v.norm())
        .fold(0.0f32, |a, b| if b.is_nan() { f32::NAN } else { a.max(b) });
    let slack = p.spacing;
    let outside = fluid
        .positions
        .iter()
        .filter(|x| {
            (0..3).any(|a| !(x[a] >= p.domain_min[a] - slack && x[a] <= p.domain_max[a] + slack))
        })
        .count();
    let first_step_s = step_s[0];
    let rest_s: f64 = step_s[1..].iter().sum();
    let rest_steps = step_s.len() - 1;
    let particle_steps_per_s = if rest_steps > 0 && rest_s > 0.0 {
        (fluid_count * rest_steps) as f64 / rest_s
    } else {
        (fluid_count * step_s.len()) as f64 / wall_s
    };
    let mut sorted = step_s.clone();
    sorted.sort_by(f64::total_cmp);
    let median_step_s = sorted[sorted.len() / 2];

    Ok(format!(
        concat!(
            "{{\"solver\":\"salva3d 0.11 DFSPH\",\"fluid_particles\":{},\"boundary_particles\":{},",
            "\"spacing\":{},\"support\":{},\"dt\":{},\"steps\":{},\"simulated_s\":{},",
            "\"threads\":{},\"tolerance\":{},\"divergence_tolerance\":{},",
            "\"wall_offset_spacings\":{},\"wall_density_ratio\":{},\"wall_density_ratio_half_spacing\":{},",
            "\"wall_s\":{},\"first_step_s\":{},\"median_step_s\":{},",
            "\"particle_steps_per_s\":{},\"initial_front_x\":{},\"half_front_x\":{},",
            "\"front_x\":{},\"max_speed\":{},\"outside\":{},",
            "\"initial_energy_j\":{},\"final_energy_j\":{},",
            "\"baseline_rss_bytes\":{},\"peak_rss_bytes\":{},",
            "\"fronts\":[{}],\"energies_j\":[{}]}}"
        ),
        fluid_count,
        boundary_count,
        p.spacing,
        p.support,
        p.dt,
        p.steps,
        json_f(p.dt as f64 * p.steps as f64),
        p.threads,
        p.tolerance,
        p.divergence_tolerance,
        wall_offset,
        wall_density_ratio(p, wall_offset),
        wall_density_ratio(p, 0.5),
        json_f(wall_s),
        json_f(first_step_s),
        json_f(median_step_s),
        json_f(particle_steps_per_s),
        json_f(initial_front as f64),
        json_f(half_front as f64),
        json_f(final_front as f64),
        json_f(max_speed as f64),
        outside,
        json_f(initial_energy),
        json_f(energy(fluid, &gravity)),
        json_opt(baseline_rss),
        json_opt(peak_rss),
        fronts.join(","),
        energies.join(","),
    ))
}

fn main() -> ExitCode {
    match parse_args().and_then(|p| run(&p)) {
        Ok(line) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("salva-peer: {e}");
            ExitCode::from(2)
        }
    }
}
