//! `cargo xtask bench-sweep`: the seed paper's Figure 1 (FPS against particle count), on this
//! machine, for the paper's algorithm and for ours.
//!
//! Each case (the paper's three and the dam break) is refined to a ladder of particle counts with
//! [`sph_scenes::Overrides::spacing`]: the fluid keeps its volume, the support radius scales with
//! the spacing (same neighbour count) and the particle mass with its cube (same density). At every
//! count the step loop is timed one step at a time after a warm-up, and the median gives the
//! steps per second (the paper's FPS: simulation only, no output). Three configurations are
//! compared in one run: the paper's all-pairs search on one thread, the grid on one thread, and
//! the grid on all threads. A configuration climbs the ladder until the next point is predicted
//! not to fit its share of the time budget, or `--max-particles`.
//!
//! Writes `results.csv`, `fps_vs_particles.{svg,png}` and `summary.json` to the output folder
//! and prints a table.

use crate::fps_chart::{FpsChart, REAL_TIME_FPS, Style};
use crate::harness::{
    Session, SpacingTies, Table, csv_field, dedup, fixed, load_scene, log_above, median, opt_fixed,
    overrides, positive, progress_bar, round, spacing_for,
};
use crate::machine::{BUSY_CORES, CpuSample};
use anyhow::{Context, Result, bail};
use sph_scenes::LoadedScene;
use sph_solver::{NeighborAlgorithm, Simulation};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant};
/// A point timed while other processes kept more than [`BUSY_CORES`] busy is re-measured at
/// most this many times (only points that take under 10 s).
const BUSY_RETRIES: usize = 2;
/// The smallest rung of the ladder; every next one doubles.
const FIRST_TARGET: u64 = 250;

/// Flags of `cargo xtask bench-sweep`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A short sweep for CI smoke tests (a few small points, every configuration, short
    /// budgets; well under a minute on 2 cores).
    #[arg(long)]
    pub quick: bool,
    /// Largest particle count to try [default: 4096000, or 8000 with --quick].
    #[arg(long, value_name = "N")]
    pub max_particles: Option<u64>,
    /// Total wall-clock budget of the sweep in seconds [default: 300, or 20 with --quick].
    #[arg(long, value_name = "S")]
    pub budget_seconds: Option<f64>,
    /// Scenes to sweep, comma separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "case1,case2,case3,dam_break"
    )]
    pub cases: Vec<CaseName>,
    /// Configurations to compare, comma separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "all-pairs,grid-1,grid-all"
    )]
    pub configs: Vec<ConfigName>,
    /// Thread count of the "grid on all threads" configuration [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Output folder [default: target/bench-sweep under the workspace root].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// On a shared machine: before each point, wait while other processes keep more than 0.3
    /// cores busy, up to this many seconds in all (not counted in the budget).
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub wait_quiet: f64,
}

/// A bundled scene of the sweep.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum CaseName {
    /// Paper case 1: a 1000-particle block falls in a box.
    #[default]
    Case1,
    /// Paper case 2: two 500-particle blocks collide head on.
    Case2,
    /// Paper case 3: two 500-particle blocks collide off-axis.
    Case3,
    /// The SI dam break (8000 particles).
    #[value(name = "dam_break")]
    DamBreak,
}

impl CaseName {
    /// Key used in the CSV and JSON.
    pub fn key(self) -> &'static str {
        ["case1", "case2", "case3", "dam_break"][self as usize]
    }
    /// Human name for charts and tables.
    pub fn label(self) -> &'static str {
        [
            "case 1 (block)",
            "case 2 (front collision)",
            "case 3 (side collision)",
            "dam break",
        ][self as usize]
    }
    /// Scene file, relative to the workspace root.
    fn file(self) -> &'static str {
        [
            "scenes/paper/case1_block.ron",
            "scenes/paper/case2_front_collision.ron",
            "scenes/paper/case3_side_collision.ron",
            "scenes/dam_break.ron",
        ][self as usize]
    }
    /// The paper's minimum FPS at 1000 particles (§4), where it reports one.
    pub fn paper_fps(self) -> Option<f64> {
        [Some(14.2), Some(23.9), Some(23.8), None][self as usize]
    }
}

/// A configuration of the solver to time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ConfigName {
    /// The seed paper's algorithm: all-pairs neighbour search, one thread.
    #[default]
    AllPairs,
    /// The uniform grid on one thread.
    #[value(name = "grid-1")]
    Grid1,
    /// The uniform grid on all threads (`--threads`).
    GridAll,
}

/// A configuration with its thread count.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Config {
    pub name: ConfigName,
    /// Threads of its rayon pool.
    pub threads: usize,
}

impl Config {
    fn new(name: ConfigName, all_threads: usize) -> Self {
        let threads = [1, all_threads][(name == ConfigName::GridAll) as usize];
        Self { name, threads }
    }
    /// Key used in the CSV and JSON (`all_pairs_1t`, `grid_1t`, `grid_2t`).
    pub fn key(&self) -> String {
        let search = ["all_pairs", "grid"][self.grid() as usize];
        format!("{search}_{}t", self.threads)
    }
    /// Whether it searches with the grid (not all pairs).
    fn grid(&self) -> bool {
        self.name != ConfigName::AllPairs
    }
    /// Human name for charts and tables.
    pub fn label(&self) -> String {
        let plural = if self.threads == 1 { "" } else { "s" };
        let threads = format!("{} thread{plural}", self.threads);
        if self.grid() {
            format!("grid, {threads}")
        } else {
            format!("all-pairs, {threads} (paper's algorithm)")
        }
    }
    fn algorithm(&self) -> NeighborAlgorithm {
        [NeighborAlgorithm::AllPairs, NeighborAlgorithm::Grid][self.grid() as usize]
    }
    /// Expected growth of a step's cost with the particle count (its exponent) before two
    /// points have been measured, and the range the fitted exponent is clamped to when
    /// predicting the next point.
    fn exponents(&self) -> (f64, (f64, f64)) {
        [(2.0, (1.0, 2.0)), (1.0, (1.0, 1.5))][self.grid() as usize]
    }
    /// How its line looks on the chart.
    pub fn style(&self) -> Style {
        [
            Style::DashedTriangles,
            Style::ThinHollowCircles,
            Style::ThickDots,
        ][self.name as usize]
    }
}

/// Knobs that `--quick` changes.
#[derive(Clone, Copy, Debug)]
struct Plan {
    max_particles: u64,
    budget: Duration,
    warmup_steps: usize,
    min_steps: usize,
    max_steps: usize,
    /// Most restarts from the initial state after blow-ups within one point.
    max_restarts: usize,
}

impl Plan {
    fn from_args(args: &Args) -> Result<Self> {
        let (max_particles, budget, warmup_steps, min_steps, max_steps) = if args.quick {
            (8_000, 20.0, 1, 5, 12)
        } else {
            (4_096_000, 300.0, 2, 5, 200)
        };
        let max_particles = args.max_particles.unwrap_or(max_particles);
        let budget = positive("--budget-seconds", args.budget_seconds.unwrap_or(budget))?;
        if max_particles < FIRST_TARGET {
            bail!("--max-particles must be at least {FIRST_TARGET}, got {max_particles}");
        }
        Ok(Self {
            max_particles,
            budget: Duration::from_secs_f64(budget),
            warmup_steps,
            min_steps,
            max_steps,
            max_restarts: 4,
        })
    }

    /// The ladder of target counts: 250, 500, 1000, ... up to `max_particles`.
    fn targets(&self) -> Vec<u64> {
        std::iter::successors(Some(FIRST_TARGET), |n| Some(n * 2))
            .take_while(|&n| n <= self.max_particles)
            .collect()
    }
}

/// One measured point of a sweep.
#[derive(Clone, Debug, Default)]
pub struct Point {
    pub case: CaseName,
    pub config: Config,
    /// Name the solver reports for its neighbour search.
    pub neighbor_search: &'static str,
    /// The count aimed at.
    pub target: u64,
    /// The count the spacing actually gave.
    pub particles: u64,
    pub spacing: f32,
    pub support: f32,
    /// Mean neighbour count over the timed steps.
    pub mean_neighbors: f64,
    /// Median wall time of one timed step (s).
    pub median_step_s: f64,
    /// Fastest timed step (s).
    pub min_step_s: f64,
    pub timed_steps: usize,
    /// Steps run before timing.
    pub warmup_steps: usize,
    /// Building the scene and `Simulation::new` (initial neighbour search and densities), in s.
    pub setup_s: f64,
    /// Mean time per timed step in each stage (s): neighbour search, method, diagnostics,
    /// reordering.
    pub stages: [f64; 4],
    /// The first blow-up, if any (the run was restarted from its initial state).
    pub blow_up: Option<String>,
    pub restarts: usize,
    /// Cores kept busy by other processes while the steps were timed (0 on a quiet machine;
    /// anything near 1 on 2 cores makes the multi-threaded timing meaningless); `None` when the
    /// timed steps took under half a second (too short to tell).
    pub other_cores: Option<f64>,
}

impl Point {
    /// Steps per second from the median step.
    pub fn steps_per_s(&self) -> f64 {
        1.0 / self.median_step_s
    }
    /// Particle updates per second.
    pub fn particle_steps_per_s(&self) -> f64 {
        self.particles as f64 / self.median_step_s
    }
}

/// The measured ladder of one case and configuration.
#[derive(Clone, Debug)]
pub struct Series {
    pub case: CaseName,
    pub config: Config,
    /// Points in increasing particle count.
    pub points: Vec<Point>,
    /// Why the ladder stopped.
    pub stopped: String,
}

/// Times one point: warm-up, then steps one at a time until the point's budget or the step cap.
fn measure(
    (case, scene): (CaseName, &LoadedScene),
    config: Config,
    pool: &rayon::ThreadPool,
    target: u64,
    spacing: f32,
    plan: &Plan,
    point_budget: Duration,
) -> Result<Point> {
    let started = Instant::now();
    let mut setup = scene.build(&overrides(spacing, None))?;
    setup.config.neighbor_search = config.algorithm();
    let particles = setup.positions.len() as u64;
    let support = setup.config.support_radius;
    let new_sim = || {
        Simulation::new(
            setup.config.clone(),
            setup.positions.clone(),
            setup.velocities.clone(),
        )
    };
    pool.install(|| -> Result<Point> {
        let mut sim = new_sim()?;
        let setup_s = started.elapsed().as_secs_f64();
        let neighbor_search = sim.neighbor_search_name();
        let mut blow_up: Option<String> = None;
        let mut restarts = 0;
        let mut warmup_steps = 0;
        while warmup_steps < plan.warmup_steps {
            warmup_steps += 1;
            if let Err(e) = sim.step() {
                blow_up.get_or_insert_with(|| format!("warm-up: {e}"));
                restarts += 1;
                sim = new_sim()?;
                break;
            }
        }
        let mut times = Vec::with_capacity(plan.max_steps);
        let mut neighbors = 0.0;
        let mut stages = [0.0; 4];
        let timing_start = Instant::now();
        let cpu_before = CpuSample::now();
        let mut before = *sim.timings();
        loop {
            let t = Instant::now();
            let result = sim.step();
            times.push(t.elapsed().as_secs_f64());
            let after = *sim.timings();
            let spent = [
                after.neighbor_search - before.neighbor_search,
                after.solver - before.solver,
                after.diagnostics - before.diagnostics,
                after.reorder - before.reorder,
            ];
            for (acc, d) in stages.iter_mut().zip(spent) {
                *acc += d.as_secs_f64();
            }
            neighbors += f64::from(sim.last_stats().mean_neighbors);
            let done = times.len() >= plan.max_steps
                || (times.len() >= plan.min_steps && timing_start.elapsed() >= point_budget);
            if let Err(e) = result {
                blow_up.get_or_insert_with(|| e.to_string());
                if done || restarts >= plan.max_restarts {
                    break;
                }
                restarts += 1;
                sim = new_sim()?;
            } else if done {
                break;
            }
            before = *sim.timings();
        }
        let other_cores = cpu_before
            .zip(CpuSample::now())
            .and_then(|(a, b)| a.other_cores(&b));
        let n = times.len() as f64;
        let median_step_s = median(&mut times);
        Ok(Point {
            case,
            config,
            neighbor_search,
            target,
            particles,
            spacing,
            support,
            mean_neighbors: neighbors / n,
            median_step_s,
            min_step_s: times.iter().copied().fold(f64::INFINITY, f64::min),
            timed_steps: times.len(),
            warmup_steps,
            setup_s,
            stages: stages.map(|s| s / n),
            blow_up,
            restarts,
            other_cores,
        })
    })
}

/// Predicted wall time of the next point from the last one (or two) of a series.
fn predict_next(series: &[Point], config: &Config, next_particles: u64, plan: &Plan) -> f64 {
    let last = series.last().expect("a measured point");
    let (nominal, (lo, hi)) = config.exponents();
    let fit = match series {
        [.., a, b] if b.particles > a.particles => {
            (b.median_step_s / a.median_step_s).ln()
                / (b.particles as f64 / a.particles as f64).ln()
        }
        _ => f64::NAN,
    };
    let exponent = if fit.is_finite() {
        fit.clamp(lo, hi)
    } else {
        nominal
    };
    let growth = (next_particles as f64 / last.particles as f64).powf(exponent);
    let steps = (plan.warmup_steps + plan.min_steps) as f64;
    growth * (last.setup_s + steps * last.median_step_s)
}

/// Runs the sweep and writes every output file.
pub fn run(args: Args) -> Result<()> {
    let plan = Plan::from_args(&args)?;
    let mut session = Session::start(args.out.as_deref(), "target/bench-sweep", args.wait_quiet)?;
    let all_threads = session.threads(args.threads);
    let cases = dedup(&args.cases)
        .into_iter()
        .map(|name| Ok((name, load_scene(&session.root, name.file())?)))
        .collect::<Result<Vec<_>>>()?;
    let configs: Vec<Config> = dedup(&args.configs)
        .into_iter()
        .map(|c| Config::new(c, all_threads))
        .collect();
    if cases.is_empty() || configs.is_empty() {
        bail!("nothing to sweep: give at least one case and one configuration");
    }
    let targets = plan.targets();

    // Configuration-major order: the all-pairs series, which stop early, leave their unused
    // share to the grid series after them.
    let jobs: Vec<((CaseName, &LoadedScene), Config)> = configs
        .iter()
        .flat_map(|&config| cases.iter().map(move |(c, s)| ((*c, s), config)))
        .collect();
    let template = "{elapsed_precise} [{bar:30}] {pos}/{len} points  {msg}";
    let progress = progress_bar(jobs.len() * targets.len(), template);
    let log = |line: String| log_above(&progress, line);
    log(format!(
        "bench-sweep: {} cases x {} configurations, targets {}..{} particles, budget {:.0} s, on {}",
        cases.len(),
        configs.len(),
        targets.first().copied().unwrap_or(0),
        targets.last().copied().unwrap_or(0),
        plan.budget.as_secs_f64(),
        session.machine.describe()
    ));
    session.warn_if_busy(log);

    let pools = configs
        .iter()
        .map(|c| Ok((c.threads, crate::harness::thread_pool(c.threads)?)))
        .collect::<Result<std::collections::BTreeMap<_, _>>>()?;

    let mut all: Vec<Series> = Vec::new();
    for (j, &(case, config)) in jobs.iter().enumerate() {
        let pool = &pools[&config.threads];
        // Budgets count the sweep's own time, not time spent waiting for a quiet machine.
        let elapsed =
            |session: &Session| Duration::from_secs_f64(session.wall_s() - session.waited_s());
        let remaining = plan.budget.saturating_sub(elapsed(&session));
        let share = remaining / (jobs.len() - j) as u32;
        let series_start = elapsed(&session);
        let point_budget = share / targets.len() as u32;
        let mut points: Vec<Point> = Vec::new();
        let mut stopped = format!("reached --max-particles {}", plan.max_particles);
        let mut done_points = 0;
        for &target in &targets {
            let (spacing, count) = spacing_for(case.1, target, SpacingTies::Smallest)?;
            if points.last().is_some_and(|p| p.particles >= count) {
                done_points += 1;
                progress.inc(1);
                continue;
            }
            // Per-axis rounding may overshoot a target a little; never by much.
            if count as f64 > plan.max_particles as f64 * 1.25 {
                break;
            }
            let left = share
                .saturating_sub(elapsed(&session).saturating_sub(series_start))
                .as_secs_f64();
            if !points.is_empty() {
                let predicted = predict_next(&points, &config, count, &plan);
                if predicted > left {
                    stopped = format!(
                        "time budget: {count} particles predicted to take {predicted:.1} s, {left:.1} s left of this series' {:.1} s",
                        share.as_secs_f64()
                    );
                    break;
                }
            } else if left <= 0.0 {
                stopped = "time budget: no time left for this series".to_owned();
                break;
            }
            let what = format!("{} {} {count} particles", case.0.key(), config.key());
            progress.set_message(what.clone());
            // Other processes on the machine distort the timing (on 2 cores, one busy process
            // halves a 2-thread run): a cheap point measured while the machine was busy is
            // measured again, and the least disturbed measurement is kept.
            let busy = |p: &Point| p.other_cores.unwrap_or(0.0);
            let attempts = session.repeat_while_disturbed(BUSY_RETRIES, &log, |_| {
                let started = Instant::now();
                let p = measure(case, config, pool, target, spacing, &plan, point_budget)
                    .with_context(|| what.clone())?;
                let again = busy(&p) > BUSY_CORES && started.elapsed() <= Duration::from_secs(10);
                Ok((p, again))
            })?;
            let point = attempts
                .into_iter()
                .reduce(|best, p| if busy(&p) < busy(&best) { p } else { best })
                .context("measured at least once")?;
            log(format!(
                "{:<10} {:<13} {:>9} particles {:>7.1} neighbours {:>10.3} ms/step {:>9.1} FPS {:>4} steps{}{}",
                case.0.key(),
                config.key(),
                point.particles,
                point.mean_neighbors,
                point.median_step_s * 1e3,
                point.steps_per_s(),
                point.timed_steps,
                point
                    .other_cores
                    .filter(|&c| c > 0.25)
                    .map(|c| format!("  (other processes busy on {c:.2} cores)"))
                    .unwrap_or_default(),
                point
                    .blow_up
                    .as_ref()
                    .map(|b| format!("  BLEW UP ({} restarts): {b}", point.restarts))
                    .unwrap_or_default()
            ));
            points.push(point);
            done_points += 1;
            progress.inc(1);
        }
        progress.inc((targets.len() - done_points) as u64);
        all.push(Series {
            case: case.0,
            config,
            points,
            stopped,
        });
    }
    progress.finish_and_clear();
    let (wall, waited) = (session.wall_s(), session.waited_s());

    // Series in case-major order for the outputs.
    all.sort_by_key(|s| {
        (
            s.case as usize,
            configs.iter().position(|c| *c == s.config).unwrap_or(0),
        )
    });

    session.write("results.csv", &results_csv(&all))?;
    let swept: Vec<CaseName> = cases.iter().map(|c| c.0).collect();
    session.draw(
        "fps_vs_particles",
        &FpsChart {
            title: "SPH solver speed: simulation steps per second against particle count",
            caption: &session.caption(),
            series: &all,
            cases: &swept,
        },
    )?;
    session.write_json("summary.json", &summary_json(&all, &session, &plan))?;

    print!("{}", table().text(all.iter().flat_map(|s| &s.points)));
    println!();
    print!("{}", headline(&all));
    println!(
        "\nsweep took {wall:.1} s ({waited:.1} s of it waiting for a quiet machine; budget {:.0} s); wrote {}",
        plan.budget.as_secs_f64(),
        session.written()
    );
    Ok(())
}

/// The CSV of every point.
fn results_csv(all: &[Series]) -> String {
    Table::<Point>::new()
        .col("case", |p| p.case.key().to_owned())
        .col("config", |p| p.config.key())
        .col("neighbor_search", |p| p.neighbor_search.to_owned())
        .col("threads", |p| p.config.threads.to_string())
        .col("target_particles", |p| p.target.to_string())
        .col("particles", |p| p.particles.to_string())
        .col("spacing", |p| p.spacing.to_string())
        .col("support_radius", |p| p.support.to_string())
        .col("mean_neighbors", |p| fixed(p.mean_neighbors, 2))
        .col("median_step_ms", |p| fixed(p.median_step_s * 1e3, 6))
        .col("min_step_ms", |p| fixed(p.min_step_s * 1e3, 6))
        .col("steps_per_s", |p| fixed(p.steps_per_s(), 4))
        .fixed("particle_steps_per_s", 1, Point::particle_steps_per_s)
        .col("timed_steps", |p| p.timed_steps.to_string())
        .col("warmup_steps", |p| p.warmup_steps.to_string())
        .col("setup_s", |p| fixed(p.setup_s, 4))
        .col("search_ms", |p| fixed(p.stages[0] * 1e3, 6))
        .col("solver_ms", |p| fixed(p.stages[1] * 1e3, 6))
        .col("diagnostics_ms", |p| fixed(p.stages[2] * 1e3, 6))
        .col("reorder_ms", |p| fixed(p.stages[3] * 1e3, 6))
        .col("other_cores_busy", |p| opt_fixed(p.other_cores, 2))
        .col("blow_up", |p| csv_field(p.blow_up.as_deref().unwrap_or("")))
        .col("restarts", |p| p.restarts.to_string())
        .csv(all.iter().flat_map(|s| &s.points))
}

/// The largest particle count at `fps` or more, from a series' points.
#[derive(Clone, Debug, PartialEq)]
pub enum RealTimeLimit {
    /// No point reached it.
    None,
    /// Interpolated in log-log between the last point at or above and the next one below.
    Interpolated {
        particles: f64,
        between: [(u64, f64); 2],
    },
    /// Every point from the last one at or above is at or above: a lower bound.
    LargestMeasured { particles: u64, fps: f64 },
}

impl RealTimeLimit {
    fn of(points: &[Point], fps: f64) -> Self {
        let Some(i) = points.iter().rposition(|p| p.steps_per_s() >= fps) else {
            return Self::None;
        };
        let a = &points[i];
        match points.get(i + 1) {
            None => Self::LargestMeasured {
                particles: a.particles,
                fps: a.steps_per_s(),
            },
            Some(b) => {
                let (xa, xb) = ((a.particles as f64).ln(), (b.particles as f64).ln());
                let (ya, yb) = (a.steps_per_s().ln(), b.steps_per_s().ln());
                let x = if ya > yb {
                    xa + (fps.ln() - ya) * (xb - xa) / (yb - ya)
                } else {
                    xa
                };
                Self::Interpolated {
                    particles: x.exp(),
                    between: [
                        (a.particles, a.steps_per_s()),
                        (b.particles, b.steps_per_s()),
                    ],
                }
            }
        }
    }
    fn particles(&self) -> Option<u64> {
        match self {
            Self::None => None,
            Self::Interpolated { particles, .. } => Some(*particles as u64),
            Self::LargestMeasured { particles, .. } => Some(*particles),
        }
    }
    fn describe(&self) -> String {
        match self {
            Self::None => "none: no point reached 30 FPS".to_owned(),
            Self::Interpolated { particles, .. } => format!("~{:.0} (interpolated)", particles),
            Self::LargestMeasured { particles, .. } => {
                format!(">= {particles} (largest measured; the ladder stopped above 30 FPS)")
            }
        }
    }
    fn json(&self) -> serde_json::Value {
        use serde_json::json;
        match self {
            Self::None => json!({ "particles": null, "method": "none" }),
            Self::Interpolated { particles, between } => json!({
                "particles": *particles as u64,
                "method": "interpolated",
                "between": between
                    .iter()
                    .map(|(n, f)| json!({ "particles": n, "steps_per_s": round(*f, 3) }))
                    .collect::<Vec<_>>(),
            }),
            Self::LargestMeasured { particles, fps } => json!({
                "particles": particles,
                "method": "largest_measured",
                "steps_per_s": round(*fps, 3),
            }),
        }
    }
}

fn summary_json(all: &[Series], session: &Session, plan: &Plan) -> serde_json::Value {
    use serde_json::{Map, Value, json};
    let mut cases = Map::new();
    for s in all {
        let entry = cases.entry(s.case.key()).or_insert_with(|| json!({}));
        let mut v = RealTimeLimit::of(&s.points, REAL_TIME_FPS).json();
        v["threads"] = json!(s.config.threads);
        v["neighbor_search"] = json!(s.points.first().map(|p| p.neighbor_search));
        v["largest_measured_particles"] = json!(s.points.last().map(|p| p.particles));
        v["blow_ups"] = json!(s.points.iter().filter(|p| p.blow_up.is_some()).count());
        v["ladder_stopped"] = json!(s.stopped);
        entry[s.config.key()] = v;
    }
    session.summary(json!({
        "load_average_1min": session.load_json(),
        "budget_seconds": plan.budget.as_secs_f64(),
        "wall_seconds": round(session.wall_s(), 3),
        "seconds_waited_for_a_quiet_machine": round(session.waited_s(), 3),
        "points_disturbed_by_other_processes": all
            .iter()
            .flat_map(|s| &s.points)
            .filter(|p| p.other_cores.unwrap_or(0.0) > BUSY_CORES)
            .count(),
        "max_particles": plan.max_particles,
        "real_time_fps": REAL_TIME_FPS,
        "largest_particles_at_real_time": Value::Object(cases),
    }))
}

/// The printed table of every point.
fn table() -> Table<'static, Point> {
    // Shares of the stages' total, in percent.
    let share = |p: &Point, stage: usize| {
        let total: f64 = p.stages.iter().sum();
        fixed(100.0 * p.stages[stage] / total.max(f64::MIN_POSITIVE), 1)
    };
    Table::new()
        .aligned("case", -10, |p: &Point| p.case.key().to_owned())
        .aligned("config", -13, |p| p.config.key())
        .aligned("particles", 9, |p| p.particles.to_string())
        .aligned("neighbours", 10, |p| fixed(p.mean_neighbors, 1))
        .aligned("ms/step", 12, |p| fixed(p.median_step_s * 1e3, 3))
        .aligned("FPS", 11, |p| fixed(p.steps_per_s(), 2))
        .aligned("particle-st/s", 14, |p| {
            format!("{:.3e}", p.particle_steps_per_s())
        })
        .aligned("steps", 6, |p| p.timed_steps.to_string())
        .aligned("search%", 8, move |p| share(p, 0))
        .aligned("solver%", 7, move |p| share(p, 1))
        .aligned("busy", 6, |p| opt_fixed(p.other_cores, 2))
        .aligned(" note", 0, |p| {
            p.blow_up
                .as_ref()
                .map(|b| format!(" blew up: {b}"))
                .unwrap_or_default()
        })
}

/// The largest count at 30 FPS per case and configuration, and the gain over the paper's
/// algorithm.
fn headline(all: &[Series]) -> String {
    let mut s = format!("largest particle count at >= {REAL_TIME_FPS} FPS:\n");
    for series in all {
        let limit = RealTimeLimit::of(&series.points, REAL_TIME_FPS);
        let _ = writeln!(
            s,
            "  {:<10} {:<13} {}   (ladder: {})",
            series.case.key(),
            series.config.key(),
            limit.describe(),
            series.stopped
        );
    }
    let limit = |case: CaseName, name: ConfigName| {
        all.iter()
            .find(|s| s.case == case && s.config.name == name)
            .and_then(|s| RealTimeLimit::of(&s.points, REAL_TIME_FPS).particles())
    };
    for case in dedup(&all.iter().map(|s| s.case).collect::<Vec<_>>()) {
        if let (Some(paper), Some(ours)) = (
            limit(case, ConfigName::AllPairs),
            limit(case, ConfigName::GridAll),
        ) && paper > 0
        {
            let _ = writeln!(
                s,
                "  {:<10} grid on all threads vs all-pairs on one: {ours} vs {paper} particles ({:.0}x)",
                case.key(),
                ours as f64 / paper as f64
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(particles: u64, fps: f64) -> Point {
        Point {
            particles,
            median_step_s: 1.0 / fps,
            ..Point::default()
        }
    }

    #[test]
    fn real_time_limit_interpolates_in_log_log() {
        // fps = 1e6 / n: 30 FPS at n = 33333.
        let points = [point(10_000, 100.0), point(100_000, 10.0)];
        match RealTimeLimit::of(&points, 30.0) {
            RealTimeLimit::Interpolated { particles, .. } => {
                assert!((particles - 1e6 / 30.0).abs() < 1.0, "{particles}")
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            RealTimeLimit::of(&points[..1], 30.0),
            RealTimeLimit::LargestMeasured {
                particles: 10_000,
                fps: 100.0
            }
        );
        assert_eq!(RealTimeLimit::of(&points[1..], 30.0), RealTimeLimit::None);
    }

    #[test]
    fn ladder_doubles_up_to_the_cap() {
        let args = crate::harness::parse_args(&["--quick", "--max-particles", "4000"]);
        let plan = Plan::from_args(&args).unwrap();
        assert_eq!(plan.targets(), [250, 500, 1000, 2000, 4000]);
    }

    #[test]
    fn spacing_hits_the_targets_and_keeps_the_neighbour_ratio() {
        let scene = load_scene(&crate::harness::workspace_root(), CaseName::Case1.file()).unwrap();
        for target in [250, 1000, 8000, 64_000] {
            let (spacing, count) = spacing_for(&scene, target, SpacingTies::Smallest).unwrap();
            let ratio = count as f64 / target as f64;
            assert!((0.8..1.25).contains(&ratio), "{target}: {count}");
            let setup = scene.build(&overrides(spacing, None)).unwrap();
            assert_eq!(setup.positions.len() as u64, count);
            let h_over_s = setup.config.support_radius / spacing;
            assert!((h_over_s - 1.0 / 0.2554).abs() < 1e-3, "{h_over_s}");
        }
    }
}
