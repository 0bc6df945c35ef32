//! `cargo xtask accuracy`: what each method's accuracy costs. For every method over a ladder of
//! resolutions and time steps, on the Martin & Moyce dam break (`scenes/validation/
//! martin_moyce.ron`) and on the resting tank (`scenes/validation/hydrostatic_tank.ron`): wall
//! seconds per simulated second against the mean density error, and on the dam break also
//! against the surge-front error relative to Martin & Moyce (1952).
//!
//! The time steps scale with the spacing (a constant Courant number per rung), so each method's
//! points trace a path from cheap and coarse to fine and expensive. Points run one at a time on
//! all threads (the wall time is an axis), each preceded by an optional wait for a quiet machine;
//! the cores other processes kept busy during each point are recorded, and the output says so
//! when they were many. Writes `points.csv`, `summary.json` and `pareto.{svg,png}` (one panel
//! per error measure, the Pareto front of all methods marked) to the output folder, and prints a
//! table and each front.

use crate::chart::Panels;
use crate::harness::{
    Session, Table, Tally, busy_during, csv_field, dedup, fixed, opt_fixed, overrides, round,
};
use crate::machine::BUSY_CORES;
use crate::pareto_chart::ScatterPanel;
use crate::stability::ENERGY_GAIN_LIMIT;
use anyhow::{Context, Result, bail};
use sph_scenes::LoadedScene;
use sph_solver::diagnostics::surge_front;
use sph_solver::{Method, Simulation};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The dam break's scene file.
pub const DAM_BREAK: &str = "scenes/validation/martin_moyce.ron";
/// The resting tank's scene file.
pub const TANK: &str = "scenes/validation/hydrostatic_tank.ron";
/// The experiment's data.
pub const MARTIN_MOYCE_DATA: &str = "tests/data/martin_moyce_1952.csv";
/// Simulated seconds of a tank run.
pub const TANK_DURATION_S: f64 = 1.0;

/// Flags of `cargo xtask accuracy`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A few coarse points per method for CI smoke tests (well under 30 s on 2 cores).
    #[arg(long)]
    pub quick: bool,
    /// Methods to measure, comma separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "wcsph,pcisph,dfsph,pbf"
    )]
    pub methods: Vec<crate::stability::MethodArg>,
    /// Threads of the pool every point runs on [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Output folder [default: target/accuracy under the workspace root].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// On a shared machine: before each point, wait while other processes keep more than 0.3
    /// cores busy, up to this many seconds in all.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub wait_quiet: f64,
    /// Also run salva3d 0.11's DFSPH (the peer project of `cargo xtask bench-peers`, built on
    /// demand) on the Martin & Moyce ladder. The quoted SPlisHSPlasH points are always drawn.
    #[arg(long)]
    pub peers: bool,
}

/// Who computed a point: sph, or a peer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solver {
    /// This project.
    Sph,
    /// salva3d 0.11's DFSPH, run here (`xtask/peers/salva/`).
    Salva,
    /// SPlisHSPlasH 2.16, quoted from `../shared/ANCHORS.md` (measured on this kind of machine,
    /// not in this run): drawn, but kept off the Pareto fronts.
    SplishSplashQuoted,
}

impl Solver {
    /// Name in the CSV.
    pub fn name(self) -> &'static str {
        ["sph", "salva3d 0.11", "SPlisHSPlasH 2.16 (quoted)"][self as usize]
    }
}

/// SPlisHSPlasH 2.16 on Martin & Moyce (n² = 2, a = 0.25 m, 36k fluid particles, volume-map
/// walls, ν = 0.01 m²/s, 0.45 s simulated), from `../shared/ANCHORS.md`: (method, particles,
/// wall seconds, front RMS).
const SPLISHSPLASH_MARTIN_MOYCE: [(Method, usize, f64, f64); 2] = [
    (Method::Dfsph, 36_000, 39.0, 0.043),
    (Method::Wcsph, 36_000, 195.0, 0.032),
];
/// Simulated seconds of the quoted SPlisHSPlasH runs.
const SPLISHSPLASH_SIMULATED_S: f64 = 0.45;

/// Which scene a point ran.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Case {
    DamBreak,
    Tank,
}

impl Case {
    /// Key for the CSV.
    pub fn key(self) -> &'static str {
        ["martin_moyce", "tank"][self as usize]
    }
    /// Scene file, relative to the workspace root.
    fn file(self) -> &'static str {
        [DAM_BREAK, TANK][self as usize]
    }
}

/// One point to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Job {
    pub case: Case,
    pub method: Method,
    /// Particle spacing (m).
    pub spacing: f32,
    /// Time step (s).
    pub dt: f32,
}

/// A measured point.
#[derive(Clone, Debug)]
pub struct Point {
    pub job: Job,
    pub particles: usize,
    pub steps: u64,
    /// Simulated seconds.
    pub simulated_s: f64,
    /// Wall seconds of the step loop (setup excluded).
    pub wall_s: f64,
    /// Mean over the steps of the mean compression (`StepStats::density_error_mean`).
    pub density_error: f64,
    /// Relative RMS deviation of the surge front from the tabulated experiment (dam break).
    pub front_error: Option<f64>,
    /// Mean pressure-solver iterations per step.
    pub mean_iterations: f64,
    /// The blow-up, if the run blew up (its errors are then not comparable).
    pub blow_up: Option<String>,
    /// Largest rise of kinetic + potential energy above its initial value, relative to it.
    pub energy_gain: f64,
    /// Cores other processes kept busy during the point (`None` under half a second).
    pub other_cores: Option<f64>,
    pub solver: Solver,
}

impl Point {
    /// A run that neither blew up nor gained more than [`ENERGY_GAIN_LIMIT`] of its energy
    /// (nothing in either scene adds energy): only such runs compete for the Pareto front.
    pub fn valid(&self) -> bool {
        self.blow_up.is_none() && self.energy_gain <= ENERGY_GAIN_LIMIT
    }
    /// Whether it competes for the Pareto fronts: valid and measured in this run.
    fn on_chart_front(&self) -> bool {
        self.valid() && self.solver != Solver::SplishSplashQuoted
    }
    /// Wall seconds per simulated second: the cost axis.
    pub fn cost(&self) -> f64 {
        self.wall_s / self.simulated_s.max(f64::MIN_POSITIVE)
    }
    /// What the run printed as it went: scene, method, size, step, cost, errors, energy.
    fn progress_line(&self) -> String {
        let job = &self.job;
        let mut line = format!(
            "{:<12} {:<6} {:>5} particles dt {:>7.4} ms: {:>8.2} wall s/sim s",
            job.case.key(),
            job.method.name(),
            self.particles,
            job.dt as f64 * 1e3,
            self.cost(),
        );
        let busy = self.other_cores.filter(|&c| c > BUSY_CORES);
        let notes = [
            (self.density_error.is_finite())
                .then(|| format!(", density {:.3} %", self.density_error * 100.0)),
            self.front_error
                .map(|e| format!(", front {:.1} %", e * 100.0)),
            Some(format!(", energy {:+.2} %", self.energy_gain * 100.0)),
            busy.map(|c| format!(" [other processes: {c:.2} cores]")),
            self.blow_up.as_ref().map(|b| format!(" BLEW UP: {b}")),
        ];
        line.extend(notes.into_iter().flatten());
        line
    }
}

/// The ladders: resolutions (spacings) and time steps, the steps scaled with the spacing.
pub fn plan(quick: bool, methods: &[Method]) -> Vec<Job> {
    // Dam break: a = 0.2 m at a/10 (1000 particles), a/14 (2744), a/20 (8000).
    // Tank: 0.04 m (1500 particles), 0.03 m (3380).
    let (dam_spacings, tank_spacings): (&[f32], &[f32]) = if quick {
        (&[0.02], &[0.04])
    } else {
        (&[0.02, 0.2 / 14.0, 0.01], &[0.04, 0.03])
    };
    // Steps at the coarsest spacing (ms); finer rungs scale them by spacing / coarsest.
    let dam_steps = |m: Method| -> &'static [f32] {
        match (m, quick) {
            (Method::Wcsph, true) => &[0.25],
            (_, true) => &[1.0],
            (Method::Wcsph, false) => &[0.125, 0.25, 0.5],
            (Method::Dfsph, false) => &[0.5, 1.0, 2.0, 4.0],
            (_, false) => &[0.5, 1.0, 2.0],
        }
    };
    let tank_steps = |m: Method| -> &'static [f32] {
        match (m, quick) {
            (Method::Wcsph, true) => &[0.5],
            (_, true) => &[4.0],
            (Method::Wcsph, false) => &[0.25, 0.5, 1.0],
            (Method::Pcisph, false) => &[1.0, 2.0, 4.0],
            (_, false) => &[1.0, 2.0, 4.0, 8.0],
        }
    };
    let mut jobs = Vec::new();
    for &method in methods {
        for (case, spacings, steps, coarsest) in [
            (Case::DamBreak, dam_spacings, dam_steps(method), 0.02f32),
            (Case::Tank, tank_spacings, tank_steps(method), 0.04),
        ] {
            for &spacing in spacings {
                for &dt_ms in steps {
                    jobs.push(Job {
                        case,
                        method,
                        spacing,
                        dt: dt_ms * 1e-3 * spacing / coarsest,
                    });
                }
            }
        }
    }
    jobs
}

/// The tabulated Martin & Moyce surge front, (T, Z).
pub fn martin_moyce_data(root: &Path) -> Result<Vec<(f64, f64)>> {
    let path = root.join(MARTIN_MOYCE_DATA);
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut data = Vec::new();
    for line in text.lines().filter(|l| l.starts_with("tabulated,")) {
        let fields: Vec<&str> = line.split(',').collect();
        let (Some(t), Some(z)) = (fields.get(1), fields.get(2)) else {
            bail!("{}: bad line {line:?}", path.display());
        };
        data.push((t.trim().parse()?, z.trim().parse()?));
    }
    if data.is_empty() {
        bail!("{}: no tabulated points", path.display());
    }
    Ok(data)
}

/// The Martin & Moyce column of a built scene: its back wall, its width a (from the wall to the
/// fluid's far edge) and the time scale √(2g/a) of the tabulated T.
struct Column {
    wall: f64,
    width: f64,
    time_scale: f64,
}

impl Column {
    fn of(setup: &sph_scenes::Setup) -> Self {
        let wall = setup.config.container.as_ref().map_or(0.0, |c| c.min.x) as f64;
        let width = setup
            .positions
            .iter()
            .map(|p| p.x as f64)
            .fold(f64::MIN, f64::max)
            + setup.spacing as f64 / 2.0
            - wall;
        let g = setup.config.gravity.length() as f64;
        Self {
            wall,
            width,
            time_scale: (2.0 * g / width).sqrt(),
        }
    }

    /// The simulated seconds of the tabulated points.
    fn times(&self, data: &[(f64, f64)]) -> Vec<f64> {
        data.iter().map(|&(t, _)| t / self.time_scale).collect()
    }

    /// The relative RMS deviation of `fronts` (x in m, one per tabulated point) from the data.
    fn front_rms(&self, fronts: &[f64], data: &[(f64, f64)]) -> f64 {
        let squared: f64 = fronts
            .iter()
            .zip(data)
            .map(|(front, &(_, z))| (((front - self.wall) / self.width - z) / z).powi(2))
            .sum();
        (squared / data.len() as f64).sqrt()
    }
}

/// Runs one point on the current thread pool.
fn measure(scene: &LoadedScene, job: Job, data: &[(f64, f64)]) -> Result<Point> {
    let mut setup = scene.build(&overrides(job.spacing, Some(job.method)))?;
    setup.config.time_step = job.dt;
    let particles = setup.positions.len();
    let column = Column::of(&setup);
    let spacing = setup.spacing;
    // The chart marks energy gains itself (hollow markers): the solver's energy stop is off.
    let mut config = setup.config;
    config.energy_growth_limit = None;
    let mut sim = Simulation::new(config, setup.positions, setup.velocities)?;
    // A WCSPH tank settles before its start by default (`sph_scenes::EQUILIBRIUM_START`): not
    // part of the run the point measures, neither its cost nor its errors.
    let mut blow_up = sim.settle_before_start().err().map(|e| e.to_string());
    let mut tally = Tally::new(&sim);
    let started = Instant::now();
    let mut step_until = |sim: &mut Simulation, t: f64| -> bool {
        if blow_up.is_some() {
            return false;
        }
        while sim.time() < t - 1e-12 {
            match sim.step() {
                Ok(s) => tally.add(&s),
                Err(e) => {
                    blow_up = Some(e.to_string());
                    return false;
                }
            }
        }
        true
    };
    let mut front_error = None;
    match job.case {
        Case::DamBreak => {
            let mut fronts = Vec::with_capacity(data.len());
            for t in column.times(data) {
                if !step_until(&mut sim, t) {
                    break;
                }
                fronts.push(surge_front(&sim.particles().positions, spacing).unwrap_or(0.0));
            }
            if fronts.len() == data.len() {
                front_error = Some(column.front_rms(&fronts, data));
            }
        }
        Case::Tank => {
            step_until(&mut sim, TANK_DURATION_S);
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    Ok(Point {
        job,
        particles,
        steps: tally.steps,
        simulated_s: sim.time(),
        wall_s,
        density_error: tally.mean_density_error(),
        front_error,
        mean_iterations: tally.mean_iterations(),
        blow_up,
        energy_gain: tally.energy_gain,
        other_cores: None,
        solver: Solver::Sph,
    })
}

/// The salva3d peer on the Martin & Moyce scene at `job`'s spacing and step: the same lattice,
/// tank, mass, kernel support, viscosity and DFSPH tolerances as sph's DFSPH there, the front
/// read at the tabulated times by sph's rule.
fn measure_salva(
    peer: &Path,
    scene: &LoadedScene,
    job: Job,
    data: &[(f64, f64)],
    threads: usize,
) -> Result<Point> {
    let mut setup = scene.build(&overrides(job.spacing, Some(Method::Dfsph)))?;
    setup.config.time_step = job.dt;
    let times = Column::of(&setup).times(data);
    let last = times.last().copied().unwrap_or(0.0);
    let steps = ((last / f64::from(job.dt)) - 1e-9).ceil().max(1.0) as usize;
    let mut args = crate::bench_peers::salva_args(&setup, job.dt, steps, threads)
        .context("the Martin & Moyce scene: the peer needs a tank")?;
    let front_times: Vec<String> = times.iter().map(f64::to_string).collect();
    args.extend(["--front-times".to_owned(), front_times.join(",")]);
    let mut command = std::process::Command::new(peer);
    command.args(&args);
    let (json, other_cores) = crate::bench_peers::run_child(command, "the salva3d peer")?;
    let number = |k: &str| json[k].as_f64();
    let list = |k: &str| -> Vec<f64> {
        let values = json[k].as_array().into_iter().flatten();
        values.map(|x| x.as_f64().unwrap_or(f64::NAN)).collect()
    };
    let fronts = list("fronts");
    let front_error = (fronts.len() == data.len() && fronts.iter().all(|f| f.is_finite()))
        .then(|| Column::of(&setup).front_rms(&fronts, data));
    let initial = number("initial_energy_j").unwrap_or(f64::NAN);
    let gain = list("energies_j")
        .into_iter()
        .chain(number("final_energy_j"))
        .map(|e| crate::harness::energy_gain(initial, e))
        .fold(0.0, f64::max);
    let outside = number("outside").unwrap_or(0.0);
    Ok(Point {
        job,
        particles: setup.positions.len(),
        steps: steps as u64,
        simulated_s: steps as f64 * f64::from(job.dt),
        wall_s: number("wall_s").unwrap_or(f64::NAN),
        density_error: f64::NAN, // salva does not report it
        front_error,
        mean_iterations: f64::NAN,
        blow_up: (outside > 0.0).then(|| format!("{outside} particles left the tank")),
        energy_gain: gain,
        other_cores,
        solver: Solver::Salva,
    })
}

/// The quoted SPlisHSPlasH points (see [`SPLISHSPLASH_MARTIN_MOYCE`]).
fn quoted_points() -> Vec<Point> {
    SPLISHSPLASH_MARTIN_MOYCE
        .iter()
        .map(|&(method, particles, wall_s, front)| Point {
            job: Job {
                case: Case::DamBreak,
                method,
                spacing: f32::NAN,
                dt: f32::NAN,
            },
            particles,
            steps: 0,
            simulated_s: SPLISHSPLASH_SIMULATED_S,
            wall_s,
            density_error: f64::NAN,
            front_error: Some(front),
            mean_iterations: f64::NAN,
            blow_up: None,
            energy_gain: 0.0,
            other_cores: None,
            solver: Solver::SplishSplashQuoted,
        })
        .collect()
}

/// Indices of the points on the Pareto front of (cost, error), both minimised: no other point
/// is at most as costly and at most as wrong, and better in one. Sorted by cost.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in order {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

/// The measures a panel plots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    Front,
    DamDensity,
    TankDensity,
}

impl Measure {
    /// The panels, in chart order.
    const ALL: [Measure; 3] = [Measure::Front, Measure::DamDensity, Measure::TankDensity];
    /// Key for the CSV and JSON.
    fn key(self) -> &'static str {
        match self {
            Measure::Front => "martin_moyce_front_error",
            Measure::DamDensity => "martin_moyce_density_error",
            Measure::TankDensity => "tank_density_error",
        }
    }
    /// Panel title.
    pub fn title(self) -> &'static str {
        match self {
            Measure::Front => "Dam break: surge front vs Martin & Moyce (relative RMS)",
            Measure::DamDensity => "Dam break: mean compression",
            Measure::TankDensity => "Resting tank: mean compression",
        }
    }
    /// The point's value, in percent, if it belongs to this panel (blown-up runs do not).
    pub fn value(self, p: &Point) -> Option<f64> {
        if p.blow_up.is_some() {
            return None;
        }
        if p.solver != Solver::Sph && self != Measure::Front {
            return None; // the peers report no density error
        }
        match (self, p.job.case) {
            (Measure::Front, Case::DamBreak) => p.front_error.map(|e| e * 100.0),
            (Measure::DamDensity, Case::DamBreak) | (Measure::TankDensity, Case::Tank) => {
                Some(p.density_error * 100.0)
            }
            _ => None,
        }
    }
}

/// Indices (into `points`) of the Pareto front of a measure, cheapest first, among the valid
/// points (see [`Point::valid`]).
pub fn front_of(measure: Measure, points: &[Point]) -> Vec<usize> {
    let (idx, xy): (Vec<usize>, Vec<(f64, f64)>) = (points.iter().enumerate())
        .filter(|(_, p)| p.on_chart_front())
        .filter_map(|(i, p)| Some((i, (p.cost(), measure.value(p)?))))
        .unzip();
    pareto_front(&xy).into_iter().map(|f| idx[f]).collect()
}

/// Runs `cargo xtask accuracy`.
pub fn run(args: Args) -> Result<()> {
    let mut session = Session::start(args.out.as_deref(), "target/accuracy", args.wait_quiet)?;
    let threads = session.threads(args.threads);
    let pool = crate::harness::thread_pool(threads)?;
    let methods = dedup(&args.methods.iter().map(|a| a.method()).collect::<Vec<_>>());
    let jobs = plan(args.quick, &methods);
    let data = martin_moyce_data(&session.root)?;
    let load = |case: Case| crate::harness::load_scene(&session.root, case.file());
    let (dam, tank) = (load(Case::DamBreak)?, load(Case::Tank)?);
    let log = |line: String| eprintln!("{line}");
    eprintln!(
        "accuracy: {} points, one at a time on {threads} threads",
        jobs.len()
    );
    let mut points = Vec::new();
    for (k, &job) in jobs.iter().enumerate() {
        session.wait_quiet(&log);
        let scene = [&dam, &tank][job.case as usize];
        let (point, other_cores) = busy_during(|| pool.install(|| measure(scene, job, &data)));
        let mut point = point?;
        point.other_cores = other_cores;
        eprintln!("[{:>2}/{}] {}", k + 1, jobs.len(), point.progress_line());
        points.push(point);
    }
    if args.peers {
        let (peer, build_s) = crate::bench_peers::build_peer(&session.root)?;
        eprintln!("accuracy: the salva3d peer is built ({build_s:.1} s)");
        let salva_jobs: Vec<Job> = jobs
            .iter()
            .filter(|j| j.case == Case::DamBreak && j.method == Method::Dfsph)
            .filter(|j| args.quick || j.dt * 0.02 / j.spacing >= 0.99e-3)
            .copied()
            .collect();
        for (k, &job) in salva_jobs.iter().enumerate() {
            session.wait_quiet(&log);
            let point = measure_salva(&peer, &dam, job, &data, threads)?;
            let n = salva_jobs.len();
            eprintln!("[salva {}/{n}] {}", k + 1, point.progress_line());
            points.push(point);
        }
    }
    points.extend(quoted_points());
    let wall = session.wall_s();
    let disturbed = points
        .iter()
        .filter(|p| p.other_cores.unwrap_or(0.0) > BUSY_CORES)
        .count();
    let noisy = disturbed * 5 > points.len();

    session.write("points.csv", &points_csv(&points, &Measure::ALL))?;
    let mut caption = session.caption();
    if noisy {
        caption.push_str(&format!(
            "; NOISY: other processes kept > {BUSY_CORES} cores busy during {disturbed} of {} points",
            points.len()
        ));
    }
    let panels = Measure::ALL.map(|measure| ScatterPanel {
        measure,
        points: &points,
    });
    session.draw(
        "pareto",
        &Panels {
            title: "Accuracy against cost: every method over resolutions and time steps",
            caption: &caption,
            panels: &panels,
        },
    )?;
    let summary = summary_json(&points, &session, wall, disturbed);
    session.write_json("summary.json", &summary)?;

    print!("{}", fronts_text(&points));
    if noisy {
        println!(
            "\nNOTE: timings are from a noisy shared machine: other processes kept more than {BUSY_CORES} cores busy during {disturbed} of {} points (column other_cores_busy); rerun with --wait-quiet",
            points.len()
        );
    }
    println!(
        "\naccuracy took {wall:.1} s ({:.1} s of it waiting for a quiet machine); wrote {}",
        session.waited_s(),
        session.written()
    );
    Ok(())
}

/// Every point as CSV, with whether it is on each panel's Pareto front.
fn points_csv(points: &[Point], measures: &[Measure]) -> String {
    let mut table = Table::<(usize, &Point)>::new()
        .col("scene", |(_, p)| p.job.case.key().to_owned())
        .col("method", |(_, p)| p.job.method.name().to_owned())
        .col("spacing", |(_, p)| p.job.spacing.to_string())
        .col("particles", |(_, p)| p.particles.to_string())
        .col("dt_ms", |(_, p)| fixed(p.job.dt as f64 * 1e3, 5))
        .col("steps", |(_, p)| p.steps.to_string())
        .col("simulated_s", |(_, p)| fixed(p.simulated_s, 4))
        .col("wall_s", |(_, p)| fixed(p.wall_s, 4))
        .col("wall_s_per_simulated_s", |(_, p)| fixed(p.cost(), 4))
        .col("density_error_mean", |(_, p)| fixed(p.density_error, 6))
        .col("front_error_rms", |(_, p)| opt_fixed(p.front_error, 5))
        .col("mean_iterations", |(_, p)| fixed(p.mean_iterations, 2))
        .col("energy_gain", |(_, p)| fixed(p.energy_gain, 5))
        .col("valid", |(_, p)| p.valid().to_string())
        .col("other_cores_busy", |(_, p)| opt_fixed(p.other_cores, 2))
        .col("blow_up", |(_, p)| {
            csv_field(p.blow_up.as_deref().unwrap_or(""))
        })
        .col("solver", |(_, p)| csv_field(p.solver.name()));
    for &m in measures {
        let front = front_of(m, points);
        let on_front = move |(i, _): &(usize, &Point)| front.contains(i).to_string();
        table = table.col(format!("pareto_{}", m.key()), on_front);
    }
    let rows: Vec<(usize, &Point)> = points.iter().enumerate().collect();
    table.csv(&rows)
}

fn summary_json(
    points: &[Point],
    session: &Session,
    wall: f64,
    disturbed: usize,
) -> serde_json::Value {
    use serde_json::{Map, Value, json};
    let round = |v: f64| round(v, 5);
    let mut fronts = Map::new();
    for m in Measure::ALL {
        let front: Vec<Value> = front_of(m, points)
            .into_iter()
            .map(|i| {
                let p = &points[i];
                json!({
                    "method": p.job.method.name(),
                    "particles": p.particles,
                    "dt_ms": round(p.job.dt as f64 * 1e3),
                    "wall_s_per_simulated_s": round(p.cost()),
                    "error_percent": m.value(p).map(round),
                })
            })
            .collect();
        fronts.insert(m.key().to_owned(), Value::Array(front));
    }
    session.summary(json!({
        "load_average_1min": session.load_json(),
        "wall_seconds": round(wall),
        "seconds_waited_for_a_quiet_machine": round(session.waited_s()),
        "points": points.len(),
        "points_disturbed_by_other_processes": disturbed,
        "blow_ups": points.iter().filter(|p| p.blow_up.is_some()).count(),
        "gained_energy": points
            .iter()
            .filter(|p| p.blow_up.is_none() && !p.valid())
            .count(),
        "energy_gain_limit": ENERGY_GAIN_LIMIT,
        "pareto_fronts": Value::Object(fronts),
    }))
}

/// The Pareto front of each panel as text.
fn fronts_text(points: &[Point]) -> String {
    let mut s = Table::<Point>::new()
        .aligned("scene", -12, |p| p.job.case.key().to_owned())
        .aligned("method", -6, |p| p.job.method.name().to_owned())
        .aligned("particles", 9, |p| p.particles.to_string())
        .aligned("dt (ms)", 9, |p| fixed(p.job.dt as f64 * 1e3, 4))
        .aligned("steps", 9, |p| p.steps.to_string())
        .aligned("wall/sim s", 11, |p| fixed(p.cost(), 3))
        .aligned("density%", 9, |p| fixed(p.density_error * 100.0, 4))
        .aligned("front%", 9, |p| {
            opt_fixed(p.front_error.map(|e| e * 100.0), 2)
        })
        .aligned("energy%", 8, |p| fixed(p.energy_gain * 100.0, 2))
        .aligned("busy", 6, |p| opt_fixed(p.other_cores, 2))
        .aligned(" note", 0, |p| match (&p.blow_up, p.valid(), p.solver) {
            (Some(b), _, _) => format!(" blew up: {b}"),
            (None, false, _) => " gained energy: not on the front".to_owned(),
            (None, true, Solver::Sph) => String::new(),
            (None, true, peer) => format!(" {}", peer.name()),
        })
        .text(points);
    for m in Measure::ALL {
        let _ = writeln!(
            s,
            "\nPareto front, {} (cheapest first; runs that gained energy excluded):",
            m.title()
        );
        for i in front_of(m, points) {
            let p = &points[i];
            let _ = writeln!(
                s,
                "  {:<6} {:>5} particles dt {:>7.4} ms: {:>8.3} wall s/sim s, {:.3} %{}",
                p.job.method.name(),
                p.particles,
                p.job.dt as f64 * 1e3,
                p.cost(),
                m.value(p).unwrap_or(f64::NAN),
                match p.solver {
                    Solver::Sph => String::new(),
                    peer => format!(" ({})", peer.name()),
                }
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let pts = [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0), (0.5, 9.0)];
        assert_eq!(pareto_front(&pts), vec![4, 0, 1, 3]);
        assert_eq!(pareto_front(&[(1.0, f64::NAN), (2.0, 1.0)]), vec![1]);
    }

    #[test]
    fn time_steps_scale_with_the_spacing() {
        let jobs = plan(false, &[Method::Wcsph]);
        let coarse = jobs
            .iter()
            .find(|j| j.case == Case::DamBreak && j.spacing == 0.02)
            .unwrap();
        let fine = jobs
            .iter()
            .find(|j| j.case == Case::DamBreak && j.spacing == 0.01)
            .unwrap();
        assert!((fine.dt / coarse.dt - 0.5).abs() < 1e-6);
        assert!(plan(true, &Method::ALL).len() <= 8);
    }

    #[test]
    fn the_experiment_is_read() {
        let data = martin_moyce_data(&crate::harness::workspace_root()).unwrap();
        assert_eq!(data.len(), 15);
        assert_eq!(data[0], (0.41, 1.11));
    }
}
