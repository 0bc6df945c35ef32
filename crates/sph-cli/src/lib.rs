//! The `sph` command line: run, check and list SPH scenes.
//!
//! **What it is.** The one place where scenes ([`sph_scenes`]), the solver ([`sph_solver`]) and
//! output ([`sph_io`]) meet. `sph run SCENE` simulates a scene and writes a VTK or CSV series,
//! `sph check SCENE` validates a scene and says what it would simulate, `sph scenes` lists the
//! scenes compiled into the binary. A SCENE is a path to a `.ron` file or the name of a bundled
//! scene (`dam_break`, `paper/case1_block`).
//!
//! **What it is not.** A library for others: embed [`sph_solver::Simulation`] instead. Errors are
//! reported with `anyhow` as one paragraph, and the process exits non-zero (1 for bad input,
//! 3 for a simulation that blew up, 2 for bad command-line usage, 130 for a run stopped with
//! Ctrl-C). `sph resume DIR` continues a run from its checkpoint.
//!
//! # Example
//! ```no_run
//! // Equivalent to `sph check dam_break`:
//! sph_cli::run_from(["sph", "check", "dam_break"]).unwrap();
//! ```

#![warn(missing_docs)]

mod bundled;
mod mesh; // `sph mesh`
mod render; // `sph render` and `sph run --preview`
mod run;
pub mod view; // `sph view`

pub use bundled::{BUNDLED, BundledScene};
pub use mesh::{MeshArgs, MeshFormatArg, SurfaceParameters, particle_spacing, reconstruct}; // `sph mesh`
pub use render::{ColorBy, RenderArgs, View}; // `sph render`
pub use run::{CHECKPOINT_FILE_NAME, RunOptions, RunSummary};
pub use view::ViewArgs; // `sph view`

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

/// Command-line interface of `sph`.
#[derive(Debug, Parser)]
#[command(
    name = "sph",
    version,
    about = "Smoothed Particle Hydrodynamics fluid solver"
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Output format of `sph run`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OutputFormat {
    /// VTK XML: one `.vtu` per frame and a `series.pvd` (ParaView, meshio).
    Vtk,
    /// One CSV file per frame (`x,y,z,vx,vy,vz,density,pressure`).
    Csv,
    /// No output files (benchmarking).
    None,
}

/// Pressure solvers selectable with `--method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Weakly compressible SPH (Müller et al. 2003).
    Wcsph,
    /// Predictive-corrective incompressible SPH (Solenthaler & Pajarola 2009).
    Pcisph,
    /// Divergence-free SPH (Bender & Koschier 2015/2017).
    Dfsph,
    /// Position based fluids (Macklin & Müller 2013).
    Pbf,
}

impl From<MethodArg> for sph_solver::Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Wcsph => sph_solver::Method::Wcsph,
            MethodArg::Pcisph => sph_solver::Method::Pcisph,
            MethodArg::Dfsph => sph_solver::Method::Dfsph,
            MethodArg::Pbf => sph_solver::Method::Pbf,
        }
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate a scene and write its frames.
    Run(RunArgs),
    /// Validate a scene and print what it would simulate.
    Check {
        /// Scene file (.ron) or bundled scene name.
        scene: String,
        /// Override the particle spacing (m), keeping the support-to-spacing ratio.
        #[arg(long)]
        spacing: Option<f32>,
    },
    /// List the bundled scenes.
    Scenes,
    /// Draw the frames of a series to PNG images (and an animated GIF).
    Render(RenderArgs),
    /// Reconstruct the water surface of every frame of a series as a triangle mesh
    /// (`.vtu` + `surface.pvd` for ParaView, `.obj` or `.ply` for Blender), with splashsurf.
    Mesh(MeshArgs),
    /// Continue a stopped or killed run from the `checkpoint.bin` in its output directory.
    Resume(ResumeArgs),
    /// Watch a scene simulate live in the browser, or play back a written series: serves a
    /// page on 127.0.0.1 (the URL is printed) and streams the particles to it.
    View(ViewArgs),
}

/// Arguments of `sph resume`.
///
/// The scene text and every option of the original `sph run` are stored in the checkpoint, so
/// the run continues with the same configuration: frames go on being appended to the same
/// series (its `series.pvd` lists the frames from before and after), checkpoints go on being
/// written at the same cadence, and the state after each step is bit-identical to what the
/// uninterrupted run would have computed (on any thread count). Exit codes are those of
/// `sph run`.
#[derive(Debug, clap::Args)]
pub struct ResumeArgs {
    /// Output directory of the run to continue (it holds `checkpoint.bin`).
    pub dir: PathBuf,
    /// Run until this many steps in all (counting those before the checkpoint) [default: the
    /// original run's end].
    #[arg(long)]
    pub steps: Option<u64>,
    /// Worker threads [default: the original run's].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the run summary as JSON to this file [default: the original run's --summary].
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// No progress bar and no summary on stdout.
    #[arg(long, short)]
    pub quiet: bool,
    /// Continue on N in-process ranks (as `sph run --ranks`); a checkpoint of any number of
    /// ranks resumes on any number, bit for bit.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub ranks: usize,
}

/// The flags of `sph run` and `sph view` that change what a scene simulates and for how long.
#[derive(Clone, Debug, Default, clap::Args)]
pub struct SimulationArgs {
    /// Number of steps to run (instead of the scene's duration).
    #[arg(long, conflicts_with = "duration")]
    pub steps: Option<u64>,
    /// Simulated seconds to run (instead of the scene's duration).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Particle spacing (m): refines or coarsens the scene keeping the support-to-spacing ratio.
    #[arg(long)]
    pub spacing: Option<f32>,
    /// Time step (s), overriding the scene's (and making it fixed).
    #[arg(long)]
    pub dt: Option<f32>,
    /// Pressure solver, overriding the scene's.
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
}

impl SimulationArgs {
    /// Worker threads: `--threads`, or one per core.
    pub(crate) fn threads(&self) -> usize {
        self.threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    }

    /// Refuses a non-positive `--dt`.
    pub(crate) fn check_dt(&self) -> Result<()> {
        if let Some(dt) = self.dt
            && !(dt.is_finite() && dt > 0.0)
        {
            bail!("--dt must be positive and finite, got {dt}");
        }
        Ok(())
    }

    /// The scene built with `--spacing`, `--method` and `--dt`.
    pub(crate) fn build(&self, loaded: &sph_scenes::LoadedScene) -> Result<sph_scenes::Setup> {
        self.check_dt()?;
        let mut setup = loaded.build(&sph_scenes::Overrides {
            spacing: self.spacing,
            method: self.method.map(Into::into),
        })?;
        if let Some(dt) = self.dt {
            setup.config.time_step = dt;
            setup.config.time_stepping = sph_solver::TimeStepping::Fixed;
        }
        Ok(setup)
    }
}

/// Arguments of `sph run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Scene file (.ron) or bundled scene name (see `sph scenes`).
    pub scene: String,
    /// Output directory [default: out/SCENE_NAME].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = OutputFormat::Vtk)]
    pub format: OutputFormat,
    /// Write a frame every K steps (overrides the scene's output cadence).
    #[arg(long)]
    pub every: Option<u32>,
    /// How long, how fine, with which solver and how many threads.
    #[command(flatten)]
    pub simulation: SimulationArgs,
    /// Write the run summary as JSON to this file.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Print the wall time of each stage of the step at the end.
    #[arg(long)]
    pub profile: bool,
    /// No progress bar and no summary on stdout.
    #[arg(long, short)]
    pub quiet: bool,
    /// At the end, draw the last state to preview.png in the output directory.
    #[arg(long)]
    pub preview: bool,
    /// Also reconstruct the water surface of every frame written (as `sph mesh` does with its
    /// defaults) into DIR/surface: `surface_NNNNNN.vtu` and `surface.pvd`.
    #[arg(long)]
    pub mesh: bool,
    /// Write each frame in pieces, for distributed runs too big to gather on one rank: every
    /// rank writes its own particles (in id order) to `frame_NNNNNN/piece_RRRR.vtu`, and rank
    /// 0 writes `frame_NNNNNN.pvtu` naming the pieces, which `series.pvd` lists (ParaView and
    /// VTK read it as one grid). VTK only; does not combine with `--mesh`.
    #[arg(long)]
    pub pieces: bool,
    /// Write `checkpoint.bin` into the output directory every K steps and after the last step
    /// (atomically: an old checkpoint stays intact until the new one is complete), so that
    /// `sph resume DIR` can continue the run bit for bit after it was stopped or killed.
    /// A run stopped with Ctrl-C writes one in any case (unless `--format none` and no
    /// `--checkpoint-every`).
    ///
    /// Ctrl-C (SIGINT) stops a run cleanly after the current step: it writes the last frame, the
    /// checkpoint and the summary (status `interrupted`) and exits with 130; a second Ctrl-C
    /// exits at once (frames already on disk stay complete).
    #[arg(long, value_name = "K")]
    pub checkpoint_every: Option<u64>,
    /// Split the fluid over N ranks in this process (threads exchanging halos, as MPI
    /// processes would: slabs, migration, ghosts; see docs/distributed.md). The frames and the
    /// physics in the summary are byte for byte those of one rank; the summary adds `ranks`,
    /// `halo_fraction` and `communication_s`. For checking and measuring the decomposition on
    /// one machine (threads alone are faster here). Checkpoints are gathered to rank 0 (and
    /// resume on any number of ranks).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub ranks: usize,
}

/// Runs `sph` with the process's arguments and turns errors into a message and an exit code.
pub fn main() -> ExitCode {
    match run_from(std::env::args_os()) {
        Ok(code) => code,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(1)
        }
    }
}

/// Runs `sph` with the given arguments (the first is the program name).
pub fn run_from<I, T>(args: I) -> Result<ExitCode>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return Ok(ExitCode::from(code));
        }
    };
    match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Resume(args) => run::resume(&args),
        Command::Render(args) => render::render(&args),
        Command::Mesh(args) => mesh::mesh(&args),
        Command::View(args) => view::view(&args),
        Command::Check { scene, spacing } => check(&scene, spacing).map(|()| ExitCode::SUCCESS),
        Command::Scenes => {
            println!("{:<30} {:<40} description", "name", "file");
            for s in BUNDLED {
                let description = sph_scenes::parse(s.source, None)
                    .map(|l| l.scene.description.clone())
                    .unwrap_or_default();
                println!("{:<30} {:<40} {description}", s.name, s.path);
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Loads a scene from a file, or from the bundled scenes when no such file exists.
pub fn load_scene(scene: &str) -> Result<sph_scenes::LoadedScene> {
    let path = PathBuf::from(scene);
    if path.exists() {
        return Ok(sph_scenes::load(&path)?);
    }
    if let Some(bundled) = bundled::find(scene) {
        return Ok(sph_scenes::parse(
            bundled.source,
            Some(std::path::Path::new(bundled.path)),
        )?);
    }
    if scene.ends_with(".ron") || scene.contains(std::path::MAIN_SEPARATOR) {
        bail!("scene file {scene} does not exist (and is not a bundled scene: see `sph scenes`)");
    }
    bail!("no scene file or bundled scene named `{scene}` (see `sph scenes`)")
}

fn check(scene: &str, spacing: Option<f32>) -> Result<()> {
    let loaded = load_scene(scene)?;
    let overrides = sph_scenes::Overrides {
        spacing,
        method: None,
    };
    let setup = loaded.build(&overrides)?;
    let config = setup.config.clone();
    let n = setup.positions.len();
    let simulation = sph_solver::Simulation::new(config.clone(), setup.positions, setup.velocities)
        .with_context(|| format!("scene `{}` cannot be simulated", setup.name))?;
    let stats = simulation.last_stats();
    let sound = config.eos.sound_speed(config.rest_density);
    let steps = (setup.duration / config.time_step as f64).ceil() as u64;
    let ratio = config.support_radius / setup.spacing;
    println!(
        "scene            {} ({})",
        setup.name,
        loaded
            .file()
            .map(|p| p.display().to_string())
            .unwrap_or_default()
    );
    println!("particles        {n}");
    println!(
        "spacing          {} m, support h = {} m ({ratio:.2} spacings)",
        setup.spacing, config.support_radius
    );
    println!(
        "neighbours       {:.1} mean, {} max at t = 0 (a full lattice gives {:.0})",
        stats.mean_neighbors,
        simulation.neighbors().max_count(),
        lattice_neighbours(ratio)
    );
    println!(
        "density at t = 0 max compression {:.3} %",
        stats.density_error_max * 100.0
    );
    println!(
        "method           {} with {}",
        config.method.name(),
        config.integrator.name()
    );
    let adaptive = match config.time_stepping {
        sph_solver::TimeStepping::Adaptive { cfl, min, max } => Some((cfl, min, max)),
        sph_solver::TimeStepping::Fixed => None,
    };
    match adaptive {
        Some((cfl, min, max)) => println!(
            "time step        adaptive, {cfl}·h/(v_max + c) in [{min:e}, {max:e}] s: at least {steps} steps for {} s (the run ends at that time)",
            setup.duration
        ),
        None => println!(
            "time step        {} s, {steps} steps for {} s",
            config.time_step, setup.duration
        ),
    }
    let flow = config.expected_flow_speed(stats.max_speed);
    println!(
        "CFL estimate     acoustic Δt·c/h = {:.3} (c = {sound:.2} m/s; WCSPH wants ≲ 0.4), flow Δt·v/h = {:.3} (v = max(initial, √(2gH)) = {flow:.2} m/s)",
        config.time_step * sound / config.support_radius,
        config.time_step * flow / config.support_radius,
    );
    // The step limits that keep WCSPH energy-consistent (`SolverConfig::step_limits`): the
    // acoustic one (Monaghan 1992's 0.4 h/c with h the smoothing length, here half the support:
    // 0.4 (h/2)/c), the advective 0.4 (h/2)/v and the viscous 0.125 (h/2)²/ν (Morris et al.
    // 1997, eq. 34).
    let nu = config.kinematic_viscosity();
    match config.viscosity_model {
        sph_solver::ViscosityModel::Artificial { .. } => println!(
            "viscosity        artificial (Monaghan 1992), equivalent ν = α (h/2) c / 10 = {nu:.3e} m²/s"
        ),
        sph_solver::ViscosityModel::Laminar => {
            println!("viscosity        laminar (Morris et al. 1997), ν = {nu:.3e} m²/s")
        }
        sph_solver::ViscosityModel::MuellerLaplacian => {
            println!("viscosity        Müller et al. 2003's Laplacian, ν = {nu:.3e} m²/s")
        }
    }
    let limits = config.step_limits(flow);
    println!(
        "Mach number      {:.3} (v/c; WCSPH's density error grows as Mach², ≲ 0.1 keeps it near 1 %)",
        flow / sound
    );
    println!(
        "step limits      acoustic 0.4(h/2)/c = {:.3e} s, advective 0.4(h/2)/v = {:.3e} s, viscous 0.125(h/2)²/ν = {:.3e} s; kernels {}",
        limits.acoustic,
        limits.advective,
        limits.viscous,
        config.kernel.name()
    );
    let (limit, name) = limits.binding(config.method);
    // An adaptive step includes c for WCSPH (and v_max for every method) as it goes.
    if config.time_step > limit && adaptive.is_none() {
        println!(
            "warning          the time step {} s is above the {name} limit {limit:.3e} s: expect energy gain or a blow-up",
            config.time_step
        );
    }
    if !config.kernel.is_consistent() {
        println!(
            "note             the Müller kernel pair (poly6 density, spiky gradient) is not energy-consistent: WCSPH can gain energy with it; `family: Cubic` (the default) and `WendlandC2` are consistent pairs"
        );
    }
    if config.method == sph_solver::Method::Pbf {
        println!(
            "note             PBF runs a fixed {} constraint iterations a step (`pbf_iterations`); `tolerance` is not used, and a resting tank needs about 16 to come to rest (docs/validation.md)",
            config.solver.pbf_iterations
        );
    }
    if let sph_solver::WallPressure::Extrapolated { filter_time } = config.wall_pressure {
        if config.wall_model == sph_solver::WallModel::Projection && !has_obstacles(&config) {
            println!(
                "note             wall_pressure: Extrapolated has no solid to act on (walls: Projection, no obstacles)"
            );
        } else if config.method == sph_solver::Method::Pbf {
            println!(
                "note             PBF's walls act in its position constraint: wall_pressure: Extrapolated is ignored"
            );
        } else {
            println!(
                "wall pressure    extrapolated from each particle's pressure filtered over {filter_time} s (Adami et al. 2012); it holds resting water at hydrostatic pressure next to the walls, and gains energy in fast flows (+2 % on the Martin & Moyce dam break with WCSPH)"
            );
        }
    }
    println!(
        "output           a frame every {} steps",
        setup.output_every
    );
    if !setup.probes.is_empty() {
        let names: Vec<&str> = setup.probes.iter().map(|p| p.name.as_str()).collect();
        println!(
            "probes           {} every {} s, written to probes.csv: {}",
            names.len(),
            setup.probe_every_s,
            names.join(", ")
        );
    }
    if let Some(limit) = config.energy_growth_limit {
        println!(
            "energy limit     the run stops when kinetic + potential energy grows {:.0} % above its start ({:.4e} J)",
            limit * 100.0,
            simulation.initial_energy()
        );
    }
    if let Some(settling) = config.settling {
        if settling.before_start {
            println!(
                "settling         before t = 0: {} s with velocities × (1 − Δt/τ) each step, τ = {} s, then at rest from the settled positions (undamped from t = 0)",
                settling.duration, settling.time_constant
            );
        } else {
            println!(
                "settling         damped start: velocities × (1 − Δt/τ) each step until t = {} s, τ = {} s (not a physical transient; undamped after)",
                settling.duration, settling.time_constant
            );
        }
    }
    println!(
        "speed limit      {:.3e} m/s (a faster particle stops the run as blown up)",
        simulation.speed_limit()
    );
    Ok(())
}

/// Number of lattice points strictly within `ratio` spacings of a lattice point (itself excluded).
fn lattice_neighbours(ratio: f32) -> f32 {
    let n = ratio.ceil() as i32;
    let mut count = 0;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let r2 = (i * i + j * j + k * k) as f32;
                if r2 > 0.0 && r2 < ratio * ratio {
                    count += 1;
                }
            }
        }
    }
    count as f32
}

/// True when the scene's box holds obstacles (solids that act even with projection walls).
fn has_obstacles(config: &sph_solver::SolverConfig) -> bool {
    config
        .container
        .as_ref()
        .is_some_and(|c| !c.obstacles.is_empty())
}
