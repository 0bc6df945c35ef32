//! `sph run`: the step loop with output, progress and the final summary.

use crate::{OutputFormat, ResumeArgs, RunArgs, load_scene};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use sph_io::{Format, Frame, SeriesWriter};
use sph_solver::{Simulation, Snapshot};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};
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
    /// `"completed"`, `"blew_up"` or `"interrupted"` (Ctrl-C).
    pub status: String,
    /// The blow-up message, if any.
    pub error: Option<String>,
    /// Number of particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached (s).
    pub simulated_time_s: f64,
    /// Wall time of the step loop including output (s), summed over a run and its resumes.
    pub wall_time_s: f64,
    /// Steps per wall second (of this invocation, for a resumed run).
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
    /// Pressure-solver iterations per step over the run (1 for WCSPH; DFSPH: its density and
    /// divergence solves together).
    pub solver_iterations_mean: f64,
    /// Largest speed seen (m/s).
    pub max_speed: f64,
    /// Frames written.
    pub frames_written: usize,
    /// Output directory (absent for `--format none`).
    pub output_dir: Option<String>,
    /// The probe series (`DIR/probes.csv`), when the scene has probes.
    pub probes_file: Option<String>,
    /// Rows in the probe series (over a run and its resumes).
    pub probe_samples: usize,
    /// Wall time per stage.
    pub stage_seconds: StageSeconds,
    /// Ranks the fluid was split over (`--ranks`; 1 in one process).
    pub ranks: usize,
    /// Ghost particles (halo copies of other ranks' particles) held at the last step, over all
    /// ranks, per particle of the fluid (0 on one rank).
    pub halo_fraction: f64,
    /// Wall time the busiest rank spent exchanging with the others, waiting included (s).
    pub communication_s: f64,
    /// Bytes sent per step and rank, averaged over the ranks and the steps of this run.
    pub bytes_sent_per_step_per_rank: f64,
    /// Steps of the settling before `t = 0` (`time: (settling: (…, before_start: true))`, the
    /// default for a WCSPH tank), not counted in `steps`; 0 without one or on a resume.
    pub settling_steps: u64,
    /// Wall time of that settling (s), not in `wall_time_s`.
    pub settling_wall_s: f64,
}

enum Output {
    /// No frames here: `--format none`, or a rank other than 0 of a gathered series (it takes
    /// part in gathering each frame).
    None,
    /// The frames gathered on rank 0, and with `--mesh` their surfaces.
    Series(SeriesWriter, Option<crate::mesh::SurfaceSeries>),
    /// `--pieces`, on every rank: its own particles as piece `rank` of frame `next`; on rank
    /// 0 also the `.pvtu` and the series (`series`).
    Pieces {
        dir: PathBuf,
        next: usize,
        series: Option<SeriesWriter>,
    },
}

impl Output {
    /// Writes the simulation's current state as the next frame (collective in a distributed
    /// run: the ranks gather the state, or each writes its piece and they agree it is there).
    fn write(&mut self, simulation: &mut Simulation) -> Result<()> {
        let Output::Pieces { dir, next, series } = self else {
            let snapshot = simulation.gathered_snapshot();
            return self.write_gathered(&snapshot);
        };
        let mine = simulation.owned_snapshot();
        let written = sph_io::write_piece(
            &*dir,
            *next,
            simulation.domain_mut().map_or(0, |d| d.rank()),
            &Frame {
                time: mine.time,
                positions: &mine.positions,
                velocities: &mine.velocities,
                densities: &mine.densities,
                pressures: &mine.pressures,
            },
        );
        let flag = vec![written.is_err() as u8];
        let failed = match simulation.domain_mut() {
            None => vec![flag],
            Some(domain) => domain.all_gather(flag),
        };
        written?;
        if let Some(rank) = failed.iter().position(|f| f.first() == Some(&1)) {
            anyhow::bail!("rank {rank} could not write its piece of frame {next}");
        }
        if let Some(series) = series {
            series.write_pieces(mine.time, failed.len())?;
        }
        *next += 1;
        Ok(())
    }

    /// The frames written so far.
    fn frames(&self) -> usize {
        match self {
            Output::None => 0,
            Output::Series(writer, _) => writer.frames_written(),
            Output::Pieces { next, .. } => *next,
        }
    }

    /// On rank 0: `--pieces` turns the series into one written in pieces.
    fn in_pieces(self, pieces: bool) -> Self {
        match self {
            Output::Series(writer, None) if pieces => Output::Pieces {
                dir: writer.dir().to_path_buf(),
                next: writer.frames_written(),
                series: Some(writer),
            },
            other => other,
        }
    }

    fn write_gathered(&mut self, snapshot: &Snapshot) -> Result<()> {
        if let Output::Series(writer, surfaces) = self {
            writer.write_frame(&Frame {
                time: snapshot.time,
                positions: &snapshot.positions,
                velocities: &snapshot.velocities,
                densities: &snapshot.densities,
                pressures: &snapshot.pressures,
            })?;
            if let Some(surfaces) = surfaces {
                surfaces.write(snapshot.time, &snapshot.positions)?;
            }
        }
        Ok(())
    }

    /// Adds the surfaces of `sph run --mesh` to a series (nothing without frames).
    fn with_surfaces(self, mesh: bool, spacing: f32) -> Result<Self> {
        Ok(match self {
            Output::Series(writer, None) if mesh => {
                let frames = writer.frames_written();
                let surfaces = crate::mesh::SurfaceSeries::open(
                    writer.dir().join("surface"),
                    spacing,
                    frames,
                )?;
                Output::Series(writer, Some(surfaces))
            }
            other => other,
        })
    }
}

/// The scene's probes, read every `every` simulated seconds into `probes.csv`.
struct ProbeRecorder {
    probes: sph_solver::probes::ProbeSet,
    /// `None` on ranks other than 0, which only take part in gathering the state.
    writer: Option<sph_io::ProbeWriter>,
    schedule: sph_solver::probes::ProbeSchedule,
}

impl ProbeRecorder {
    /// The recorder of `setup`'s probes (none without probes), writing into `dir`: a new series,
    /// or, resuming at simulated time `resume_at`, the existing one cut back to that time.
    fn open(
        setup: &sph_scenes::Setup,
        dir: &std::path::Path,
        resume_at: Option<f64>,
    ) -> Result<Option<Self>> {
        let Some(mut recorder) = Self::schedule_only(setup, resume_at)? else {
            return Ok(None);
        };
        let path = dir.join(sph_io::PROBES_FILE_NAME);
        let columns = recorder.probes.columns();
        recorder.writer = Some(match resume_at {
            None => {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot write the probes to {}", dir.display()))?;
                sph_io::ProbeWriter::create(&path, &columns)?
            }
            Some(time) => sph_io::ProbeWriter::resume(&path, &columns, time)
                .with_context(|| format!("cannot continue the probe series {}", path.display()))?,
        });
        Ok(Some(recorder))
    }

    /// `setup`'s probes and schedule without a file (none without probes), for a rank other
    /// than 0.
    fn schedule_only(setup: &sph_scenes::Setup, resume_at: Option<f64>) -> Result<Option<Self>> {
        if setup.probes.is_empty() {
            return Ok(None);
        }
        let every = setup.probe_every_s;
        Ok(Some(Self {
            probes: sph_solver::probes::ProbeSet::new(&setup.config, setup.probes.clone())?,
            writer: None,
            schedule: match resume_at {
                None => sph_solver::probes::ProbeSchedule::new(every),
                Some(time) => sph_solver::probes::ProbeSchedule::resumed(every, time),
            },
        }))
    }

    /// Samples when the simulation has reached the next sampling time (collective in a
    /// distributed run: every rank gathers the state, rank 0 writes).
    fn sample_if_due(&mut self, simulation: &mut Simulation) -> Result<()> {
        let time = simulation.time();
        if self.schedule.due(time) {
            let snapshot = simulation.gathered_snapshot();
            if let Some(writer) = &mut self.writer {
                writer
                    .write(
                        time,
                        &self.probes.read_snapshot(simulation.config(), &snapshot),
                    )
                    .context("cannot write the probe series")?;
            }
        }
        Ok(())
    }

    fn rows(&self) -> usize {
        self.writer.as_ref().map_or(0, sph_io::ProbeWriter::rows)
    }
}

/// File name of the checkpoint `sph run --checkpoint-every` writes into the output directory.
pub const CHECKPOINT_FILE_NAME: &str = "checkpoint.bin";

/// Set by the Ctrl-C handler; the step loop stops after the step in progress.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn install_interrupt_handler() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Fails only if another handler is installed (an embedding program's): keep that one.
        let _ = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::SeqCst) {
                // A second Ctrl-C: stop now. Every file is written atomically, so the frames
                // and checkpoint on disk are complete.
                std::process::exit(130);
            }
        });
    });
}

/// Everything a run needs besides the simulation itself: the scene and the resolved options.
/// Stored in the checkpoint's metadata, so that `sph resume` rebuilds the same run.
#[derive(Clone)]
struct Plan {
    scene_source: String,
    scene_file: Option<PathBuf>,
    spacing: Option<f32>,
    method: Option<sph_solver::Method>,
    dt: Option<f32>,
    format: OutputFormat,
    every: u64,
    target_steps: u64,
    /// With adaptive time stepping (a scene's `cfl`), the simulated time the run ends at:
    /// `target_steps` is then only the estimate at the largest step.
    target_time: Option<f64>,
    checkpoint_every: Option<u64>,
    out_dir: PathBuf,
    threads: usize,
    summary: Option<PathBuf>,
    profile: bool,
    quiet: bool,
    preview: bool,
    mesh: bool,
    /// `--pieces`: each rank writes its own part of every frame.
    pieces: bool,
    /// This process's rank (0 in one process); only rank 0 prints and writes.
    rank: usize,
}

/// Running sums for the summary (carried across a resume).
#[derive(Clone, Copy, Default)]
struct Totals {
    error_sum: f64,
    error_max: f64,
    neighbor_sum: f64,
    iteration_sum: f64,
    max_speed: f64,
    wall_time: f64,
    output_seconds: f64,
}

fn format_name(f: OutputFormat) -> &'static str {
    match f {
        OutputFormat::Vtk => "vtk",
        OutputFormat::Csv => "csv",
        OutputFormat::None => "none",
    }
}

impl Plan {
    fn metadata(&self, totals: &Totals, frames: usize) -> Vec<(String, String)> {
        let opt = |v: Option<String>| v.unwrap_or_default();
        [
            ("scene_source", self.scene_source.clone()),
            (
                "scene_file",
                opt(self.scene_file.as_ref().map(|p| p.display().to_string())),
            ),
            ("spacing", opt(self.spacing.map(|x| x.to_string()))),
            ("method", opt(self.method.map(|m| m.name().to_owned()))),
            ("dt", opt(self.dt.map(|x| x.to_string()))),
            ("format", format_name(self.format).to_owned()),
            ("every", self.every.to_string()),
            ("target_steps", self.target_steps.to_string()),
            ("target_time", opt(self.target_time.map(|t| t.to_string()))),
            (
                "checkpoint_every",
                opt(self.checkpoint_every.map(|k| k.to_string())),
            ),
            ("threads", self.threads.to_string()),
            (
                "summary",
                opt(self.summary.as_ref().map(|p| p.display().to_string())),
            ),
            ("profile", self.profile.to_string()),
            ("preview", self.preview.to_string()),
            ("mesh", self.mesh.to_string()),
            ("pieces", self.pieces.to_string()),
            ("frames_written", frames.to_string()),
            ("error_sum", totals.error_sum.to_string()),
            ("error_max", totals.error_max.to_string()),
            ("neighbor_sum", totals.neighbor_sum.to_string()),
            ("iteration_sum", totals.iteration_sum.to_string()),
            ("max_speed", totals.max_speed.to_string()),
            ("wall_time", totals.wall_time.to_string()),
            ("output_seconds", totals.output_seconds.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect()
    }

    /// The plan, totals and frame count stored in a checkpoint by [`Plan::metadata`].
    fn from_checkpoint(
        checkpoint: &sph_solver::Checkpoint,
        dir: &std::path::Path,
    ) -> Result<(Plan, Totals, usize)> {
        let get = |key: &str| {
            checkpoint
                .metadata(key)
                .with_context(|| format!("the checkpoint has no `{key}` entry"))
        };
        fn parse<T: std::str::FromStr>(key: &str, value: &str) -> Result<T> {
            value
                .parse()
                .map_err(|_| anyhow::anyhow!("the checkpoint's `{key}` entry {value:?} is invalid"))
        }
        let optional = |key: &str| -> Result<Option<String>> {
            let v = get(key)?;
            Ok((!v.is_empty()).then(|| v.to_owned()))
        };
        let float = |key: &str| -> Result<f64> { parse(key, get(key)?) };
        let plan = Plan {
            scene_source: get("scene_source")?.to_owned(),
            scene_file: optional("scene_file")?.map(PathBuf::from),
            spacing: optional("spacing")?
                .map(|v| parse("spacing", &v))
                .transpose()?,
            method: match optional("method")? {
                None => None,
                Some(m) => Some(
                    sph_solver::Method::from_name(&m)
                        .with_context(|| format!("unknown method {m:?}"))?,
                ),
            },
            dt: optional("dt")?.map(|v| parse("dt", &v)).transpose()?,
            format: match get("format")? {
                "vtk" => OutputFormat::Vtk,
                "csv" => OutputFormat::Csv,
                "none" => OutputFormat::None,
                other => anyhow::bail!("the checkpoint's output format {other:?} is unknown"),
            },
            every: parse("every", get("every")?)?,
            target_steps: parse("target_steps", get("target_steps")?)?,
            // Checkpoints written before adaptive runs ended on time have no entry.
            target_time: checkpoint
                .metadata("target_time")
                .filter(|v| !v.is_empty())
                .map(|v| parse("target_time", v))
                .transpose()?,
            checkpoint_every: optional("checkpoint_every")?
                .map(|v| parse("checkpoint_every", &v))
                .transpose()?,
            out_dir: dir.to_path_buf(),
            threads: parse("threads", get("threads")?)?,
            summary: optional("summary")?.map(PathBuf::from),
            profile: parse("profile", get("profile")?)?,
            quiet: false,
            preview: parse("preview", get("preview")?)?,
            // Checkpoints written before `--mesh` existed have no entry.
            mesh: checkpoint.metadata("mesh").is_some_and(|v| v == "true"),
            pieces: checkpoint.metadata("pieces").is_some_and(|v| v == "true"),
            // Any number of ranks resumes a checkpoint (`sph resume --ranks`, mpirun).
            rank: 0,
        };
        let totals = Totals {
            error_sum: float("error_sum")?,
            error_max: float("error_max")?,
            neighbor_sum: float("neighbor_sum")?,
            // Checkpoints written before the summary had iterations have no entry.
            iteration_sum: checkpoint
                .metadata("iteration_sum")
                .and_then(|v| v.parse().ok())
                .unwrap_or(0.0),
            max_speed: float("max_speed")?,
            wall_time: float("wall_time")?,
            output_seconds: float("output_seconds")?,
        };
        let frames = parse("frames_written", get("frames_written")?)?;
        Ok((plan, totals, frames))
    }

    /// Builds the scene with the plan's overrides: the name, the solver setup and the spacing.
    fn build(&self) -> Result<sph_scenes::Setup> {
        let loaded = sph_scenes::parse(&self.scene_source, self.scene_file.as_deref())?;
        let mut setup = loaded.build(&sph_scenes::Overrides {
            spacing: self.spacing,
            method: self.method,
        })?;
        if let Some(dt) = self.dt {
            setup.config.time_step = dt;
            setup.config.time_stepping = sph_solver::TimeStepping::Fixed;
        }
        Ok(setup)
    }

    fn checkpoint_path(&self) -> PathBuf {
        self.out_dir.join(CHECKPOINT_FILE_NAME)
    }

    /// Whether a Ctrl-C writes a checkpoint (there is a directory for it).
    fn checkpoints_on_interrupt(&self) -> bool {
        self.format != OutputFormat::None || self.checkpoint_every.is_some()
    }
}

pub(crate) fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    if threads == 0 {
        anyhow::bail!("--threads must be at least 1");
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")
}

/// Whether Ctrl-C was pressed since [`catch_interrupts`].
pub(crate) fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Catches Ctrl-C from here on (before the set-up, which may take long for large scenes).
pub(crate) fn catch_interrupts() {
    INTERRUPTED.store(false, Ordering::SeqCst);
    install_interrupt_handler();
}

pub(crate) fn run(args: &RunArgs) -> Result<ExitCode> {
    catch_interrupts();
    let threads = args.simulation.threads();
    if args.ranks == 0 {
        anyhow::bail!("--ranks must be at least 1");
    }
    #[cfg(feature = "mpi")]
    if launched_by_mpirun() {
        return run_mpi(args, threads);
    }
    if args.ranks > 1 {
        return run_ranks(args, threads);
    }
    pool(threads)?.install(|| {
        let (plan, setup, output, probes) = prepare(args, threads, true)?;
        let name = setup.name.clone();
        let spacing = setup.spacing; // for `--preview`
        let simulation = Simulation::new(setup.config, setup.positions, setup.velocities)
            .with_context(|| format!("scene `{name}` cannot be simulated"))?;
        execute(
            &plan,
            simulation,
            output,
            probes,
            Totals::default(),
            &name,
            spacing,
        )
    })
}

/// `--threads` as the ranks' shared pool needs it.
fn check_threads(threads: usize) -> Result<()> {
    if threads == 0 {
        anyhow::bail!("--threads must be at least 1");
    }
    Ok(())
}

/// Sizes the global rayon pool, which the ranks' passes use (a rank thread is not a worker
/// of it, so its waits for messages never hold a worker back).
fn size_global_pool(threads: usize) -> Result<()> {
    if rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .is_err()
        && rayon::current_num_threads() != threads
    {
        anyhow::bail!("cannot size the worker threads to --threads {threads}");
    }
    Ok(())
}

/// `sph run --ranks N`: the fluid split over `N` in-process ranks ([`sph_distributed`]); rank 0
/// writes.
fn run_ranks(args: &RunArgs, threads: usize) -> Result<ExitCode> {
    check_threads(threads)?;
    let (plan, setup, output, probes) = prepare(args, threads, true)?;
    on_thread_ranks(
        args.ranks,
        threads,
        (output, probes),
        || follower_outputs(&plan, &setup, 0, None),
        |domain, output, probes| run_part(&plan, &setup, domain, output, probes),
    )
}

/// Runs `work` on `ranks` in-process ranks, each a plain thread whose passes run on one shared
/// pool of `threads` workers: rank 0 with `rank0`'s outputs, the others with `followers`'
/// (pieces of the frames, the probes' schedule). Returns rank 0's exit code, or a rank's error (they fail
/// together, so rank 0's is as good as any).
fn on_thread_ranks(
    ranks: usize,
    threads: usize,
    rank0: (Output, Option<ProbeRecorder>),
    followers: impl Fn() -> Result<(Output, Option<ProbeRecorder>)> + Sync,
    work: impl Fn(Box<dyn sph_solver::Domain>, Output, Option<ProbeRecorder>) -> Result<ExitCode> + Sync,
) -> Result<ExitCode> {
    size_global_pool(threads)?;
    let rank0 = std::sync::Mutex::new(Some(rank0));
    let results = sph_distributed::run_on_threads(ranks, |domain| -> Result<ExitCode> {
        use sph_solver::Domain;
        let (output, probes) = if domain.rank() == 0 {
            rank0
                .lock()
                .map_err(|_| anyhow::anyhow!("another rank panicked"))?
                .take()
                .unwrap_or((Output::None, None))
        } else {
            followers()?
        };
        work(Box::new(domain), output, probes)
    });
    let mut results = results.into_iter();
    let first = results.next().unwrap_or(Ok(ExitCode::FAILURE));
    results.try_for_each(|r| r.map(|_| ()))?;
    first
}

/// This process as one MPI rank (under `mpirun`): MPI started, `set_up(rank)` run on every
/// rank, and every rank agreed that it succeeded before the simulation's first collective.
#[cfg(feature = "mpi")]
fn on_mpi_rank<T>(
    threads: usize,
    ranks_flag: usize,
    set_up: impl FnOnce(usize) -> Result<T>,
) -> Result<(Box<dyn sph_solver::Domain>, T)> {
    use sph_distributed::Transport;
    check_threads(threads)?;
    if ranks_flag > 1 {
        anyhow::bail!("--ranks and mpirun do not combine: mpirun's processes are the ranks");
    }
    size_global_pool(threads)?;
    let mut transport = sph_distributed::MpiTransport::initialize()
        .map_err(|e| anyhow::anyhow!("cannot start MPI: {e}"))?;
    let prepared = set_up(transport.rank());
    let failed = transport.all_gather(vec![prepared.is_err() as u8]);
    let prepared = prepared?;
    if let Some(other) = failed.iter().position(|f| f.first() == Some(&1)) {
        anyhow::bail!("rank {other} could not set the run up (it says why)");
    }
    Ok((
        Box::new(sph_distributed::SlabDomain::new(transport)),
        prepared,
    ))
}

/// One rank's share of `setup` (every `ranks`-th particle; the first step moves each to its
/// owner), run to the end: rank 0 with the outputs, the others quiet.
fn run_part(
    plan: &Plan,
    setup: &sph_scenes::Setup,
    domain: Box<dyn sph_solver::Domain>,
    output: Output,
    probes: Option<ProbeRecorder>,
) -> Result<ExitCode> {
    let (rank, ranks) = (domain.rank(), domain.ranks());
    let mine: Vec<usize> = (0..setup.positions.len())
        .filter(|i| i % ranks == rank)
        .collect();
    let simulation = Simulation::new_part(
        setup.config.clone(),
        mine.iter().map(|&i| i as u32).collect(),
        mine.iter().map(|&i| setup.positions[i]).collect(),
        mine.iter().map(|&i| setup.velocities[i]).collect(),
        domain,
    )
    .with_context(|| format!("scene `{}` cannot be simulated", setup.name))?;
    execute_rank(
        plan,
        rank,
        setup,
        simulation,
        output,
        probes,
        Totals::default(),
    )
}

/// [`execute`] on rank `rank`: rank 0 with the outputs, the others quiet.
fn execute_rank(
    plan: &Plan,
    rank: usize,
    setup: &sph_scenes::Setup,
    simulation: Simulation,
    output: Output,
    probes: Option<ProbeRecorder>,
    totals: Totals,
) -> Result<ExitCode> {
    let plan = if rank == 0 {
        plan.clone()
    } else {
        Plan {
            summary: None,
            quiet: true,
            profile: false,
            rank,
            ..plan.clone()
        }
    };
    execute(
        &plan,
        simulation,
        output,
        probes,
        totals,
        &setup.name,
        setup.spacing,
    )
}

/// Whether this process was started by `mpirun`/`mpiexec` (Open MPI or a PMI launcher such as
/// Slurm's `srun`) with more than one process.
#[cfg(feature = "mpi")]
fn launched_by_mpirun() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"]
        .iter()
        .filter_map(|key| std::env::var(key).ok())
        .any(|size| size.trim().parse::<usize>().is_ok_and(|n| n > 1))
}

/// `mpirun -np N sph run …`: this process is one rank of `N`; rank 0 writes. The set-up is
/// built on every rank (each reads the scene).
#[cfg(feature = "mpi")]
fn run_mpi(args: &RunArgs, threads: usize) -> Result<ExitCode> {
    let (domain, (plan, setup, output, probes)) = on_mpi_rank(threads, args.ranks, |rank| {
        prepare(args, threads, rank == 0)
    })?;
    run_part(&plan, &setup, domain, output, probes)
}

/// The plan, the set-up, the output and the probe recorder of `sph run`, with every argument
/// and the output directory checked before the first step.
///
/// With `writes` false (a rank other than 0) nothing is created on disk: no output, and the
/// probes' schedule without a file.
fn prepare(
    args: &RunArgs,
    threads: usize,
    writes: bool,
) -> Result<(Plan, sph_scenes::Setup, Output, Option<ProbeRecorder>)> {
    let loaded = load_scene(&args.scene)?;
    args.simulation.check_dt()?;
    if args.checkpoint_every == Some(0) {
        anyhow::bail!("--checkpoint-every must be at least 1");
    }
    let mut plan = Plan {
        scene_source: loaded.source().to_owned(),
        scene_file: loaded.file().map(PathBuf::from),
        spacing: args.simulation.spacing,
        method: args.simulation.method.map(Into::into),
        dt: args.simulation.dt,
        format: args.format,
        every: 0,
        target_steps: 0,
        target_time: None,
        checkpoint_every: args.checkpoint_every,
        out_dir: PathBuf::new(),
        threads,
        summary: args.summary.clone(),
        profile: args.profile,
        quiet: args.quiet,
        preview: args.preview,
        mesh: args.mesh,
        pieces: args.pieces,
        rank: 0,
    };
    let setup = plan.build()?;
    plan.every = match args.every {
        Some(0) => anyhow::bail!("--every must be at least 1"),
        Some(k) => k,
        None => setup.output_every,
    } as u64;
    // The f32 step as the shortest decimal (0.008, not 0.00800000037997961).
    let dt = decimal(setup.config.time_step);
    let duration = match (args.simulation.steps, args.simulation.duration) {
        (Some(_), _) => None,
        (None, Some(d)) if d.is_finite() && d > 0.0 => Some(d),
        (None, Some(d)) => anyhow::bail!("--duration must be positive and finite, got {d}"),
        (None, None) => Some(setup.duration),
    };
    plan.target_steps = match (args.simulation.steps, duration) {
        (Some(n), _) => n,
        (None, Some(d)) => (d / dt).round() as u64,
        (None, None) => 0,
    };
    // An adaptive step is at most the scene's: the duration, not a count of largest steps,
    // says when the run ends.
    if matches!(
        setup.config.time_stepping,
        sph_solver::TimeStepping::Adaptive { .. }
    ) {
        plan.target_time = duration;
    }
    plan.out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&setup.name));
    if plan.pieces && plan.format != OutputFormat::Vtk {
        anyhow::bail!("--pieces writes VTK pieces: it needs --format vtk");
    }
    if plan.pieces && plan.mesh {
        anyhow::bail!(
            "--mesh meshes the gathered frames: it does not combine with --pieces (run \
             `sph mesh` on a gathered series)"
        );
    }
    if !writes {
        let (output, probes) = follower_outputs(&plan, &setup, 0, None)?;
        return Ok((plan, setup, output, probes));
    }
    // The output directory is checked before the (possibly long) set-up and the first step.
    let output = match plan.format {
        OutputFormat::None => Output::None,
        OutputFormat::Vtk => Output::Series(create_series(&plan.out_dir, Format::Vtk)?, None),
        OutputFormat::Csv => Output::Series(create_series(&plan.out_dir, Format::Csv)?, None),
    }
    .with_surfaces(plan.mesh, setup.spacing)?
    .in_pieces(plan.pieces);
    if plan.mesh && plan.format == OutputFormat::None {
        anyhow::bail!("--mesh meshes the frames written: it needs --format vtk or csv");
    }
    if plan.format == OutputFormat::None && plan.checkpoint_every.is_some() {
        create_series(&plan.out_dir, Format::Csv)?; // only to check the directory for checkpoints
    }
    if let Output::Series(writer, _)
    | Output::Pieces {
        series: Some(writer),
        ..
    } = &output
    {
        write_boundary(&setup.config, writer)?;
    }
    let probes = ProbeRecorder::open(&setup, &plan.out_dir, None)?;
    Ok((plan, setup, output, probes))
}

/// Writes the boundary particles (walls made of particles, obstacles) once, as
/// `boundary.vtu` or `boundary.csv` beside the series, so that a viewer can show the solids.
fn write_boundary(config: &sph_solver::SolverConfig, writer: &SeriesWriter) -> Result<()> {
    let samples = sph_solver::boundary_samples(config);
    if samples.is_empty() {
        return Ok(());
    }
    let positions: Vec<_> = samples.iter().map(|(p, _)| *p).collect();
    let zeros = vec![0.0; positions.len()];
    let frame = sph_io::Frame {
        time: 0.0,
        positions: &positions,
        velocities: &vec![glam::Vec3::ZERO; positions.len()],
        densities: &vec![config.rest_density; positions.len()],
        pressures: &zeros,
    };
    let path = writer
        .dir()
        .join(format!("boundary.{}", writer.format().extension()));
    match writer.format() {
        Format::Vtk => sph_io::write_vtu(&path, &frame),
        Format::Csv => sph_io::write_csv(&path, &frame),
    }
    .with_context(|| format!("cannot write {}", path.display()))
}

fn create_series(dir: &std::path::Path, format: Format) -> Result<SeriesWriter> {
    SeriesWriter::create(dir, format)
        .with_context(|| format!("cannot write the output to {}", dir.display()))
}

pub(crate) fn resume(args: &ResumeArgs) -> Result<ExitCode> {
    catch_interrupts();
    let path = args.dir.join(CHECKPOINT_FILE_NAME);
    let bytes = std::fs::read(&path).with_context(|| {
        format!(
            "cannot read the checkpoint {} (runs write one with --checkpoint-every K, or when \
             stopped with Ctrl-C)",
            path.display()
        )
    })?;
    let checkpoint = sph_solver::Checkpoint::from_bytes(&bytes)
        .with_context(|| format!("cannot resume from {}", path.display()))?;
    let (mut plan, totals, frames) = Plan::from_checkpoint(&checkpoint, &args.dir)
        .with_context(|| format!("cannot resume from {}", path.display()))?;
    if let Some(steps) = args.steps {
        if steps < checkpoint.steps {
            anyhow::bail!(
                "--steps {steps} is before the checkpoint, which is at step {}",
                checkpoint.steps
            );
        }
        plan.target_steps = steps;
        plan.target_time = None;
    }
    if let Some(threads) = args.threads {
        plan.threads = threads;
    }
    if args.summary.is_some() {
        plan.summary = args.summary.clone();
    }
    plan.quiet = args.quiet;
    #[cfg(feature = "mpi")]
    if launched_by_mpirun() {
        return resume_mpi(&plan, checkpoint, totals, frames, args.ranks);
    }
    if args.ranks == 0 {
        anyhow::bail!("--ranks must be at least 1");
    }
    if args.ranks > 1 {
        return resume_ranks(&plan, checkpoint, totals, frames, args.ranks);
    }
    pool(plan.threads)?.install(|| {
        let setup = plan
            .build()
            .context("the scene stored in the checkpoint no longer builds")?;
        let time = checkpoint.time;
        let (output, probes) = resume_outputs(&plan, &setup, frames, time)?;
        let simulation = Simulation::resume(setup.config.clone(), checkpoint)
            .with_context(|| format!("cannot resume from {}", plan.checkpoint_path().display()))?;
        execute(
            &plan,
            simulation,
            output,
            probes,
            totals,
            &setup.name,
            setup.spacing,
        )
    })
}

/// What a rank other than 0 writes from frame `frames` on: its pieces with `--pieces` (nothing
/// otherwise), and the probes' schedule without a file (resumed at `resume_at`).
fn follower_outputs(
    plan: &Plan,
    setup: &sph_scenes::Setup,
    frames: usize,
    resume_at: Option<f64>,
) -> Result<(Output, Option<ProbeRecorder>)> {
    let output = if plan.pieces {
        Output::Pieces {
            dir: plan.out_dir.clone(),
            next: frames,
            series: None,
        }
    } else {
        Output::None
    };
    Ok((output, ProbeRecorder::schedule_only(setup, resume_at)?))
}

/// The series and the probe series a resumed run continues (cut back to `time`).
fn resume_outputs(
    plan: &Plan,
    setup: &sph_scenes::Setup,
    frames: usize,
    time: f64,
) -> Result<(Output, Option<ProbeRecorder>)> {
    let output = match plan.format {
        OutputFormat::None => Output::None,
        format => {
            let format = if format == OutputFormat::Vtk {
                Format::Vtk
            } else {
                Format::Csv
            };
            Output::Series(
                SeriesWriter::resume(&plan.out_dir, format, frames).with_context(|| {
                    format!("cannot continue the series in {}", plan.out_dir.display())
                })?,
                None,
            )
        }
    }
    .with_surfaces(plan.mesh, setup.spacing)?
    .in_pieces(plan.pieces);
    let probes = ProbeRecorder::open(setup, &plan.out_dir, Some(time))?;
    Ok((output, probes))
}

/// `sph resume DIR --ranks N`: the checkpoint (of any number of ranks) continued on `N`
/// in-process ranks, bit for bit.
fn resume_ranks(
    plan: &Plan,
    checkpoint: sph_solver::Checkpoint,
    totals: Totals,
    frames: usize,
    ranks: usize,
) -> Result<ExitCode> {
    let setup = plan
        .build()
        .context("the scene stored in the checkpoint no longer builds")?;
    let time = checkpoint.time;
    on_thread_ranks(
        ranks,
        plan.threads,
        resume_outputs(plan, &setup, frames, time)?,
        || follower_outputs(plan, &setup, frames, Some(time)),
        |domain, output, probes| {
            resume_part(
                plan,
                &setup,
                checkpoint.clone(),
                domain,
                output,
                probes,
                totals,
            )
        },
    )
}

/// One rank's share of a resumed run, run to the end.
fn resume_part(
    plan: &Plan,
    setup: &sph_scenes::Setup,
    checkpoint: sph_solver::Checkpoint,
    domain: Box<dyn sph_solver::Domain>,
    output: Output,
    probes: Option<ProbeRecorder>,
    totals: Totals,
) -> Result<ExitCode> {
    let rank = domain.rank();
    let simulation = Simulation::resume_part(setup.config.clone(), checkpoint, domain)
        .with_context(|| format!("cannot resume from {}", plan.checkpoint_path().display()))?;
    execute_rank(plan, rank, setup, simulation, output, probes, totals)
}

/// `mpirun -np N sph resume DIR`: this process is one rank of the resumed run.
#[cfg(feature = "mpi")]
fn resume_mpi(
    plan: &Plan,
    checkpoint: sph_solver::Checkpoint,
    totals: Totals,
    frames: usize,
    ranks: usize,
) -> Result<ExitCode> {
    let time = checkpoint.time;
    let (domain, (setup, (output, probes))) = on_mpi_rank(plan.threads, ranks, |rank| {
        let setup = plan
            .build()
            .context("the scene stored in the checkpoint no longer builds")?;
        let outputs = if rank == 0 {
            resume_outputs(plan, &setup, frames, time)?
        } else {
            follower_outputs(plan, &setup, frames, Some(time))?
        };
        Ok((setup, outputs))
    })?;
    resume_part(plan, &setup, checkpoint, domain, output, probes, totals)
}

/// `0.008f32` as `0.008f64`: the decimal the user wrote.
fn decimal(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(x as f64)
}

/// The step loop from the simulation's current step to the plan's last, with output,
/// checkpoints, Ctrl-C handling and the summary.
fn execute(
    plan: &Plan,
    mut simulation: Simulation,
    mut output: Output,
    mut probes: Option<ProbeRecorder>,
    mut totals: Totals,
    name: &str,
    spacing: f32,
) -> Result<ExitCode> {
    let n = simulation.global_count() as usize;
    let dt = decimal(simulation.config().time_step);
    let first = simulation.steps();
    let steps = plan.target_steps;
    let every = plan.every;
    // A settling before the start runs before frame 0, so the frames and probes begin at the
    // settled state (the first step would run it otherwise), and outside the step loop's wall
    // time (the summary's `settling_wall_s`).
    let mut settled = None;
    if first == 0 {
        match simulation.settle_before_start() {
            Ok(None) => {}
            Ok(Some(report)) => {
                settled = Some(report);
                if !plan.quiet && plan.rank == 0 {
                    println!(
                        "settled          {} steps ({:.3} s) before t = 0 in {:.1} s of wall time; fastest particle {:.2e} m/s then, set to rest; energy limit now from {:.4e} J",
                        report.steps,
                        report.duration,
                        report.wall.as_secs_f64(),
                        report.max_speed,
                        simulation.initial_energy()
                    );
                }
            }
            Err(e) => {
                eprintln!("error: while settling before t = 0: {e}\n       no frame was written.");
                return Ok(ExitCode::from(3));
            }
        }
    }
    let progress = if plan.quiet || !std::io::stderr().is_terminal() || steps < 200 {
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
        bar.set_position(first);
        bar
    };

    let start = Instant::now();
    let wall_before = totals.wall_time;
    // Collective in a distributed run (every rank gathers, rank 0 writes).
    let write_checkpoint = |simulation: &mut Simulation, totals: &Totals, frames: usize| {
        let mut checkpoint = simulation.gathered_checkpoint();
        if plan.rank != 0 {
            return Ok(());
        }
        let mut totals = *totals;
        totals.wall_time = wall_before + start.elapsed().as_secs_f64();
        checkpoint.metadata = plan.metadata(&totals, frames);
        let path = plan.checkpoint_path();
        std::fs::create_dir_all(&plan.out_dir)
            .and_then(|()| {
                sph_io::write_bytes_atomic(&path, &checkpoint.to_bytes())
                    .map_err(std::io::Error::other)
            })
            .with_context(|| format!("cannot write the checkpoint {}", path.display()))
    };
    // The steps whose state is on disk as a frame and as a checkpoint (a resumed run's
    // starting state is its checkpoint).
    let mut framed = Some(first);
    let mut checkpointed = (first > 0).then_some(first);
    if first == 0 {
        let write_start = Instant::now();
        output.write(&mut simulation)?;
        totals.output_seconds += write_start.elapsed().as_secs_f64();
    }
    let mut blow_up = None;
    let mut interrupted = false;
    // The same on every rank: the step and the time are global.
    let finished = |simulation: &Simulation, step: u64| match plan.target_time {
        Some(end) => simulation.time() >= end - 1e-9,
        None => step >= steps,
    };
    let mut step = first;
    while !finished(&simulation, step) {
        step += 1;
        if any_rank(&mut simulation, INTERRUPTED.load(Ordering::SeqCst)) {
            interrupted = true;
            break;
        }
        match simulation.step() {
            Ok(stats) => {
                let last = finished(&simulation, step);
                totals.error_sum += stats.density_error_mean as f64;
                totals.error_max = totals.error_max.max(stats.density_error_max as f64);
                totals.neighbor_sum += stats.mean_neighbors as f64;
                totals.iteration_sum += stats.solver_iterations as f64;
                totals.max_speed = totals.max_speed.max(stats.max_speed as f64);
                if let Some(probes) = &mut probes {
                    let write_start = Instant::now();
                    probes.sample_if_due(&mut simulation)?;
                    totals.output_seconds += write_start.elapsed().as_secs_f64();
                }
                if step.is_multiple_of(every) || last {
                    let write_start = Instant::now();
                    output.write(&mut simulation)?;
                    totals.output_seconds += write_start.elapsed().as_secs_f64();
                    framed = Some(step);
                }
                if plan
                    .checkpoint_every
                    .is_some_and(|k| step.is_multiple_of(k) || last)
                {
                    let write_start = Instant::now();
                    write_checkpoint(&mut simulation, &totals, output.frames())?;
                    totals.output_seconds += write_start.elapsed().as_secs_f64();
                    checkpointed = Some(step);
                }
                if step.is_multiple_of(50) {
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
    if interrupted {
        // Stopped after a step: its state is the last frame and the checkpoint to resume from.
        let now = Some(simulation.steps());
        if framed != now {
            output.write(&mut simulation)?;
        }
        if checkpointed != now && plan.checkpoints_on_interrupt() {
            write_checkpoint(&mut simulation, &totals, output.frames())?;
        }
    }
    progress.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    totals.wall_time += wall;
    let taken = simulation.steps();
    let good_steps = if blow_up.is_some() {
        taken.saturating_sub(1)
    } else {
        taken
    };
    let timings = *simulation.timings();
    let run_steps = taken - first;
    let communication = Communication::over_ranks(&mut simulation);
    let summary = RunSummary {
        scene: name.to_owned(),
        status: if blow_up.is_some() {
            "blew_up"
        } else if interrupted {
            "interrupted"
        } else {
            "completed"
        }
        .into(),
        error: blow_up.as_ref().map(|e| e.to_string()),
        particles: n,
        steps: taken,
        simulated_time_s: simulation.time(),
        wall_time_s: totals.wall_time,
        steps_per_s: run_steps as f64 / wall,
        particle_steps_per_s: (run_steps as f64 * n as f64) / wall,
        density_error_mean: if good_steps > 0 {
            totals.error_sum / good_steps as f64
        } else {
            0.0
        },
        density_error_max: totals.error_max,
        method: simulation.method_name().into(),
        integrator: simulation.config().integrator.name().into(),
        threads: plan.threads,
        dt,
        neighbor_search: simulation.neighbor_search_name().into(),
        mean_neighbors: if good_steps > 0 {
            totals.neighbor_sum / good_steps as f64
        } else {
            simulation.last_stats().mean_neighbors as f64
        },
        solver_iterations_mean: if good_steps > 0 {
            totals.iteration_sum / good_steps as f64
        } else {
            0.0
        },
        max_speed: totals.max_speed,
        frames_written: output.frames(),
        output_dir: match &output {
            Output::None => None,
            Output::Series(w, _) => Some(w.dir().display().to_string()),
            Output::Pieces { dir, .. } => Some(dir.display().to_string()),
        },
        probes_file: probes
            .as_ref()
            .and_then(|p| p.writer.as_ref())
            .map(|w| w.path().display().to_string()),
        probe_samples: probes.as_ref().map_or(0, ProbeRecorder::rows),
        stage_seconds: StageSeconds {
            reorder: timings.reorder.as_secs_f64(),
            neighbor_search: timings.neighbor_search.as_secs_f64(),
            solver: timings.solver.as_secs_f64(),
            diagnostics: timings.diagnostics.as_secs_f64(),
            output: totals.output_seconds,
        },
        ranks: communication.ranks,
        halo_fraction: communication.ghosts as f64 / n.max(1) as f64,
        communication_s: communication.seconds,
        bytes_sent_per_step_per_rank: communication.bytes_sent as f64
            / (run_steps.max(1) as f64 * communication.ranks as f64),
        settling_steps: settled.map_or(0, |r| r.steps),
        settling_wall_s: settled.map_or(0.0, |r| r.wall.as_secs_f64()),
    };
    if let Some(path) = &plan.summary {
        let json = serde_json::to_string_pretty(&summary)?;
        sph_io::write_bytes_atomic(path, json.as_bytes())
            .with_context(|| format!("cannot write the summary {}", path.display()))?;
    }
    if !plan.quiet {
        print_summary(&summary);
    }
    if plan.profile {
        print_profile(&summary);
    }
    // --- `--preview`: draw the last state (see render.rs) ---
    // Every rank takes part in gathering the state; rank 0 draws it.
    let preview_state = (plan.preview && !interrupted).then(|| simulation.gathered_snapshot());
    let preview = if let Some(snapshot) = preview_state.filter(|_| plan.rank == 0) {
        let path = plan.out_dir.join("preview.png");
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
        if written.is_ok() && !plan.quiet {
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
        None if interrupted => {
            eprintln!(
                "interrupted after step {taken} (t = {:.4} s){}",
                simulation.time(),
                if plan.checkpoints_on_interrupt() {
                    format!(": continue with `sph resume {}`", plan.out_dir.display())
                } else {
                    String::new()
                }
            );
            Ok(ExitCode::from(130))
        }
        None => {
            preview.transpose()?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Whether `flag` is set on any rank (collective; `flag` in one process), so that every rank
/// stops at the same step.
fn any_rank(simulation: &mut Simulation, flag: bool) -> bool {
    match simulation.domain_mut() {
        None => flag,
        Some(domain) => domain
            .all_gather(vec![flag as u8])
            .iter()
            .any(|b| b.first() == Some(&1)),
    }
}

/// The decomposition's costs, over every rank (collective).
struct Communication {
    ranks: usize,
    ghosts: u64,
    /// The busiest rank's.
    seconds: f64,
    bytes_sent: u64,
}

impl Communication {
    fn over_ranks(simulation: &mut Simulation) -> Self {
        let Some(domain) = simulation.domain_mut() else {
            return Self {
                ranks: 1,
                ghosts: 0,
                seconds: 0.0,
                bytes_sent: 0,
            };
        };
        let mine = domain.communication();
        let mut bytes = (mine.ghosts as u64).to_le_bytes().to_vec();
        bytes.extend(mine.seconds.to_le_bytes());
        bytes.extend(mine.bytes_sent.to_le_bytes());
        let all = domain.all_gather(bytes);
        let word = |b: &[u8], k: usize| -> [u8; 8] { std::array::from_fn(|i| b[8 * k + i]) };
        Self {
            ranks: all.len(),
            ghosts: all.iter().map(|b| u64::from_le_bytes(word(b, 0))).sum(),
            seconds: all
                .iter()
                .map(|b| f64::from_le_bytes(word(b, 1)))
                .fold(0.0, f64::max),
            bytes_sent: all.iter().map(|b| u64::from_le_bytes(word(b, 2))).sum(),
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
    if s.settling_steps > 0 {
        println!(
            "settling             {} steps before t = 0 in {:.3} s (not in the wall time)",
            s.settling_steps, s.settling_wall_s
        );
    }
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
    println!(
        "solver iterations    {:.2} per step",
        s.solver_iterations_mean
    );
    match &s.output_dir {
        Some(dir) => println!("output               {} frames in {dir}", s.frames_written),
        None => println!("output               none"),
    }
    if let Some(file) = &s.probes_file {
        println!("probes               {} samples in {file}", s.probe_samples);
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
