//! `sph run`: the step loop with output, progress and the final summary.

use crate::{OutputFormat, RunArgs, load_scene};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use sph_io::{Format, Frame, SeriesWriter};
use sph_solver::{Simulation, Snapshot};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Options of one run, after resolving the scene (for library callers and tests).
pub type RunOptions = RunArgs;

/// Per-stage wall time (s).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct StageSeconds {
    /// Z-order reordering.
    pub reorder: f64,
    /// Neighbour search.
    pub neighbor_search: f64,
    /// Densities, pressures, forces and integration.
    pub solver: f64,
    /// Blow-up checks and statistics.
    pub diagnostics: f64,
    /// Writing frames.
    pub output: f64,
}

/// What `sph run` prints at the end and writes with `--summary` (the keys are a contract).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct RunSummary {
    /// Scene name.
    pub scene: String,
    /// `"completed"` or `"blew_up"`.
    pub status: String,
    /// The blow-up message, if any.
    pub error: Option<String>,
    /// Number of particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached (s).
    pub simulated_time_s: f64,
    /// Wall time of the step loop including output (s).
    pub wall_time_s: f64,
    /// Steps per wall second.
    pub steps_per_s: f64,
    /// Particles × steps per wall second.
    pub particle_steps_per_s: f64,
    /// Mean over steps of each step's mean relative compression (0.01 = 1 %).
    pub density_error_mean: f64,
    /// Largest relative compression of any particle in any step.
    pub density_error_max: f64,
    /// Pressure solver.
    pub method: String,
    /// Integrator.
    pub integrator: String,
    /// Worker threads.
    pub threads: usize,
    /// Time step (s).
    pub dt: f64,
    /// Neighbour search.
    pub neighbor_search: String,
    /// Mean neighbours per particle over the run.
    pub mean_neighbors: f64,
    /// Largest speed seen (m/s).
    pub max_speed: f64,
    /// Frames written.
    pub frames_written: usize,
    /// Output directory (absent for `--format none`).
    pub output_dir: Option<String>,
    /// Wall time per stage.
    pub stage_seconds: StageSeconds,
}

enum Output {
    None,
    Series(SeriesWriter),
}

impl Output {
    fn write(&mut self, snapshot: &Snapshot) -> Result<()> {
        if let Output::Series(writer) = self {
            writer.write_frame(&Frame {
                time: snapshot.time,
                positions: &snapshot.positions,
                velocities: &snapshot.velocities,
                densities: &snapshot.densities,
                pressures: &snapshot.pressures,
            })?;
        }
        Ok(())
    }
}

pub(crate) fn run(args: &RunArgs) -> Result<ExitCode> {
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        anyhow::bail!("--threads must be at least 1");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    pool.install(|| run_in_pool(args, threads))
}

fn run_in_pool(args: &RunArgs, threads: usize) -> Result<ExitCode> {
    let loaded = load_scene(&args.scene)?;
    let mut setup = loaded.build(&sph_scenes::Overrides {
        spacing: args.spacing,
        method: args.method.map(Into::into),
    })?;
    if let Some(dt) = args.dt {
        if !(dt.is_finite() && dt > 0.0) {
            anyhow::bail!("--dt must be positive and finite, got {dt}");
        }
        setup.config.time_step = dt;
        setup.config.time_stepping = sph_solver::TimeStepping::Fixed;
    }
    let every = match args.every {
        Some(0) => anyhow::bail!("--every must be at least 1"),
        Some(k) => k,
        None => setup.output_every,
    } as u64;
    // The f32 step as the shortest decimal (0.008, not 0.00800000037997961).
    let dt: f64 = setup
        .config
        .time_step
        .to_string()
        .parse()
        .unwrap_or(setup.config.time_step as f64);
    let steps = match (args.steps, args.duration) {
        (Some(n), _) => n,
        (None, Some(d)) if d.is_finite() && d > 0.0 => (d / dt).round() as u64,
        (None, Some(d)) => anyhow::bail!("--duration must be positive and finite, got {d}"),
        (None, None) => (setup.duration / dt).round() as u64,
    };
    let name = setup.name.clone();
    let spacing = setup.spacing; // for `--preview`
    let n = setup.positions.len();
    let mut simulation = Simulation::new(setup.config.clone(), setup.positions, setup.velocities)
        .with_context(|| format!("scene `{name}` cannot be simulated"))?;

    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&name));
    let mut output = match args.format {
        OutputFormat::None => Output::None,
        OutputFormat::Vtk => Output::Series(SeriesWriter::create(&out_dir, Format::Vtk)?),
        OutputFormat::Csv => Output::Series(SeriesWriter::create(&out_dir, Format::Csv)?),
    };

    let progress = if args.quiet || !std::io::stderr().is_terminal() || steps < 200 {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::new(steps);
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} steps  {msg}  eta {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar
    };

    let start = Instant::now();
    let mut output_seconds = 0.0;
    let write_start = Instant::now();
    output.write(&simulation.snapshot())?;
    output_seconds += write_start.elapsed().as_secs_f64();
    let mut error_sum = 0.0f64;
    let mut error_max = 0.0f64;
    let mut neighbor_sum = 0.0f64;
    let mut max_speed = 0.0f64;
    let mut blow_up = None;
    for step in 1..=steps {
        match simulation.step() {
            Ok(stats) => {
                error_sum += stats.density_error_mean as f64;
                error_max = error_max.max(stats.density_error_max as f64);
                neighbor_sum += stats.mean_neighbors as f64;
                max_speed = max_speed.max(stats.max_speed as f64);
                if step % every == 0 || step == steps {
                    let write_start = Instant::now();
                    output.write(&simulation.snapshot())?;
                    output_seconds += write_start.elapsed().as_secs_f64();
                }
                if step % 50 == 0 {
                    progress.set_position(step);
                    progress.set_message(format!(
                        "t = {:.3} s, v_max = {:.2} m/s, ρ err {:.2} %",
                        stats.time,
                        stats.max_speed,
                        stats.density_error_mean * 100.0
                    ));
                }
            }
            Err(e) => {
                blow_up = Some(e);
                break;
            }
        }
    }
    progress.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let taken = simulation.steps();
    let good_steps = if blow_up.is_some() {
        taken.saturating_sub(1)
    } else {
        taken
    };
    let timings = simulation.timings();
    let summary = RunSummary {
        scene: name.clone(),
        status: if blow_up.is_some() {
            "blew_up"
        } else {
            "completed"
        }
        .into(),
        error: blow_up.as_ref().map(|e| e.to_string()),
        particles: n,
        steps: taken,
        simulated_time_s: simulation.time(),
        wall_time_s: wall,
        steps_per_s: taken as f64 / wall,
        particle_steps_per_s: (taken as f64 * n as f64) / wall,
        density_error_mean: if good_steps > 0 {
            error_sum / good_steps as f64
        } else {
            0.0
        },
        density_error_max: error_max,
        method: simulation.method_name().into(),
        integrator: simulation.config().integrator.name().into(),
        threads,
        dt,
        neighbor_search: simulation.neighbor_search_name().into(),
        mean_neighbors: if good_steps > 0 {
            neighbor_sum / good_steps as f64
        } else {
            simulation.last_stats().mean_neighbors as f64
        },
        max_speed,
        frames_written: match &output {
            Output::None => 0,
            Output::Series(w) => w.frames_written(),
        },
        output_dir: match &output {
            Output::None => None,
            Output::Series(w) => Some(w.dir().display().to_string()),
        },
        stage_seconds: StageSeconds {
            reorder: timings.reorder.as_secs_f64(),
            neighbor_search: timings.neighbor_search.as_secs_f64(),
            solver: timings.solver.as_secs_f64(),
            diagnostics: timings.diagnostics.as_secs_f64(),
            output: output_seconds,
        },
    };
    if let Some(path) = &args.summary {
        let json = serde_json::to_string_pretty(&summary)?;
        sph_io::write_bytes_atomic(path, json.as_bytes())
            .with_context(|| format!("cannot write the summary {}", path.display()))?;
    }
    if !args.quiet {
        print_summary(&summary);
    }
    if args.profile {
        print_profile(&summary);
    }
    // --- `--preview`: draw the last state (see render.rs) ---
    let preview = if args.preview {
        let path = out_dir.join("preview.png");
        let snapshot = simulation.snapshot();
        let container = simulation
            .config()
            .container
            .as_ref()
            .map(|c| (c.min, c.max));
        let written = crate::render::write_preview(
            &Frame {
                time: snapshot.time,
                positions: &snapshot.positions,
                velocities: &snapshot.velocities,
                densities: &snapshot.densities,
                pressures: &snapshot.pressures,
            },
            container,
            Some(spacing),
            &path,
        )
        .with_context(|| format!("cannot write the preview {}", path.display()));
        if written.is_ok() && !args.quiet {
            println!("preview              {}", path.display());
        }
        Some(written)
    } else {
        None
    };
    // --- end of `--preview` ---
    match blow_up {
        Some(e) => {
            eprintln!(
                "error: {e}\n       {} frames written before it are intact{}.",
                summary.frames_written,
                summary
                    .output_dir
                    .as_ref()
                    .map(|d| format!(" in {d}"))
                    .unwrap_or_default()
            );
            if let Some(Err(e)) = preview {
                eprintln!("error: {e:#}");
            }
            Ok(ExitCode::from(3))
        }
        None => {
            preview.transpose()?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn print_summary(s: &RunSummary) {
    println!("scene                {}", s.scene);
    println!(
        "method               {} ({}, dt = {} s)",
        s.method, s.integrator, s.dt
    );
    println!("particles            {}", s.particles);
    println!(
        "steps                {} ({:.4} s simulated)",
        s.steps, s.simulated_time_s
    );
    println!(
        "wall time            {:.3} s on {} threads",
        s.wall_time_s, s.threads
    );
    println!("steps per second     {:.1}", s.steps_per_s);
    println!("particle-steps/s     {:.3e}", s.particle_steps_per_s);
    println!(
        "density error        {:.3} % mean, {:.3} % max",
        s.density_error_mean * 100.0,
        s.density_error_max * 100.0
    );
    println!(
        "neighbours           {:.1} mean ({})",
        s.mean_neighbors, s.neighbor_search
    );
    match &s.output_dir {
        Some(dir) => println!("output               {} frames in {dir}", s.frames_written),
        None => println!("output               none"),
    }
}

fn print_profile(s: &RunSummary) {
    let t = &s.stage_seconds;
    let total = s.wall_time_s.max(1e-12);
    println!("stage                seconds   share");
    for (name, secs) in [
        ("neighbour search", t.neighbor_search),
        ("solver", t.solver),
        ("diagnostics", t.diagnostics),
        ("reorder", t.reorder),
        ("output", t.output),
    ] {
        println!("{name:<20} {secs:>8.3}  {:>5.1} %", 100.0 * secs / total);
    }
}
