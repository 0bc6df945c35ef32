//! `cargo xtask bench-peers`: the dam break in sph (DFSPH and WCSPH) and in salva3d 0.11 (the
//! Rust SPH library, DFSPH), same particles, spacing, kernel radius, time step and density-error
//! tolerance, all threads for both; the physics is compared (particle counts, spacing,
//! tolerance, the surge front after the same simulated time) before the speeds are.
//!
//! Both sides run as child processes, so each run's peak resident memory (`VmHWM`) is its own:
//! salva3d's through `xtask/peers/salva` (a cargo project of its own, with its own lock file,
//! which the main workspace and CI never build), sph's through this same executable with the
//! hidden `--worker` flag (the library, as an application would use it: `sph_scenes::load`,
//! `build`, `Simulation::step`). At every rung of the particle ladder the three runs alternate,
//! `--repeats` times, and the median of each side's particle-steps per second is kept; the cores
//! other processes kept busy during each run are recorded.
//!
//! Then the peak memory at `--memory-particles` (default 1,000,000), 3 steps: sph's WCSPH and
//! DFSPH through the library, WCSPH through the `sph` command (`sph run … --steps 3 --format
//! none`), and salva3d's DFSPH.
//!
//! Writes `bench_peers.csv` (one row per rung and method), `bench_peers_runs.csv` (every run),
//! `bench_peers_memory.csv`, `bench_peers.json` (machine, command, physics check) and the chart
//! `bench_peers.{svg,png}` into `--out` (default `docs/performance`, or `target/bench-peers`
//! with `--quick`), and prints a table.

use crate::chart::{self, Chart, FAMILY, Legend, legend_dashes};
use crate::harness::{
    Session, SpacingTies, Table, Tally, energy, fixed, median, opt_fixed, overrides, positive,
    spacing_for,
};
use crate::machine::{BUSY_CORES, CpuSample};
use anyhow::{Context, Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use serde_json::{Value, json};
use sph_scenes::{LoadedScene, Overrides};
use sph_solver::{Method, Simulation, TimeStepping, WallModel};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The scene both libraries simulate.
const SCENE: &str = "scenes/dam_break.ron";
/// The particle ladder (fluid particles), cut at `--max-particles`.
const LADDER: [u64; 6] = [1_000, 8_000, 27_000, 64_000, 125_000, 216_000];
/// The surge front is this quantile of the fluid's x coordinates (spray does not count).
const FRONT_QUANTILE: f64 = 0.998;
/// The physics check passes when the two DFSPH fronts differ by at most this fraction.
const FRONT_AGREEMENT: f64 = 0.10;
/// A run that gains more than this fraction of its initial energy (kinetic + potential) is
/// flagged: nothing in the dam break adds energy.
const ENERGY_GAIN: f64 = 0.005;
/// A disturbed run shorter than this (s) is run once more.
const RETRY_UNDER_S: f64 = 30.0;
/// Steps of the memory measurement.
const MEMORY_STEPS: usize = 3;
/// Relative path of the salva3d peer project.
const PEER_MANIFEST: &str = "xtask/peers/salva/Cargo.toml";

/// Flags of `cargo xtask bench-peers`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A smoke run: 1000 particles, 0.1 s simulated, one repeat, memory at 8000 particles with
    /// the library only; writes to target/bench-peers.
    #[arg(long)]
    pub quick: bool,
    /// Largest rung of the ladder 1000, 8000, 27000, 64000, 125000, 216000 fluid particles
    /// [default: 27000, or 1000 with --quick].
    #[arg(long, value_name = "N")]
    pub max_particles: Option<u64>,
    /// Runs of each side at each rung (interleaved); the median is reported [default: 3, or 1
    /// with --quick].
    #[arg(long, value_name = "R")]
    pub repeats: Option<usize>,
    /// Simulated seconds of every run; the fronts are compared at its end [default: 0.3, or 0.1
    /// with --quick].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// DFSPH time step (s) at the scene's spacing (0.05 m), scaled with the spacing (constant
    /// Courant number); the same for both libraries.
    #[arg(long, value_name = "S", default_value_t = 0.002)]
    pub dfsph_dt: f32,
    /// Density-error tolerance of both DFSPH solvers: the mean over all particles of
    /// max(ρ/ρ0 − 1, 0) [default: sph's default, 0.001].
    #[arg(long, value_name = "TOL")]
    pub tolerance: Option<f32>,
    /// Threads of both libraries [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Particle count of the peak-memory measurement (sph WCSPH and DFSPH, salva3d DFSPH, 3
    /// steps); 0 skips it [default: 1000000, or 8000 with --quick, sph only].
    #[arg(long, value_name = "N")]
    pub memory_particles: Option<u64>,
    /// Output folder [default: docs/performance, or target/bench-peers with --quick].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// On a shared machine: before each run, wait while other processes keep more than 0.3
    /// cores busy, up to this many seconds in all.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub wait_quiet: f64,
    /// Internal: run one sph configuration (JSON) and print its result as one JSON line.
    #[arg(long, hide = true, value_name = "JSON")]
    pub worker: Option<String>,
}

/// The plan after defaults.
#[derive(Clone, Debug)]
struct Plan {
    ladder: Vec<u64>,
    repeats: usize,
    duration: f64,
    dfsph_dt: f32,
    tolerance: f32,
    threads: usize,
    memory_particles: u64,
    memory_with_cli: bool,
}

impl Plan {
    fn from_args(args: &Args, cores: usize) -> Result<Self> {
        let quick = |smoke, full| if args.quick { smoke } else { full };
        let max = args.max_particles.unwrap_or(quick(1_000, 27_000));
        let ladder: Vec<u64> = LADDER.iter().copied().filter(|&n| n <= max).collect();
        if ladder.is_empty() {
            bail!("--max-particles must be at least {}", LADDER[0]);
        }
        let repeats = args.repeats.unwrap_or(quick(1, 3) as usize);
        anyhow::ensure!(repeats > 0, "--repeats must be at least 1");
        let duration = args.duration.unwrap_or(if args.quick { 0.1 } else { 0.3 });
        let tolerance = sph_solver::PressureSolverSettings::default().tolerance;
        Ok(Self {
            ladder,
            repeats,
            duration: positive("--duration", duration)?,
            dfsph_dt: positive("--dfsph-dt", args.dfsph_dt)?,
            tolerance: positive("--tolerance", args.tolerance.unwrap_or(tolerance))?,
            threads: args.threads.unwrap_or(cores).max(1),
            memory_particles: args.memory_particles.unwrap_or(quick(8_000, 1_000_000)),
            memory_with_cli: !args.quick,
        })
    }
}

/// Which simulation a run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    /// salva3d's DFSPH.
    Salva,
    /// sph's DFSPH.
    Dfsph,
    /// sph's WCSPH (our own rows; no peer).
    Wcsph,
}

impl Side {
    /// Every side, in the order of the enum (the keys, labels and colours follow it).
    const ALL: [Side; 3] = [Side::Salva, Side::Dfsph, Side::Wcsph];
    fn key(self) -> &'static str {
        ["salva3d_dfsph", "sph_dfsph", "sph_wcsph"][self as usize]
    }
    fn label(self) -> &'static str {
        ["salva3d 0.11 DFSPH", "sph DFSPH", "sph WCSPH"][self as usize]
    }
    fn method(self) -> Method {
        [Method::Dfsph, Method::Dfsph, Method::Wcsph][self as usize]
    }
}

/// One rung of the ladder: the spacing and what both sides are told.
#[derive(Clone, Debug)]
struct Rung {
    target: u64,
    spacing: f32,
    /// Time step and step count of the DFSPH runs (both libraries) and of WCSPH.
    dfsph: (f32, usize),
    wcsph: (f32, usize),
    /// The salva3d command line, derived from sph's DFSPH setup.
    salva_args: Vec<String>,
    /// sph's DFSPH setup as built here (for the physics check).
    fluid_particles: u64,
    /// The rung as the summary records it (its support and tolerances for the physics check).
    json: Value,
}

/// What one child process reported (both sides print the same keys).
#[derive(Clone, Debug)]
struct Run {
    side: Side,
    target: u64,
    repeat: usize,
    json: Value,
    /// Cores other processes kept busy while it ran (the child's own CPU time excluded).
    other_cores: Option<f64>,
}

impl Run {
    fn f(&self, key: &str) -> f64 {
        self.json[key].as_f64().unwrap_or(f64::NAN)
    }
    fn u(&self, key: &str) -> u64 {
        self.json[key].as_u64().unwrap_or(0)
    }
    /// The number at `key` where it is finite.
    fn opt(&self, key: &str) -> Option<f64> {
        Some(self.f(key)).filter(|v| v.is_finite())
    }
    /// Whether other processes kept more than [`BUSY_CORES`] busy while it ran (unknown for
    /// runs under half a second: not disturbed).
    fn disturbed(&self) -> bool {
        self.other_cores.is_some_and(|c| c > BUSY_CORES)
    }
    fn status(&self) -> &str {
        self.json["status"].as_str().unwrap_or("ok")
    }
}

/// The median over repeats of one side at one rung (over the undisturbed repeats, if any).
#[derive(Clone, Debug)]
struct Row {
    /// The first run: the physics (the sph runs are deterministic; salva's nearly so).
    first: Run,
    threads: usize,
    /// Median, min and max over the repeats.
    particle_steps_per_s: [f64; 3],
    first_step_s: f64,
    peak_rss: u64,
    other_cores_max: Option<f64>,
    /// Median over the repeats of the cores the run kept busy.
    cpu_cores: f64,
    status: String,
    /// Runs made, and those the timing figures come from (the undisturbed ones, if any).
    repeats: usize,
    timed_repeats: usize,
}

impl Row {
    fn side(&self) -> Side {
        self.first.side
    }
    fn target(&self) -> u64 {
        self.first.target
    }
    fn fluid(&self) -> u64 {
        self.first.u("fluid_particles")
    }
    fn median(&self) -> f64 {
        self.particle_steps_per_s[0]
    }
    fn ms_per_step(&self) -> f64 {
        1e3 * self.fluid() as f64 / self.median()
    }
    /// Wall seconds per simulated second (steps after the first).
    fn wall_per_simulated_s(&self) -> f64 {
        self.ms_per_step() * 1e-3 / self.first.f("dt")
    }
    fn bytes_per_particle(&self) -> f64 {
        self.peak_rss as f64 / self.fluid() as f64
    }
    /// Relative change of kinetic + potential energy over the run.
    fn energy_change(&self) -> f64 {
        let initial = self.first.f("initial_energy_j");
        (self.first.f("final_energy_j") - initial) / initial.abs()
    }
}

/// Memory at `--memory-particles`.
#[derive(Clone, Debug)]
struct MemoryRow {
    how: String,
    method: &'static str,
    particles: u64,
    threads: usize,
    peak_rss: u64,
    steps: usize,
    wall_s: f64,
}

// ---------------------------------------------------------------------------------------------
// The worker: one sph run in this process.

/// One sph run, as the parent asks for it.
#[derive(serde::Serialize, serde::Deserialize)]
struct WorkerSpec {
    scene: PathBuf,
    /// The method's name (`"dfsph"`).
    method: String,
    spacing: f32,
    dt: f32,
    steps: usize,
    tolerance: f32,
    /// The divergence solve's tolerance; `None`: the scene's (older parents send none).
    divergence_tolerance: Option<f32>,
    threads: usize,
}

/// The name of a wall model in the worker's JSON.
fn wall_model_name(model: WallModel) -> &'static str {
    match model {
        WallModel::Projection => "projection",
        WallModel::DensityMap => "density_map",
        WallModel::Particles => "particles",
    }
}

impl WorkerSpec {
    /// The spec as the `--worker` flag carries it (keys sorted, as `json!` writes them).
    fn to_json(&self) -> String {
        serde_json::to_value(self)
            .expect("a worker spec is JSON")
            .to_string()
    }
    fn from_json(text: &str) -> Result<Self> {
        serde_json::from_str(text).context("parsing --worker")
    }
}

/// A field of `/proc/<pid>/status` in bytes (`VmHWM:`, `VmRSS:`).
fn proc_status_bytes(pid: &str, field: &str) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The value at quantile `q` (nearest rank on `(n − 1)·q`; the peer uses the same rule).
fn quantile(values: &mut [f32], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f32::total_cmp);
    let i = ((values.len() - 1) as f64 * q).round() as usize;
    f64::from(values[i.min(values.len() - 1)])
}

fn front(sim: &Simulation) -> f64 {
    let mut xs: Vec<f32> = sim.particles().positions.iter().map(|p| p.x).collect();
    quantile(&mut xs, FRONT_QUANTILE)
}

/// Runs one sph configuration and prints one JSON line (the salva peer's keys and more).
fn worker(spec: &str) -> Result<()> {
    let baseline_rss = proc_status_bytes("self", "VmRSS:");
    let spec = WorkerSpec::from_json(spec)?;
    let method = Method::from_name(&spec.method)
        .with_context(|| format!("parsing --worker: unknown method {:?}", spec.method))?;
    let scene = sph_scenes::load(&spec.scene)
        .with_context(|| format!("loading {}", spec.scene.display()))?;
    let mut setup = scene.build(&overrides(spec.spacing, Some(method)))?;
    setup.config.time_step = spec.dt;
    setup.config.time_stepping = TimeStepping::Fixed;
    setup.config.solver.tolerance = spec.tolerance;
    if let Some(tolerance) = spec.divergence_tolerance {
        setup.config.solver.divergence_tolerance = tolerance;
    }
    let config = setup.config.clone();
    let container = config.container.clone();
    let fluid = setup.positions.len();
    let pool = crate::harness::thread_pool(spec.threads.max(1))?;
    let result = pool.install(|| -> Result<Value> {
        let mut sim = Simulation::new(setup.config, setup.positions, setup.velocities)?;
        let initial_front = front(&sim);
        let initial_energy = energy(sim.last_stats());
        let mut tally = Tally::new(&sim);
        let mut half_front = f64::NAN;
        let mut step_s = Vec::with_capacity(spec.steps);
        let mut status = "ok".to_owned();
        let started = Instant::now();
        for step in 0..spec.steps {
            let t = Instant::now();
            let r = sim.step();
            step_s.push(t.elapsed().as_secs_f64());
            match r {
                Ok(stats) => tally.add(&stats),
                Err(e) => {
                    status = format!("blew up: {e}");
                    break;
                }
            }
            if step + 1 == spec.steps / 2 {
                half_front = front(&sim);
            }
        }
        let wall_s = started.elapsed().as_secs_f64();
        let peak_rss = proc_status_bytes("self", "VmHWM:");
        let taken = step_s.len();
        let rest_s: f64 = step_s.iter().skip(1).sum();
        let particle_steps_per_s = if taken > 1 && rest_s > 0.0 {
            (fluid * (taken - 1)) as f64 / rest_s
        } else {
            (fluid * taken) as f64 / wall_s
        };
        let mut sorted = step_s.clone();
        sorted.sort_by(f64::total_cmp);
        let slack = setup.spacing;
        let outside = container.as_ref().map_or(0, |c| {
            sim.particles()
                .positions
                .iter()
                .filter(|p| (0..3).any(|a| !(p[a] >= c.min[a] - slack && p[a] <= c.max[a] + slack)))
                .count()
        });
        Ok(json!({
            "solver": format!("sph {}", spec.method),
            "status": status,
            "fluid_particles": fluid,
            "boundary_particles": 0,
            "wall_model": wall_model_name(config.wall_model),
            "spacing": setup.spacing,
            "support": config.support_radius,
            "mass": config.particle_mass,
            "dt": spec.dt,
            "steps": taken,
            "simulated_s": sim.time(),
            "threads": spec.threads,
            "tolerance": config.solver.tolerance,
            "divergence_tolerance": config.solver.divergence_tolerance,
            "min_iterations": config.solver.min_iterations,
            "max_iterations": config.solver.max_iterations,
            "wall_s": wall_s,
            "first_step_s": step_s.first().copied().unwrap_or(f64::NAN),
            "median_step_s": sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
            "particle_steps_per_s": particle_steps_per_s,
            "mean_iterations": tally.mean_iterations(),
            "mean_density_error": tally.mean_density_error(),
            "initial_front_x": initial_front,
            "half_front_x": half_front,
            "front_x": front(&sim),
            "max_speed": sim.last_stats().max_speed,
            "initial_energy_j": initial_energy,
            "final_energy_j": energy(sim.last_stats()),
            "outside": outside,
            "heap_bytes": sim.heap_bytes(),
            "baseline_rss_bytes": baseline_rss,
            "peak_rss_bytes": peak_rss,
        }))
    })?;
    println!("{result}");
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The parent: ladder, peer, children, outputs.

/// Runs a child to completion and parses the last line of its stdout as JSON (adding
/// `cpu_cores_used`, the child's CPU time over its wall time); returns it with the cores other
/// processes kept busy meanwhile.
pub(crate) fn run_child(mut cmd: Command, what: &str) -> Result<(Value, Option<f64>)> {
    let (before, started) = (CpuSample::now(), Instant::now());
    let output = cmd
        .stderr(Stdio::inherit())
        .output()
        .with_context(|| format!("starting {what}"))?;
    let elapsed = started.elapsed().as_secs_f64();
    let samples = before.zip(CpuSample::now());
    let child_cores = samples.map(|(a, b)| a.children_cores(&b, elapsed));
    let other = samples
        .and_then(|(a, b)| a.other_cores(&b))
        .zip(child_cores)
        .map(|(all, child)| (all - child).max(0.0));
    if !output.status.success() {
        bail!("{what} failed ({})", output.status);
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .ok_or_else(|| anyhow!("{what} printed no JSON line"))?;
    let mut json: Value =
        serde_json::from_str(line).with_context(|| format!("parsing the output of {what}"))?;
    // The child's own CPU time over its wall time: how many cores it kept busy (setup included).
    if let (Some(obj), Some(cores)) = (json.as_object_mut(), child_cores) {
        obj.insert("cpu_cores_used".into(), json!(cores));
    }
    Ok((json, other))
}

fn vec_arg(v: [f32; 3]) -> String {
    format!("{},{},{}", v[0], v[1], v[2])
}

/// Builds sph's DFSPH setup at the rung's spacing and derives salva's command line from it.
fn rung(scene: &LoadedScene, target: u64, plan: &Plan) -> Result<Rung> {
    let (spacing, _) = spacing_for(scene, target, SpacingTies::NearestGuess)?;
    let base_spacing = scene.spacing(&Overrides::default());
    let mut setup = scene.build(&overrides(spacing, Some(Method::Dfsph)))?;
    setup.config.solver.tolerance = plan.tolerance;
    let c = &setup.config;
    let scale = |dt: f32| dt * spacing / base_spacing;
    let steps = |dt: f32| ((plan.duration / f64::from(dt)).round() as usize).max(2);
    let [dfsph, wcsph] =
        [plan.dfsph_dt, scene.scene.time.dt].map(|dt| (scale(dt), steps(scale(dt))));
    let s = &c.solver;
    let salva_args = salva_args(&setup, dfsph.0, dfsph.1, plan.threads)
        .with_context(|| format!("{SCENE}: the peer needs a tank"))?;
    let json = json!({
        "target": target,
        "spacing": spacing,
        "support": c.support_radius,
        "mass": c.particle_mass,
        "dfsph_dt": dfsph.0,
        "dfsph_steps": dfsph.1,
        "wcsph_dt": wcsph.0,
        "wcsph_steps": wcsph.1,
        "min_iterations": s.min_iterations,
        "max_iterations": s.max_iterations,
        "divergence_tolerance": s.divergence_tolerance,
        "salva_args": salva_args.join(" "),
    });
    Ok(Rung {
        target,
        spacing,
        dfsph,
        wcsph,
        salva_args,
        fluid_particles: setup.positions.len() as u64,
        json,
    })
}

/// The salva3d peer's command line for sph's `setup`: its tank, its fluid block (the lattice's
/// bounding box, half a spacing out), particle mass, kernel support, viscosity and DFSPH
/// tolerances, at step `dt` for `steps` steps on `threads` threads.
pub(crate) fn salva_args(
    setup: &sph_scenes::Setup,
    dt: f32,
    steps: usize,
    threads: usize,
) -> Result<Vec<String>> {
    let c = &setup.config;
    let spacing = setup.spacing;
    let container = c
        .container
        .as_ref()
        .ok_or_else(|| anyhow!("the scene has no domain"))?;
    let mut lo = [f32::MAX; 3];
    let mut hi = [f32::MIN; 3];
    for p in &setup.positions {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a] - 0.5 * spacing);
            hi[a] = hi[a].max(p[a] + 0.5 * spacing);
        }
    }
    let s = &c.solver;
    Ok([
        ("domain-min", vec_arg(container.min.to_array())),
        ("domain-max", vec_arg(container.max.to_array())),
        ("block-min", vec_arg(lo)),
        ("block-max", vec_arg(hi)),
        ("spacing", spacing.to_string()),
        ("rest-density", c.rest_density.to_string()),
        ("mass", c.particle_mass.to_string()),
        ("support", c.support_radius.to_string()),
        (
            "kinematic-viscosity",
            (c.viscosity / c.rest_density).to_string(),
        ),
        ("gravity", vec_arg(c.gravity.to_array())),
        ("dt", dt.to_string()),
        ("steps", steps.to_string()),
        ("tolerance", s.tolerance.to_string()),
        ("divergence-tolerance", s.divergence_tolerance.to_string()),
        ("min-iterations", s.min_iterations.to_string()),
        ("max-iterations", s.max_iterations.to_string()),
        ("threads", threads.to_string()),
    ]
    .into_iter()
    .flat_map(|(k, v)| [format!("--{k}"), v])
    .collect())
}

/// Builds the salva3d peer (its own lock file, its own target folder); returns its binary and
/// the build's wall time.
pub(crate) fn build_peer(root: &Path) -> Result<(PathBuf, f64)> {
    let target_dir = root.join("target").join("peers");
    let started = Instant::now();
    let status = Command::new(crate::harness::cargo())
        .args(["build", "--release", "--locked", "--manifest-path"])
        .arg(root.join(PEER_MANIFEST))
        .arg("--target-dir")
        .arg(&target_dir)
        .status()
        .context("running cargo to build the salva3d peer")?;
    if !status.success() {
        bail!(
            "building the salva3d peer ({PEER_MANIFEST}) failed ({status}); it needs crates.io \
             once to fetch salva3d 0.11 and nalgebra"
        );
    }
    let bin = target_dir
        .join("release")
        .join(format!("salva-peer{}", std::env::consts::EXE_SUFFIX));
    Ok((bin, started.elapsed().as_secs_f64()))
}

/// The median row of one side's runs at one rung.
fn summarise(runs: &[&Run], threads: usize) -> Row {
    // The undisturbed runs if there are any (other processes only ever slow a run down).
    let quiet: Vec<&Run> = runs.iter().copied().filter(|r| !r.disturbed()).collect();
    let timed = if quiet.is_empty() { runs } else { &quiet[..] };
    let median_of = |key: &str| median(&mut timed.iter().map(|r| r.f(key)).collect::<Vec<_>>());
    let pss: Vec<f64> = timed.iter().map(|r| r.f("particle_steps_per_s")).collect();
    let min = pss.iter().copied().fold(f64::INFINITY, f64::min);
    let max = pss.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let peak_rss = runs.iter().map(|r| r.u("peak_rss_bytes")).max();
    let failed = runs.iter().map(|r| r.status()).find(|s| *s != "ok");
    Row {
        first: runs[0].clone(),
        threads,
        particle_steps_per_s: [median_of("particle_steps_per_s"), min, max],
        first_step_s: median_of("first_step_s"),
        peak_rss: peak_rss.unwrap_or(0),
        other_cores_max: timed.iter().filter_map(|r| r.other_cores).reduce(f64::max),
        cpu_cores: median_of("cpu_cores_used"),
        status: failed.unwrap_or("ok").to_owned(),
        repeats: runs.len(),
        timed_repeats: timed.len(),
    }
}

/// Compares salva's DFSPH run with sph's at one rung: the summary's record of it and the
/// report's line.
fn check(rung: &Rung, [salva, ours, wcsph]: [&Row; 3], plan: &Plan) -> (Value, String) {
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * b.abs().max(1e-12);
    let (s, o) = (&salva.first, &ours.first);
    let counts_equal = salva.fluid() == ours.fluid() && ours.fluid() == rung.fluid_particles;
    let spacing_equal = close(s.f("spacing"), o.f("spacing"));
    let ours_f = |k: &str| rung.json[k].as_f64().unwrap_or(f64::NAN);
    let support_equal = close(s.f("support"), ours_f("support"));
    let tolerance_equal = close(s.f("tolerance"), f64::from(plan.tolerance))
        && close(s.f("divergence_tolerance"), ours_f("divergence_tolerance"));
    let front = |r: &Row| r.first.f("front_x");
    let front_difference = (front(salva) - front(ours)).abs() / front(ours);
    let wcsph_difference = (front(salva) - front(wcsph)).abs() / front(wcsph);
    let energy_change = [salva, ours, wcsph].map(Row::energy_change);
    let (n_salva, n_ours, outside) = (salva.fluid(), ours.fluid(), s.u("outside"));
    let (salva_status, our_status) = (&salva.status, &ours.status);
    let mut reasons: Vec<String> = [
        (
            !counts_equal,
            format!("fluid particle counts differ ({n_salva} vs {n_ours})"),
        ),
        (
            !spacing_equal || !support_equal,
            "spacing or kernel radius differ".to_owned(),
        ),
        (!tolerance_equal, "tolerances differ".to_owned()),
        (
            outside > 0,
            format!("{outside} salva3d particles leaked through its one-layer walls"),
        ),
        (
            salva_status != "ok" || our_status != "ok",
            format!("a run failed: {salva_status} / {our_status}"),
        ),
    ]
    .into_iter()
    .filter_map(|(differ, reason)| differ.then_some(reason))
    .collect();
    let fronts_agree = front_difference.is_finite() && front_difference <= FRONT_AGREEMENT;
    if !fronts_agree {
        // Nothing in the scene adds energy (gravity, walls and viscosity only take it): a side
        // that gains energy has a front that is not physical.
        let gainers: Vec<String> = [(salva, energy_change[0]), (ours, energy_change[1])]
            .iter()
            .filter(|(_, d)| *d > ENERGY_GAIN)
            .map(|(r, d)| format!("{} gained {:+.1} % energy", r.side().label(), 100.0 * d))
            .collect();
        let why = if gainers.is_empty() {
            "the wall models differ (salva3d: one layer of boundary particles; sph: density-map \
             walls) and so do the viscosity models (salva3d: artificial viscosity set to the same \
             ν; sph: Müller's Laplacian)"
                .to_owned()
        } else {
            format!(
                "{} over the run, which nothing in the scene can supply",
                gainers.join(", ")
            )
        };
        reasons.push(format!(
            "the DFSPH fronts differ by {:.1} % (over {:.0} %; salva3d vs sph WCSPH: {:.1} %): {why}",
            100.0 * front_difference,
            100.0 * FRONT_AGREEMENT,
            100.0 * wcsph_difference,
        ));
    }
    let agree = reasons.is_empty();
    let note = reasons.join("; ");
    let yes = |b: bool| if b { "same" } else { "DIFFERENT" };
    let line = format!(
        "  {:>7} particles: counts {}, spacing {}, kernel radius {}, tolerances {}; front {:.3} \
         -> {:.3} m (salva3d) vs {:.3} -> {:.3} m (sph), difference {:.1} % (sph WCSPH {:.3} m, \
         {:.1} %); energy {:+.1} % / {:+.1} % (WCSPH {:+.1} %): {}{}",
        rung.target,
        yes(counts_equal),
        yes(spacing_equal),
        yes(support_equal),
        yes(tolerance_equal),
        s.f("initial_front_x"),
        front(salva),
        o.f("initial_front_x"),
        front(ours),
        100.0 * front_difference,
        front(wcsph),
        100.0 * wcsph_difference,
        100.0 * energy_change[0],
        100.0 * energy_change[1],
        100.0 * energy_change[2],
        if agree { "AGREE" } else { "DO NOT AGREE" },
        if note.is_empty() {
            String::new()
        } else {
            format!(" ({note})")
        }
    );
    let json = json!({
        "target": rung.target,
        "agree": agree,
        "counts_equal": counts_equal,
        "spacing_equal": spacing_equal,
        "support_equal": support_equal,
        "tolerance_equal": tolerance_equal,
        "initial_front_x": { "salva3d": s.f("initial_front_x"), "sph": o.f("initial_front_x") },
        "half_front_x": { "salva3d": s.f("half_front_x"), "sph": o.f("half_front_x") },
        "front_x": { "salva3d": front(salva), "sph": front(ours) },
        "front_difference": front_difference,
        "sph_wcsph_front_x": front(wcsph),
        "salva_vs_sph_wcsph_front_difference": wcsph_difference,
        "energy_change": {
            "salva3d": energy_change[0],
            "sph_dfsph": energy_change[1],
            "sph_wcsph": energy_change[2],
        },
        "salva_outside": s.u("outside"),
        "note": note,
    });
    (json, line)
}

/// One progress line per run.
fn report_run(run: &Run, retrying: bool) {
    eprintln!(
        "  {:<20} {:>7} fluid {:>6} boundary  {:>5} steps  {:>10.0} particle-steps/s  front \
         {:.3} m  peak {:>6.1} MiB{}{}{}",
        run.side.label(),
        run.u("fluid_particles"),
        run.u("boundary_particles"),
        run.u("steps"),
        run.f("particle_steps_per_s"),
        run.f("front_x"),
        run.u("peak_rss_bytes") as f64 / 1048576.0,
        run.other_cores
            .filter(|&c| c > BUSY_CORES)
            .map(|c| format!("  (other processes busy on {c:.2} cores)"))
            .unwrap_or_default(),
        match run.status() {
            "ok" => String::new(),
            status => format!("  {status}"),
        },
        if retrying { "  -> once more" } else { "" }
    );
}

/// Runs a command, polling `/proc/<pid>/status` for its peak resident memory.
fn peak_rss_of(mut cmd: Command) -> Result<(u64, f64)> {
    let started = Instant::now();
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .context("starting the memory measurement")?;
    let pid = child.id().to_string();
    let mut peak = 0;
    let status = loop {
        if let Some(v) = proc_status_bytes(&pid, "VmHWM:") {
            peak = peak.max(v);
        }
        if let Some(status) = child.try_wait()? {
            break status;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    anyhow::ensure!(status.success(), "the memory measurement failed ({status})");
    Ok((peak, started.elapsed().as_secs_f64()))
}

/// Runs the ladder and the memory measurement; writes every output.
pub fn run(args: Args) -> Result<()> {
    if let Some(spec) = &args.worker {
        return worker(spec);
    }
    let default_out = if args.quick {
        "target/bench-peers"
    } else {
        "docs/performance"
    };
    let mut session = Session::start(args.out.as_deref(), default_out, args.wait_quiet)?;
    let plan = Plan::from_args(&args, session.machine.cores)?;
    let root = session.root.clone();
    let scene_path = root.join(SCENE);
    let scene = crate::harness::load_scene(&root, SCENE)?;
    let me = std::env::current_exe().context("locating the xtask executable")?;
    let log = |line: String| eprintln!("{line}");

    eprintln!(
        "bench-peers: dam break ({SCENE}), ladder {:?} fluid particles, {} repeats, {} s \
         simulated, {} threads, on {}",
        plan.ladder,
        plan.repeats,
        plan.duration,
        plan.threads,
        session.machine.describe()
    );
    session.warn_if_busy(log);
    eprintln!("building the salva3d peer ({PEER_MANIFEST}) ...");
    let (peer, build_s) = build_peer(&root)?;
    eprintln!("salva3d peer ready in {build_s:.1} s");

    // A side's run at a rung: the salva3d peer, or this executable running one sph
    // configuration.
    let command = |side: Side, r: &Rung| {
        if side == Side::Salva {
            let mut cmd = Command::new(&peer);
            cmd.args(&r.salva_args);
            return cmd;
        }
        let (dt, steps) = [r.dfsph, r.wcsph][(side == Side::Wcsph) as usize];
        let spec = WorkerSpec {
            scene: scene_path.clone(),
            method: side.method().name().to_owned(),
            spacing: r.spacing,
            dt,
            steps,
            tolerance: plan.tolerance,
            divergence_tolerance: None,
            threads: plan.threads,
        };
        let mut cmd = Command::new(&me);
        cmd.args(["bench-peers", "--worker", &spec.to_json()]);
        cmd
    };
    let started = Instant::now();
    let rungs: Vec<Rung> = plan
        .ladder
        .iter()
        .map(|&n| rung(&scene, n, &plan))
        .collect::<Result<_>>()?;
    let mut runs: Vec<Run> = Vec::new();
    for r in &rungs {
        for repeat in 0..plan.repeats {
            // Alternate which side goes first, so that a slow phase of the machine does not
            // always fall on the same side.
            let mut order = Side::ALL.to_vec();
            if repeat % 2 == 1 {
                order.reverse();
            }
            for side in order {
                let what = format!("{} at {} particles", side.label(), r.target);
                // A run that other processes disturbed, and that is cheap to repeat, is run
                // once more; both are kept, and the summary prefers undisturbed runs.
                let attempts = session.repeat_while_disturbed(1, &log, |attempt| {
                    let t = Instant::now();
                    let (json, other_cores) = run_child(command(side, r), &what)?;
                    let run = Run {
                        side,
                        target: r.target,
                        repeat,
                        json,
                        other_cores,
                    };
                    let retry = attempt == 0
                        && run.disturbed()
                        && t.elapsed() < Duration::from_secs_f64(RETRY_UNDER_S);
                    report_run(&run, retry);
                    Ok((run, retry))
                })?;
                runs.extend(attempts);
            }
        }
    }

    let mut rows = Vec::new();
    let mut checks = Vec::new();
    for r in &rungs {
        let by_side = Side::ALL.map(|side| {
            let of: Vec<&Run> = runs
                .iter()
                .filter(|x| x.side == side && x.target == r.target)
                .collect();
            summarise(&of, plan.threads)
        });
        checks.push(check(r, [&by_side[0], &by_side[1], &by_side[2]], &plan));
        rows.extend(by_side);
    }
    let ladder_s = started.elapsed().as_secs_f64();

    // Peak memory at a large count: the library (Simulation alone), salva3d (its boundary
    // particles included) and the `sph` command, the same 3 steps.
    let mut memory = Vec::new();
    if plan.memory_particles > 0 {
        let mut r = rung(&scene, plan.memory_particles, &plan)?;
        (r.dfsph.1, r.wcsph.1) = (MEMORY_STEPS, MEMORY_STEPS);
        if let Some(i) = r.salva_args.iter().position(|a| a == "--steps") {
            r.salva_args[i + 1] = MEMORY_STEPS.to_string();
        }
        let count = r.fluid_particles;
        // A smoke run measures sph only.
        let sides =
            &[Side::Wcsph, Side::Dfsph, Side::Salva][..if plan.memory_with_cli { 3 } else { 2 }];
        for &side in sides {
            let (name, method) = match side {
                Side::Salva => ("salva3d".to_owned(), side.key()),
                _ => (
                    format!("sph {}", side.method().name()),
                    side.method().name(),
                ),
            };
            let what = format!("{name} memory at {count} particles");
            eprintln!("{what} ...");
            let t = Instant::now();
            let (json, _) = run_child(command(side, &r), &what)?;
            let number = |k: &str| json[k].as_u64();
            memory.push(MemoryRow {
                how: match side {
                    Side::Salva => format!(
                        "salva3d peer, {} boundary particles",
                        number("boundary_particles").unwrap_or(0)
                    ),
                    _ => "library (Simulation::step)".to_owned(),
                },
                method,
                particles: number("fluid_particles").unwrap_or(count),
                threads: plan.threads,
                peak_rss: number("peak_rss_bytes").unwrap_or(0),
                steps: MEMORY_STEPS,
                wall_s: t.elapsed().as_secs_f64(),
            });
        }
        if plan.memory_with_cli {
            memory.extend(cli_memory(&root, r.spacing, count, &plan)?);
        }
    }
    let wall = started.elapsed().as_secs_f64();

    // Outputs.
    session.write("bench_peers.csv", &rows_csv(&rows))?;
    session.write("bench_peers_runs.csv", &runs_csv().csv(&runs))?;
    session.write("bench_peers_memory.csv", &memory_csv().csv(&memory))?;
    let mut summary = session.summary(json!({
        "load_average_1min": session.load_json(),
        "scene": SCENE,
        "threads": plan.threads,
        "repeats": plan.repeats,
        "simulated_s": plan.duration,
        "dfsph_dt_at_scene_spacing": plan.dfsph_dt,
        "tolerance": plan.tolerance,
        "peer_build_s": build_s,
        "ladder_wall_s": ladder_s,
        "wall_s": wall,
        "seconds_waited_for_a_quiet_machine": session.waited_s(),
        "rungs": rungs.iter().map(|r| &r.json).collect::<Vec<_>>(),
        "physics_check": checks.iter().map(|c| &c.0).collect::<Vec<_>>(),
        "ratio_sph_dfsph_over_salva": rungs.iter().map(|r| json!({
            "target": r.target, "ratio": ratio_of(&rows, r.target)
        })).collect::<Vec<_>>(),
    }));
    summary["machine"]["description"] = json!(session.machine.describe());
    session.write_json("bench_peers.json", &summary)?;
    let busiest = runs
        .iter()
        .filter_map(|r| r.other_cores)
        .fold(0.0f64, f64::max);
    let caption = format!(
        "{}; {} s simulated, tolerance {}, median of {}; other processes busy on up to \
         {busiest:.1} cores",
        session.caption(),
        plan.duration,
        plan.tolerance,
        plan.repeats
    );
    let step_ratio = f64::from(plan.dfsph_dt) / f64::from(scene.scene.time.dt);
    let chart = PeersChart {
        caption: &caption,
        rows: &rows,
        step_ratio,
    };
    session.draw("bench_peers", &chart)?;

    println!(
        "physics check (salva3d DFSPH vs sph DFSPH, surge front = {:.1}th percentile of x after \
         {} s; agreement within {:.0} %):",
        FRONT_QUANTILE * 100.0,
        plan.duration,
        FRONT_AGREEMENT * 100.0
    );
    for (_, line) in &checks {
        println!("{line}");
    }
    println!();
    print!("{}", table(&rows).text(&rows));
    println!();
    print!("{}", memory_report(&memory));
    println!(
        "\nsalva3d peer build {build_s:.1} s; ladder {ladder_s:.1} s ({:.1} s of it waiting for a \
         quiet machine); ladder and memory {wall:.1} s; wrote {}",
        session.waited_s(),
        session.written()
    );
    Ok(())
}

/// Peak memory of the `sph` command at `spacing` (built here), if it builds.
fn cli_memory(root: &Path, spacing: f32, count: u64, plan: &Plan) -> Result<Option<MemoryRow>> {
    let sph = match crate::harness::build_sph(root, false) {
        Ok(sph) => sph,
        Err(e) => {
            eprintln!("warning: {e:#}; memory measured through the library only");
            return Ok(None);
        }
    };
    let args =
        format!("run {SCENE} --spacing {spacing} --steps {MEMORY_STEPS} --format none --quiet");
    let mut cmd = Command::new(&sph);
    let threads = plan.threads.to_string();
    cmd.current_dir(root)
        .args(args.split(' '))
        .args(["--threads", &threads]);
    let (peak, wall_s) = peak_rss_of(cmd)?;
    Ok(Some(MemoryRow {
        how: format!("sph {args}"),
        method: "wcsph",
        particles: count,
        threads: plan.threads,
        peak_rss: peak,
        steps: MEMORY_STEPS,
        wall_s,
    }))
}

/// sph DFSPH's median particle-steps per second over salva's at a rung.
fn ratio_of(rows: &[Row], target: u64) -> Option<f64> {
    let median = |side| {
        let mut of_side = rows.iter().filter(|r| r.side() == side);
        of_side.find(|r| r.target() == target).map(Row::median)
    };
    Some(median(Side::Dfsph)? / median(Side::Salva)?)
}

/// The medians of every side at every rung.
fn rows_csv(rows: &[Row]) -> String {
    let ratio = |r: &Row| match r.side() {
        Side::Salva => Some(1.0),
        Side::Dfsph => ratio_of(rows, r.target()),
        Side::Wcsph => None,
    };
    // The first run's figures at `key`: a count, a number, a number where it is finite.
    let u = |key: &'static str| move |r: &Row| r.first.u(key).to_string();
    let f = |key: &'static str| move |r: &Row| r.first.f(key);
    let opt = |key: &'static str| move |r: &Row| r.first.opt(key);
    Table::<Row>::new()
        .col("target_particles", |r| r.target().to_string())
        .col("solver", |r| r.side().key().to_owned())
        .col("threads", |r| r.threads.to_string())
        .col("fluid_particles", |r| r.fluid().to_string())
        .col("boundary_particles", u("boundary_particles"))
        .fixed("spacing", 6, f("spacing"))
        .fixed("dt", 7, f("dt"))
        .col("steps", u("steps"))
        .col("runs", |r| r.repeats.to_string())
        .col("timed_runs", |r| r.timed_repeats.to_string())
        .fixed("particle_steps_per_s", 0, |r| r.particle_steps_per_s[0])
        .fixed("particle_steps_per_s_min", 0, |r| r.particle_steps_per_s[1])
        .fixed("particle_steps_per_s_max", 0, |r| r.particle_steps_per_s[2])
        .fixed("ms_per_step", 4, Row::ms_per_step)
        .fixed("wall_s_per_simulated_s", 3, Row::wall_per_simulated_s)
        .fixed("first_step_s", 4, |r| r.first_step_s)
        .opt_fixed("mean_iterations", 2, opt("mean_iterations"))
        .opt_fixed("mean_density_error", 6, opt("mean_density_error"))
        .col("peak_rss_bytes", |r| r.peak_rss.to_string())
        .col("baseline_rss_bytes", u("baseline_rss_bytes"))
        .fixed("bytes_per_particle", 0, Row::bytes_per_particle)
        .fixed("initial_front_x", 4, f("initial_front_x"))
        .fixed("half_front_x", 4, f("half_front_x"))
        .fixed("front_x", 4, f("front_x"))
        .fixed("max_speed", 3, f("max_speed"))
        .col("outside", u("outside"))
        .fixed("energy_change", 5, Row::energy_change)
        .fixed("cpu_cores_used", 2, |r| r.cpu_cores)
        .opt_fixed("other_cores_busy_max", 2, |r| r.other_cores_max)
        .opt_fixed("ratio_vs_salva3d", 2, ratio)
        .col("status", |r| r.status.replace(',', ";"))
        .csv(rows)
}

/// Every run.
fn runs_csv() -> Table<'static, Run> {
    Table::new()
        .col("target_particles", |r: &Run| r.target.to_string())
        .col("solver", |r| r.side.key().to_owned())
        .col("repeat", |r| r.repeat.to_string())
        .col("fluid_particles", |r| r.u("fluid_particles").to_string())
        .col("steps", |r| r.u("steps").to_string())
        .fixed("wall_s", 4, |r| r.f("wall_s"))
        .fixed("first_step_s", 5, |r| r.f("first_step_s"))
        .fixed("median_step_s", 6, |r| r.f("median_step_s"))
        .fixed("particle_steps_per_s", 0, |r| r.f("particle_steps_per_s"))
        .fixed("front_x", 4, |r| r.f("front_x"))
        .col("peak_rss_bytes", |r| r.u("peak_rss_bytes").to_string())
        .fixed("cpu_cores_used", 2, |r| r.f("cpu_cores_used"))
        .opt_fixed("other_cores_busy", 2, |r| r.other_cores)
        .col("status", |r| r.status().replace(',', ";"))
}

/// The peak memory measurements.
fn memory_csv() -> Table<'static, MemoryRow> {
    Table::new()
        .col("how", |m: &MemoryRow| {
            format!("\"{}\"", m.how.replace('"', "'"))
        })
        .col("method", |m| m.method.to_owned())
        .col("particles", |m| m.particles.to_string())
        .col("threads", |m| m.threads.to_string())
        .col("steps", |m| m.steps.to_string())
        .col("peak_rss_bytes", |m| m.peak_rss.to_string())
        .fixed("bytes_per_particle", 0, |m| {
            m.peak_rss as f64 / m.particles as f64
        })
        .fixed("wall_s", 2, |m| m.wall_s)
}

/// The printed table of the medians.
fn table(rows: &[Row]) -> Table<'_, Row> {
    let ratio = |r: &Row| match r.side() {
        Side::Dfsph => ratio_of(rows, r.target()).map_or(String::new(), |x| format!("{x:.1}x")),
        _ => String::new(),
    };
    Table::new()
        .aligned("N", 7, |r: &Row| r.target().to_string())
        .aligned("solver", -19, |r| r.side().label().to_owned())
        .aligned("threads", 7, |r| r.threads.to_string())
        .aligned("fluid", 7, |r| r.fluid().to_string())
        .aligned("boundary", 8, |r| {
            r.first.u("boundary_particles").to_string()
        })
        .aligned("steps", 6, |r| r.first.u("steps").to_string())
        .aligned("particle-st/s", 13, |r| fixed(r.median(), 0))
        .aligned("ms/step", 10, |r| fixed(r.ms_per_step(), 3))
        .aligned("wall/sim", 9, |r| fixed(r.wall_per_simulated_s(), 2))
        .aligned("iters", 6, |r| opt_fixed(r.first.opt("mean_iterations"), 1))
        .aligned("peak MiB", 9, |r| fixed(r.peak_rss as f64 / 1048576.0, 1))
        .aligned("bytes/part", 10, |r| fixed(r.bytes_per_particle(), 0))
        .aligned("front m", 8, |r| fixed(r.first.f("front_x"), 3))
        .aligned("energy", 7, |r| {
            format!("{:.1}%", 100.0 * r.energy_change())
        })
        .aligned("cores", 5, |r| fixed(r.cpu_cores, 2))
        .aligned("busy", 6, |r| opt_fixed(r.other_cores_max, 2))
        .aligned("ratio", 7, ratio)
        .aligned("", 0, |r| match r.status.as_str() {
            "ok" => String::new(),
            status => format!(" {status}"),
        })
}

fn memory_report(memory: &[MemoryRow]) -> String {
    let mut s = String::from("peak resident memory:\n");
    if memory.is_empty() {
        s.push_str("  (not measured)\n");
    }
    for m in memory {
        let _ = writeln!(
            s,
            "  {:<13} {:>8} particles, {} threads: {:>7.1} MiB = {:>5.0} bytes/particle  [{}]",
            m.method,
            m.particles,
            m.threads,
            m.peak_rss as f64 / 1048576.0,
            m.peak_rss as f64 / m.particles as f64,
            m.how
        );
    }
    s
}

// ---------------------------------------------------------------------------------------------
// The chart.

chart::plot_result!("chart");

fn side_color(side: Side) -> RGBColor {
    let [r, g, b] = [[200, 40, 40], [31, 119, 180], [44, 160, 44]][side as usize];
    RGBColor(r, g, b)
}

/// Particle-steps per second against fluid particles, one line per solver, ratios annotated.
struct PeersChart<'a> {
    caption: &'a str,
    rows: &'a [Row],
    /// DFSPH's step over WCSPH's.
    step_ratio: f64,
}

impl Chart for PeersChart<'_> {
    const WHAT: &'static str = "chart";
    fn size(&self) -> (u32, u32) {
        (1400, 900)
    }
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (caption, rows, step_ratio) = (self.caption, self.rows, self.step_ratio);
        let title = "Dam break: sph against salva3d, fluid particle-steps per second";
        let body = chart::frame(root, (title, 28), (caption, 15), 86)?;
        let (plot_area, legend_area) = body.split_horizontally(1060);

        let points = |side: Side| -> Vec<(f64, f64)> {
            rows.iter()
                .filter(|r| r.side() == side && r.median().is_finite() && r.median() > 0.0)
                .map(|r| (r.fluid() as f64, r.median()))
                .collect()
        };
        let all = Side::ALL.into_iter().flat_map(points);
        let [(xmin, xmax), (ymin, ymax)] =
            chart::log_extent(all).unwrap_or([(1e3, 1e5), (1e5, 1e7)]);
        let x_range = (xmin / 1.6)..(xmax * 1.6);
        // Issue #7's target: 10x salva3d's DFSPH.
        let target: Vec<(f64, f64)> = (points(Side::Salva).into_iter())
            .map(|(x, y)| (x, 10.0 * y))
            .collect();
        let ymax = target.iter().map(|p| p.1).fold(ymax, f64::max);
        let y_range = (ymin / 2.0)..(ymax * 3.0);
        let mut plot = chart::log_log_chart(
            &plot_area,
            (&x_range, &y_range),
            &[],
            ("fluid particles", "fluid particle-steps per second"),
        )?;
        for side in Side::ALL {
            let color = side_color(side);
            let line = points(side);
            plot.draw_series(LineSeries::new(line.clone(), color.stroke_width(3)))
                .plot()?;
            let area = plot.plotting_area();
            for &p in &line {
                match side {
                    Side::Salva => area.draw(
                        &(EmptyElement::at(p) + Rectangle::new([(-6, -6), (6, 6)], color.filled())),
                    ),
                    Side::Dfsph => area.draw(&Circle::new(p, 6, color.filled())),
                    Side::Wcsph => area.draw(&TriangleMarker::new(p, 7, color.filled())),
                }
                .plot()?;
            }
        }
        plot.draw_series(DashedLineSeries::new(
            target,
            10,
            7,
            side_color(Side::Dfsph).stroke_width(2),
        ))
        .plot()?;
        // The ratio over salva3d above each sph DFSPH point.
        for r in rows.iter().filter(|r| r.side() == Side::Dfsph) {
            if let Some(ratio) = ratio_of(rows, r.target()).filter(|x| x.is_finite()) {
                plot.draw_series(std::iter::once(
                    EmptyElement::at((r.fluid() as f64, r.median()))
                        + Text::new(
                            format!("{ratio:.1}x salva3d"),
                            (-40, -30),
                            (FAMILY, 17)
                                .into_font()
                                .style(FontStyle::Bold)
                                .color(&side_color(Side::Dfsph)),
                        ),
                ))
                .plot()?;
            }
        }

        let mut legend = Legend::new(&legend_area, 30, (32, 28));
        legend.heading("Solver (all threads)")?;
        for side in Side::ALL {
            legend.entry(&[side.label()], |area, (x, y)| {
                chart::path(
                    area,
                    [(x, y), (x + 46, y)],
                    side_color(side).stroke_width(3),
                )
            })?;
        }
        legend.entry(&["10x salva3d (issue #7)"], |area, at| {
            legend_dashes(area, at, side_color(Side::Dfsph).stroke_width(2))
        })?;
        legend.gap(10);
        let steps_line = format!("WCSPH takes {step_ratio:.0}x smaller steps");
        let text = (FAMILY, 15).into_font();
        for (k, line) in [
            "DFSPH: same particles, spacing,",
            "kernel radius, time step and",
            "density tolerance. salva3d",
            "walls: one layer of boundary",
            "particles (not counted);",
            "sph: density-map walls.",
            &steps_line,
            "(acoustic CFL).",
        ]
        .iter()
        .enumerate()
        {
            chart::text(
                &legend_area,
                line,
                (10, legend.y + 20 * k as i32),
                text.clone(),
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_is_nearest_rank() {
        let mut v: Vec<f32> = (0..1000).map(|i| i as f32).collect();
        assert_eq!(quantile(&mut v, 0.998), 997.0);
        assert_eq!(quantile(&mut [3.0, 1.0, 2.0], 0.5), 2.0);
        assert!(quantile(&mut [], 0.5).is_nan());
        // The summaries write a missing front as null.
        assert_eq!(json!({ "x": f64::NAN }), json!({ "x": null }));
    }

    #[test]
    fn worker_spec_round_trips() {
        let spec = WorkerSpec {
            scene: PathBuf::from("scenes/dam_break.ron"),
            method: "dfsph".to_owned(),
            spacing: 0.05,
            dt: 0.002,
            steps: 10,
            tolerance: 0.001,
            divergence_tolerance: Some(0.001),
            threads: 2,
        };
        let back = WorkerSpec::from_json(&spec.to_json()).unwrap();
        assert_eq!(back.divergence_tolerance, Some(0.001));
        assert_eq!(back.method, "dfsph");
        assert_eq!(back.steps, 10);
        assert_eq!(back.spacing, 0.05);
        assert_eq!(back.scene, spec.scene);
    }

    #[test]
    fn rungs_give_the_salva_peer_the_same_scene() {
        let root = crate::harness::workspace_root();
        let scene = sph_scenes::load(root.join(SCENE)).unwrap();
        let args = crate::harness::parse_args(&["--quick", "--threads", "2"]);
        let plan = Plan::from_args(&args, 2).unwrap();
        let r = rung(&scene, 8_000, &plan).unwrap();
        assert_eq!(r.fluid_particles, 8_000);
        assert!((r.spacing - 0.05).abs() < 1e-6);
        // dt at the scene's spacing, and the step count covering the duration.
        assert!((r.dfsph.0 - 0.002).abs() < 1e-6);
        assert_eq!(r.dfsph.1, 50);
        let arg = |k: &str| {
            let i = r.salva_args.iter().position(|a| a == k).unwrap();
            r.salva_args[i + 1].clone()
        };
        assert_eq!(arg("--block-min"), "0,0,0");
        assert_eq!(arg("--domain-max"), "4,3,1.5");
        assert_eq!(arg("--steps"), "50");
        assert_eq!(arg("--threads"), "2");
        let block_max: Vec<f32> = arg("--block-max")
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        assert!(
            block_max.iter().all(|v| (v - 1.0).abs() < 1e-5),
            "{block_max:?}"
        );
    }

    #[test]
    fn csv_headers_are_the_published_ones() {
        let header = |csv: String| csv.lines().next().unwrap_or_default().to_owned();
        assert_eq!(
            header(rows_csv(&[])),
            "target_particles,solver,threads,fluid_particles,boundary_particles,spacing,dt,\
             steps,runs,timed_runs,particle_steps_per_s,particle_steps_per_s_min,\
             particle_steps_per_s_max,ms_per_step,wall_s_per_simulated_s,first_step_s,\
             mean_iterations,mean_density_error,peak_rss_bytes,baseline_rss_bytes,\
             bytes_per_particle,initial_front_x,half_front_x,front_x,max_speed,outside,\
             energy_change,cpu_cores_used,other_cores_busy_max,ratio_vs_salva3d,status"
        );
        assert_eq!(
            header(runs_csv().csv(&[])),
            "target_particles,solver,repeat,fluid_particles,steps,wall_s,first_step_s,\
             median_step_s,particle_steps_per_s,front_x,peak_rss_bytes,cpu_cores_used,\
             other_cores_busy,status"
        );
        let memory = [MemoryRow {
            how: "say \"x\"".to_owned(),
            method: "wcsph",
            particles: 4,
            threads: 2,
            peak_rss: 1000,
            steps: 3,
            wall_s: 1.5,
        }];
        assert_eq!(
            memory_csv().csv(&memory),
            "how,method,particles,threads,steps,peak_rss_bytes,bytes_per_particle,wall_s\n\
             \"say 'x'\",wcsph,4,2,3,1000,250,1.50\n"
        );
    }
}
