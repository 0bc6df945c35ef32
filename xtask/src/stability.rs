//! `cargo xtask stability`: where each method stays stable, where it turns inaccurate, gains
//! energy or blows up, on the seed paper's case 1 (a 1000-particle block falling 2.5 units in a
//! box).
//!
//! One map per method and integrator, over the time step (columns) and a second parameter
//! (rows): the linear equation of state's stiffness k for WCSPH (with forward Euler, the paper's,
//! and with symplectic Euler), the resolution for PCISPH and DFSPH, and the constraint iterations
//! per step for PBF; every map also has rows at the paper's h = 3.9 spacings and at h = 2
//! spacings. Every cell is one run of [`DURATION_S`] simulated seconds from the scene's initial
//! state, classified as
//! - **blown up**: the solver's own detector fired (`Err(BlowUp)`: a non-finite value, a speed
//!   over the scene's limit, a particle outside the box), with the step and the cause;
//! - **gains energy**: kinetic + potential energy rose more than [`ENERGY_GAIN_LIMIT`] above its
//!   initial value (nothing in the scene adds energy) and the detector did not fire;
//! - **inaccurate**: it ran to the end, but the mean compression averaged over the run exceeds
//!   [`INACCURATE_FACTOR`] × the solver tolerance (10 × 0.1 % = 1 %);
//! - **stable** otherwise.
//!
//! Then every row's edges are located by bisection (in log Δt): the upper one between the last
//! column that held and the first that failed (blew up or gained energy), and, where the
//! smallest steps fail and larger ones hold (PBF), a lower one. Each is compared with the
//! textbook bound: the acoustic CFL condition Δt ≤ 0.4 h/c (c = √k) for WCSPH, the advective one
//! Δt ≤ 0.4 h/v (v = the block's free-fall speed at the floor) for the others.
//!
//! Cells are independent: they run in parallel on a rayon pool (timings are not the point here,
//! and results are bit-identical on any number of threads). Writes `cells.csv`, `edges.csv`,
//! `summary.json` and one heat map per method (`<method>.svg`, `<method>.png`) to the output
//! folder, and prints the maps as text.

use crate::chart::Panels;
use crate::harness::{
    Session, Table, Tally, csv_field, dedup, fixed, opt, positive, progress_bar, round,
};
use crate::heat_map::Panel;
use anyhow::Result;
use rayon::prelude::*;
use sph_scenes::{LoadedScene, Overrides};
use sph_solver::{EquationOfState, Integrator, Method, Simulation};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The scene every map runs: the paper's case 1.
pub const SCENE: &str = "scenes/paper/case1_block.ron";
/// Simulated seconds per cell: the block falls for 0.7 s, hits the floor and splashes; by 2 s
/// it is settling (and forward Euler, which gains energy, has not yet run away: at the paper's
/// 8 ms it blows up at 2.82 s).
pub const DURATION_S: f64 = 2.0;
/// A run whose mean compression exceeds this many solver tolerances is "inaccurate".
pub const INACCURATE_FACTOR: f32 = 10.0;
/// A run whose kinetic + potential energy rises above its initial value by more than this
/// fraction has gained energy no process in the scene provides (gravity is conservative, the
/// walls keep 30 % of the normal speed, viscosity dissipates). Forward Euler's smooth drift over
/// 2 s is about 0.1 % per ms of Δt on case 1 (0.8 % at 8 ms); the runaway it turns into jumps
/// past 15 % within one step of the ladder.
pub const ENERGY_GAIN_LIMIT: f64 = 0.05;
/// Courant number of the textbook bounds `Δt ≤ C h / speed`.
pub const COURANT: f64 = 0.4;
/// The paper's case 1 block has 10 particles per edge.
const BASE_EDGE: u32 = 10;

/// Flags of `cargo xtask stability`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// A small map for CI smoke tests (a few cells per method, 1 simulated second, no
    /// bisection; well under 30 s on 2 cores).
    #[arg(long)]
    pub quick: bool,
    /// Methods to map, comma separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "wcsph,pcisph,dfsph,pbf"
    )]
    pub methods: Vec<MethodArg>,
    /// Simulated seconds per cell [default: 2, or 1 with --quick].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Bisection steps per row to locate the edge (each halves the interval in log Δt)
    /// [default: 5, or 0 with --quick].
    #[arg(long, value_name = "N")]
    pub refine: Option<u32>,
    /// Threads of the pool the cells share [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Output folder [default: target/stability under the workspace root].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// A method as named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Weakly compressible SPH (both integrators).
    Wcsph,
    /// Predictive-corrective incompressible SPH.
    Pcisph,
    /// Divergence-free SPH.
    Dfsph,
    /// Position based fluids.
    Pbf,
}

impl MethodArg {
    /// The solver's method (the variants follow `Method::ALL`).
    pub fn method(self) -> Method {
        Method::ALL[self as usize]
    }
}

/// The second axis of a map: what a row changes from the paper's case 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// Linear EOS stiffness k (p = k (ρ − ρ0), c = √k); `None`: the scene's 2000.
    pub stiffness: Option<f32>,
    /// Particles per edge of the block (the scene has 10): the spacing scales by 10/n, and h
    /// with it.
    pub edge: u32,
    /// Support radius in particle spacings; `None`: the scene's (h = 1 = 3.9 spacings, the
    /// paper's), with the paper's particle mass. Otherwise the mass that puts the lattice at
    /// rest density with the method's kernel (`sph_solver::rest_mass`).
    pub h_over_spacing: Option<f32>,
    /// PBF constraint iterations per step; `None`: the default 4.
    pub pbf_iterations: Option<u32>,
}

impl Row {
    /// A row of the paper's case 1 as it is (1000 particles, h = 3.9 spacings).
    pub const PAPER: Row = Row {
        stiffness: None,
        edge: BASE_EDGE,
        h_over_spacing: None,
        pbf_iterations: None,
    };

    /// Row label for tables and charts.
    pub fn label(&self, method: Method) -> String {
        let h = match self.h_over_spacing {
            None => "h = 3.9 s (paper)".to_owned(),
            Some(r) => format!("h = {r} s"),
        };
        let n = self.edge.pow(3);
        match method {
            Method::Wcsph => format!("k = {}, {h}", self.stiffness.unwrap_or(2000.0)),
            Method::Pbf => format!("{} it, {h}", self.pbf_iterations.unwrap_or(4)),
            _ => format!("{n} p, {h}"),
        }
    }
}

/// One map: a method (and integrator) over time steps × one other parameter.
#[derive(Clone, Debug)]
pub struct MapSpec {
    /// Key for files and CSV (`wcsph_forward_euler`, `pcisph`, ...).
    pub key: String,
    /// Which chart it belongs to (one per method).
    pub chart: &'static str,
    pub method: Method,
    /// The integrator (WCSPH; the other methods integrate their own way).
    pub integrator: Integrator,
    /// Time steps (s), increasing.
    pub dts: Vec<f32>,
    /// Rows, top to bottom.
    pub rows: Vec<Row>,
}

impl MapSpec {
    /// Title of the map's panel.
    pub fn title(&self) -> String {
        match self.method {
            Method::Wcsph => format!(
                "WCSPH, {} (time step x stiffness k)",
                self.integrator.name().replace('_', " ")
            ),
            Method::Pcisph => "PCISPH (time step x resolution)".to_owned(),
            Method::Dfsph => "DFSPH (time step x resolution)".to_owned(),
            Method::Pbf => "PBF (time step x constraint iterations)".to_owned(),
        }
    }
}

/// Milliseconds to seconds.
fn ms(values: &[f32]) -> Vec<f32> {
    values.iter().map(|v| v * 1e-3).collect()
}

/// The maps of a run.
///
/// Every map has rows at the paper's h = 3.9 spacings and rows at h = 2 spacings (the iterative
/// solvers' design point, SPlisHSPlasH's ratio, and the other bundled scenes'), so that the
/// methods can be compared on the same scene.
pub fn plan(quick: bool, methods: &[MethodArg]) -> Vec<MapSpec> {
    let wcsph_dts = if quick {
        ms(&[8.0, 16.0])
    } else {
        ms(&[
            1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0, 16.0, 24.0, 32.0, 48.0, 64.0,
        ])
    };
    let iterative_dts = if quick {
        ms(&[8.0, 32.0])
    } else {
        ms(&[1.0, 2.0, 4.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0, 64.0])
    };
    let h2 = |edge: u32| Row {
        edge,
        h_over_spacing: Some(2.0),
        ..Row::PAPER
    };
    let wcsph_rows: Vec<Row> = if quick {
        vec![Row::PAPER]
    } else {
        let mut rows: Vec<Row> = [16000.0, 8000.0, 4000.0, 2000.0, 1000.0, 500.0, 250.0]
            .into_iter()
            .map(|k| Row {
                stiffness: Some(k),
                ..Row::PAPER
            })
            .collect();
        rows.push(h2(BASE_EDGE));
        rows
    };
    let resolution_rows: Vec<Row> = if quick {
        vec![h2(BASE_EDGE)]
    } else {
        vec![Row::PAPER, h2(16), h2(13), h2(10), h2(8)]
    };
    let iteration_rows: Vec<Row> = if quick {
        vec![h2(BASE_EDGE)]
    } else {
        let mut rows = vec![Row::PAPER];
        rows.extend([16, 8, 4, 2, 1].map(|i| Row {
            pbf_iterations: Some(i),
            ..h2(BASE_EDGE)
        }));
        rows
    };
    let mut maps = Vec::new();
    for m in dedup(methods) {
        match m {
            MethodArg::Wcsph => {
                for integrator in [Integrator::ForwardEuler, Integrator::SymplecticEuler] {
                    maps.push(MapSpec {
                        key: format!("wcsph_{}", integrator.name()),
                        chart: "wcsph",
                        method: Method::Wcsph,
                        integrator,
                        dts: wcsph_dts.clone(),
                        rows: wcsph_rows.clone(),
                    });
                }
            }
            MethodArg::Pcisph | MethodArg::Dfsph | MethodArg::Pbf => maps.push(MapSpec {
                key: m.method().name().to_owned(),
                chart: m.method().name(),
                method: m.method(),
                integrator: Integrator::SymplecticEuler,
                dts: iterative_dts.clone(),
                rows: if m == MethodArg::Pbf {
                    iteration_rows.clone()
                } else {
                    resolution_rows.clone()
                },
            }),
        }
    }
    maps
}

/// How a cell ended.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Outcome {
    /// Ran to the end with the density error under the threshold.
    #[default]
    Stable,
    /// Ran to the end with the density error over the threshold.
    Inaccurate,
    /// Kinetic + potential energy rose more than [`ENERGY_GAIN_LIMIT`] above its initial value
    /// (nothing in the scene can add energy: the integrator did), and the solver's own detector
    /// did not fire; the run was stopped there.
    GainsEnergy {
        /// The step it was seen on.
        step: u64,
        /// Simulated time at the end of that step (s).
        time: f64,
    },
    /// The solver reported a blow-up.
    BlownUp {
        /// The step it was detected on.
        step: u64,
        /// Simulated time at the end of that step (s).
        time: f64,
        /// `non_finite`, `speed_limit` or `escaped`.
        kind: &'static str,
        /// The solver's message.
        cause: String,
    },
}

impl Outcome {
    /// Its class: the index of its name, letter and heat-map colour (the variants' order).
    pub(crate) fn class(&self) -> usize {
        match self {
            Outcome::Stable => 0,
            Outcome::Inaccurate => 1,
            Outcome::GainsEnergy { .. } => 2,
            Outcome::BlownUp { .. } => 3,
        }
    }
    /// Short name for the CSV.
    pub fn name(&self) -> &'static str {
        ["stable", "inaccurate", "gains_energy", "blown_up"][self.class()]
    }
    /// Whether the run failed: blew up or gained energy (the edge is between these and the
    /// rest).
    pub fn failed(&self) -> bool {
        matches!(self, Outcome::BlownUp { .. } | Outcome::GainsEnergy { .. })
    }
    /// One letter for the text maps.
    fn letter(&self) -> &'static str {
        ["S", "i", "E", "X"][self.class()]
    }
}

/// One run of the map.
#[derive(Clone, Debug, Default)]
pub struct Cell {
    pub map: usize,
    pub row: usize,
    /// Time step (s).
    pub dt: f32,
    /// Whether it is a bisection run (not a column of the map).
    pub refinement: bool,
    pub particles: usize,
    pub spacing: f32,
    /// Kernel support radius h.
    pub support: f32,
    /// Sound speed of the EOS, √k.
    pub sound_speed: f32,
    /// The speed over which the solver reports a blow-up.
    pub speed_limit: f32,
    /// PBF iterations setting.
    pub pbf_iterations: u32,
    pub outcome: Outcome,
    /// When the energy first rose past [`ENERGY_GAIN_LIMIT`] (s), if it did (the run went on
    /// to see whether the solver's detector fires).
    pub energy_gain_time: Option<f64>,
    /// What the steps that returned `Ok` add up to.
    pub tally: Tally,
    /// Wall seconds the run took (on a shared pool: only a rough cost).
    pub wall_s: f64,
}

/// The located edge of one row.
#[derive(Clone, Debug)]
pub struct Edge {
    pub map: usize,
    pub row: usize,
    /// What the upper bracket is.
    pub kind: EdgeKind,
    /// Largest Δt known to hold (s) below the first failure above the smallest step that held.
    pub held: Option<f32>,
    /// Smallest Δt known to fail above `held` (s).
    pub blew: Option<f32>,
    /// When the smallest steps fail and larger ones hold (PBF's position corrections turn into
    /// velocities divided by Δt): the lower edge, (largest Δt known to fail, smallest known to
    /// hold) (s).
    pub lower: Option<(f32, f32)>,
    /// A larger column of the map held although a smaller one failed above the lower edge.
    pub non_monotone: bool,
    /// The textbook bound for this row (s).
    pub bound: f64,
    /// What the bound is.
    pub bound_name: &'static str,
}

/// Where in the ladder the edge lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeKind {
    /// Bracketed between two steps.
    Bracketed,
    /// Every column held: the edge is above the ladder.
    AboveLadder,
    /// No column held.
    BelowLadder,
}

impl Edge {
    /// The brackets to refine and to draw, as (is the lower edge, held, failed): the upper
    /// edge where it is bracketed, then the lower edge if there is one.
    pub(crate) fn brackets(&self) -> impl Iterator<Item = (bool, f32, f32)> + use<> {
        let upper = match (self.kind, self.held, self.blew) {
            (EdgeKind::Bracketed, Some(h), Some(b)) => Some((false, h, b)),
            _ => None,
        };
        let lower = self.lower.map(|(failed, held)| (true, held, failed));
        upper.into_iter().chain(lower)
    }

    /// The geometric middle of the bracket.
    pub fn middle(&self) -> Option<f64> {
        match (self.held, self.blew) {
            (Some(a), Some(b)) => Some((a as f64 * b as f64).sqrt()),
            _ => None,
        }
    }
}

/// The scene with the values every cell starts from.
struct Base {
    scene: LoadedScene,
    spacing: f32,
    /// Free-fall speed of the block's bottom at the floor.
    fall_speed: f64,
}

impl Base {
    /// Loads the scene and derives the landing speed from its initial state.
    fn load(root: &Path) -> Result<Self> {
        let scene = crate::harness::load_scene(root, SCENE)?;
        let spacing = scene.spacing(&Overrides::default());
        let setup = scene.build(&Overrides::default())?;
        let floor = setup.config.container.as_ref().map_or(0.0, |c| c.min.y);
        let bottom = setup
            .positions
            .iter()
            .map(|p| p.y)
            .fold(f32::INFINITY, f32::min);
        let fall_speed = (2.0 * setup.config.gravity.length() as f64 * (bottom - floor) as f64)
            .max(0.0)
            .sqrt();
        Ok(Self {
            scene,
            spacing,
            fall_speed,
        })
    }

    /// Spacing and support radius of a row.
    fn geometry(&self, row: &Row) -> (f32, f32) {
        let scale = BASE_EDGE as f32 / row.edge as f32;
        let spacing = self.spacing * scale;
        let support = match row.h_over_spacing {
            Some(r) => r * spacing,
            None => self.scene.scene.kernel.support * scale,
        };
        (spacing, support)
    }

    /// The textbook bound of a row: the acoustic CFL condition for WCSPH, the advective one
    /// (with the block's free-fall speed at the floor) for the others.
    fn bound(&self, spec: &MapSpec, row: &Row) -> (f64, &'static str) {
        let (_, h) = self.geometry(row);
        match spec.method {
            Method::Wcsph => {
                let c = (row.stiffness.unwrap_or(2000.0) as f64).sqrt();
                (COURANT * h as f64 / c, "acoustic CFL 0.4 h/c (WCSPH)")
            }
            _ => (
                COURANT * h as f64 / self.fall_speed,
                "advective CFL 0.4 h/v_fall (others)",
            ),
        }
    }
}

/// Runs one cell.
fn run_cell(
    base: &Base,
    spec: &MapSpec,
    (map, row): (usize, usize),
    dt: f32,
    duration: f64,
    refinement: bool,
) -> Result<Cell> {
    let started = Instant::now();
    let params = spec.rows[row];
    let (spacing, support) = base.geometry(&params);
    let mut setup = base.scene.build(&Overrides {
        spacing: (params.edge != BASE_EDGE).then_some(spacing),
        method: Some(spec.method),
    })?;
    let config = &mut setup.config;
    config.time_step = dt;
    config.integrator = spec.integrator;
    // The map classifies energy gains itself (ENERGY_GAIN_LIMIT), so the solver's own
    // energy-growth stop is off: a cell that gains energy is "gains energy", not "blown up".
    config.energy_growth_limit = None;
    if params.h_over_spacing.is_some() {
        config.support_radius = support;
        config.particle_mass =
            sph_solver::rest_mass(config.kernel, config.rest_density, setup.spacing, support);
    }
    if let Some(k) = params.stiffness {
        config.eos = EquationOfState::Linear { stiffness: k };
    }
    if let Some(i) = params.pbf_iterations {
        config.solver.pbf_iterations = i;
    }
    let config = setup.config.clone();
    let (particles, spacing) = (setup.positions.len(), setup.spacing);
    let mut sim = Simulation::new(setup.config, setup.positions, setup.velocities)?;
    let mut tally = Tally::new(&sim);
    let steps = (duration / dt as f64).round().max(1.0) as u64;
    let mut gained: Option<(u64, f64)> = None;
    let mut blow_up = None;
    for _ in 0..steps {
        match sim.step() {
            Ok(s) => {
                tally.add(&s);
                if tally.energy_gain > ENERGY_GAIN_LIMIT && gained.is_none() {
                    gained = Some((s.step, s.time));
                }
            }
            Err(e) => {
                let kind = match e.cause {
                    sph_solver::BlowUpCause::NonFinite { .. } => "non_finite",
                    sph_solver::BlowUpCause::SpeedLimit { .. } => "speed_limit",
                    sph_solver::BlowUpCause::Escaped { .. } => "escaped",
                    sph_solver::BlowUpCause::EnergyGrowth { .. } => "energy_growth",
                };
                blow_up = Some(Outcome::BlownUp {
                    step: e.step,
                    time: e.time,
                    kind,
                    cause: e.cause.to_string(),
                });
                break;
            }
        }
    }
    let density_error_mean = tally.mean_density_error();
    let outcome = match (blow_up, gained) {
        (Some(b), _) => b,
        (None, Some((step, time))) => Outcome::GainsEnergy { step, time },
        (None, None)
            if density_error_mean > (INACCURATE_FACTOR * config.solver.tolerance) as f64 =>
        {
            Outcome::Inaccurate
        }
        (None, None) => Outcome::Stable,
    };
    Ok(Cell {
        map,
        row,
        dt,
        refinement,
        particles,
        spacing,
        support: config.support_radius,
        sound_speed: config.eos.sound_speed(config.rest_density),
        speed_limit: sim.speed_limit(),
        pbf_iterations: config.solver.pbf_iterations,
        outcome,
        energy_gain_time: gained.map(|(_, t)| t),
        tally,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The brackets of a row from its map cells (before bisection): the upper edge (kind, held,
/// failed), the lower edge (failed, held) if the smallest steps fail, and whether a step above
/// the upper edge held again.
#[allow(clippy::type_complexity)]
fn bracket(cells: &[&Cell]) -> (EdgeKind, Option<f32>, Option<f32>, Option<(f32, f32)>, bool) {
    let mut sorted: Vec<&&Cell> = cells.iter().collect();
    sorted.sort_by(|a, b| a.dt.total_cmp(&b.dt));
    let (first, last) = (sorted.first().map(|c| c.dt), sorted.last().map(|c| c.dt));
    let Some(first_held) = sorted.iter().position(|c| !c.outcome.failed()) else {
        return (EdgeKind::BelowLadder, None, first, None, false);
    };
    let lower = (first_held > 0).then(|| (sorted[first_held - 1].dt, sorted[first_held].dt));
    match sorted[first_held..]
        .iter()
        .position(|c| c.outcome.failed())
        .map(|k| k + first_held)
    {
        None => (EdgeKind::AboveLadder, last, None, lower, false),
        Some(i) => (
            EdgeKind::Bracketed,
            Some(sorted[i - 1].dt),
            Some(sorted[i].dt),
            lower,
            sorted[i..].iter().any(|c| !c.outcome.failed()),
        ),
    }
}

/// Runs `cargo xtask stability`.
pub fn run(args: Args) -> Result<()> {
    let session = Session::start(args.out.as_deref(), "target/stability", 0.0)?;
    let duration = args
        .duration
        .unwrap_or(if args.quick { 1.0 } else { DURATION_S });
    let duration = positive("--duration", duration)?;
    let refine = args.refine.unwrap_or(if args.quick { 0 } else { 5 });
    let threads = session.threads(args.threads);
    let pool = crate::harness::thread_pool(threads)?;
    let base = Base::load(&session.root)?;
    let maps = plan(args.quick, &args.methods);

    let mut jobs: Vec<(usize, usize, f32)> = maps
        .iter()
        .enumerate()
        .flat_map(|(m, spec)| {
            (0..spec.rows.len()).flat_map(move |r| spec.dts.iter().map(move |&dt| (m, r, dt)))
        })
        .collect();
    // The most expensive cells first, so that the pool does not end waiting on one of them.
    let cost = |&(m, r, dt): &(usize, usize, f32)| {
        let row = &maps[m].rows[r];
        let n = row.edge.pow(3) as f64;
        let h = row.h_over_spacing.unwrap_or(3.9) as f64;
        n * h.powi(3) * duration / dt as f64
    };
    jobs.sort_by(|a, b| cost(b).total_cmp(&cost(a)));
    let progress = progress_bar(jobs.len(), "{elapsed_precise} [{bar:40}] {pos}/{len} runs");
    eprintln!(
        "stability: {} maps, {} cells of {duration} s on {SCENE}, {threads} threads",
        maps.len(),
        jobs.len()
    );
    let mut cells = pool.install(|| {
        jobs.par_iter()
            .with_max_len(1)
            .map(|&(m, r, dt)| {
                let cell = run_cell(&base, &maps[m], (m, r), dt, duration, false)?;
                progress.inc(1);
                Ok(cell)
            })
            .collect::<Result<Vec<_>>>()
    })?;

    // Edges: bracket each row from its columns, then bisect the brackets (rows in parallel).
    let mut edges: Vec<Edge> = Vec::new();
    for (m, spec) in maps.iter().enumerate() {
        for (r, row) in spec.rows.iter().enumerate() {
            let row_cells: Vec<&Cell> = cells
                .iter()
                .filter(|c| c.map == m && c.row == r && !c.refinement)
                .collect();
            let (kind, held, blew, lower, non_monotone) = bracket(&row_cells);
            let (bound, bound_name) = base.bound(spec, row);
            edges.push(Edge {
                map: m,
                row: r,
                kind,
                held,
                blew,
                lower,
                non_monotone,
                bound,
                bound_name,
            });
        }
    }
    if refine > 0 {
        // (edge, is the lower edge, held, failed)
        let brackets: Vec<(usize, bool, f32, f32)> = edges
            .iter()
            .enumerate()
            .flat_map(|(i, e)| e.brackets().map(move |(lower, h, f)| (i, lower, h, f)))
            .collect();
        progress.inc_length((brackets.len() * refine as usize) as u64);
        let refined: Vec<(usize, bool, Vec<Cell>, f32, f32)> = pool.install(|| {
            brackets
                .par_iter()
                .with_max_len(1)
                .map(|&(i, is_lower, mut held, mut failed)| {
                    // Bisects the bracket (either step may be the larger) in log Δt.
                    let e = &edges[i];
                    let mut runs = Vec::new();
                    for _ in 0..refine {
                        let mid = (held * failed).sqrt();
                        let cell =
                            run_cell(&base, &maps[e.map], (e.map, e.row), mid, duration, true)?;
                        if cell.outcome.failed() {
                            failed = mid;
                        } else {
                            held = mid;
                        }
                        runs.push(cell);
                        progress.inc(1);
                    }
                    Ok((i, is_lower, runs, held, failed))
                })
                .collect::<Result<Vec<_>>>()
        })?;
        for (i, is_lower, runs, held, failed) in refined {
            if is_lower {
                edges[i].lower = Some((failed, held));
            } else {
                edges[i].held = Some(held);
                edges[i].blew = Some(failed);
            }
            cells.extend(runs);
        }
    }
    progress.finish_and_clear();
    cells.sort_by(|a, b| {
        (a.map, a.row, a.refinement)
            .cmp(&(b.map, b.row, b.refinement))
            .then(a.dt.total_cmp(&b.dt))
    });
    let wall = session.wall_s();

    let csv = session.write("cells.csv", &cells_csv(&maps).csv(&cells))?;
    let edges_path = session.write("edges.csv", &edges_csv(&maps).csv(&edges))?;
    let caption = format!("{SCENE}, {duration} s per cell; {}", session.caption());
    let charts = dedup(&maps.iter().map(|m| m.chart).collect::<Vec<_>>());
    for &chart in &charts {
        let (cells, edges) = (&cells[..], &edges[..]);
        let panels: Vec<Panel> = (maps.iter().enumerate())
            .filter(|(_, m)| m.chart == chart)
            .map(|(map, spec)| Panel {
                map,
                spec,
                cells,
                edges,
            })
            .collect();
        let title = format!(
            "Stability map, {}: stable, inaccurate (mean compression > {} %), gains energy or blows up",
            chart.to_uppercase(),
            INACCURATE_FACTOR * 0.1
        );
        let (title, caption, panels) = (&title, &caption, &panels);
        session.draw(
            chart,
            &Panels {
                title,
                caption,
                panels,
            },
        )?;
    }
    let summary = summary_json(&maps, &cells, &edges, &session, wall, duration);
    let json = session.write_json("summary.json", &summary)?;

    print!("{}", text_maps(&maps, &cells, &edges));
    println!(
        "\nstability took {wall:.1} s ({} runs); wrote {}, {}, {} and {} charts in {}",
        cells.len(),
        csv.display(),
        edges_path.display(),
        json.display(),
        charts.len(),
        session.out.display()
    );
    Ok(())
}

/// Formats a time step in ms without float noise (`10`, `2.5`).
fn ms_label(dt: f32) -> String {
    let v = (dt as f64 * 1e3 * 1e4).round() / 1e4;
    format!("{v}")
}

impl Cell {
    /// The two lines of text of its heat-map cell: when it blew up and why, when it gained
    /// energy and how much, or its mean compression and (WCSPH) its energy drift or (the
    /// others) its iterations.
    pub(crate) fn heat_map_text(&self, method: Method) -> (String, String) {
        let tally = &self.tally;
        match &self.outcome {
            Outcome::BlownUp { time, kind, .. } => (
                format!("t={time:.2}"),
                match *kind {
                    "speed_limit" => "speed limit".to_owned(),
                    "non_finite" => "NaN".to_owned(),
                    other => other.to_owned(),
                },
            ),
            Outcome::GainsEnergy { time, .. } => (
                format!("t={time:.2}"),
                format!("E +{:.0}%", tally.energy_gain * 100.0),
            ),
            _ => (
                format!("{:.2}%", tally.mean_density_error() * 100.0),
                if method == Method::Wcsph {
                    if tally.energy_gain > 0.001 {
                        format!("E +{:.1}%", tally.energy_gain * 100.0)
                    } else {
                        String::new()
                    }
                } else {
                    format!("{:.1} it", tally.mean_iterations())
                },
            ),
        }
    }
}

/// A table of rows of the maps (a cell or an edge, `at` gives its map and row) that starts with
/// the row's columns, which both CSVs share.
fn row_columns<'a, T>(at: impl Fn(&T) -> (&'a MapSpec, &'a Row) + Copy + 'a) -> Table<'a, T> {
    Table::new()
        .col("map", move |x| at(x).0.key.clone())
        .col("method", move |x| at(x).0.method.name().to_owned())
        .col("integrator", move |x| at(x).0.integrator.name().to_owned())
        .col("row", move |x| {
            let (spec, row) = at(x);
            csv_field(&row.label(spec.method))
        })
        .col("stiffness", move |x| {
            at(x).1.stiffness.unwrap_or(2000.0).to_string()
        })
        .col("particles_per_edge", move |x| at(x).1.edge.to_string())
        .col("h_over_spacing_set", move |x| opt(at(x).1.h_over_spacing))
        .col("pbf_iterations_set", move |x| opt(at(x).1.pbf_iterations))
}

/// The columns of `cells.csv`: every run.
fn cells_csv(maps: &[MapSpec]) -> Table<'_, Cell> {
    let blow_up = |c: &Cell| match &c.outcome {
        Outcome::BlownUp {
            step,
            time,
            kind,
            cause,
        } => [
            step.to_string(),
            fixed(*time, 4),
            kind.to_string(),
            csv_field(cause),
        ],
        _ => Default::default(),
    };
    row_columns(|c: &Cell| (&maps[c.map], &maps[c.map].rows[c.row]))
        .col("dt_ms", |c| ms_label(c.dt))
        .col("refinement", |c| c.refinement.to_string())
        .col("particles", |c| c.particles.to_string())
        .col("spacing", |c| c.spacing.to_string())
        .col("support_radius", |c| c.support.to_string())
        .col("sound_speed", |c| fixed(f64::from(c.sound_speed), 3))
        .col("pbf_iterations", |c| c.pbf_iterations.to_string())
        .col("outcome", |c| c.outcome.name().to_owned())
        .col("blow_up_step", move |c| blow_up(c)[0].clone())
        .col("blow_up_time_s", move |c| blow_up(c)[1].clone())
        .col("blow_up_kind", move |c| blow_up(c)[2].clone())
        .col("blow_up_cause", move |c| blow_up(c)[3].clone())
        .opt_fixed("energy_gain_time_s", 4, |c| c.energy_gain_time)
        .col("steps_ok", |c| c.tally.steps.to_string())
        .fixed("density_error_mean", 6, |c| c.tally.mean_density_error())
        .fixed("density_error_peak", 6, |c| {
            f64::from(c.tally.density_error_peak)
        })
        .fixed("max_speed", 4, |c| f64::from(c.tally.max_speed))
        .fixed("speed_limit", 2, |c| f64::from(c.speed_limit))
        .fixed("energy_gain", 5, |c| c.tally.energy_gain)
        .fixed("mean_iterations", 2, |c| c.tally.mean_iterations())
        .fixed("wall_s", 3, |c| c.wall_s)
}

/// The CSV and JSON name of an edge kind.
fn edge_kind(kind: EdgeKind) -> &'static str {
    ["bracketed", "above_ladder", "below_ladder"][kind as usize]
}

/// The columns of `edges.csv`: every row's edge.
fn edges_csv(maps: &[MapSpec]) -> Table<'_, Edge> {
    let ms = |v: Option<f32>| v.map(|v| v as f64 * 1e3);
    row_columns(|e: &Edge| (&maps[e.map], &maps[e.map].rows[e.row]))
        .col("edge", |e| edge_kind(e.kind).to_owned())
        .opt_fixed("held_dt_ms", 4, move |e| ms(e.held))
        .opt_fixed("failed_dt_ms", 4, move |e| ms(e.blew))
        .opt_fixed("middle_dt_ms", 4, |e| e.middle().map(|v| v * 1e3))
        .col("bound", |e| csv_field(e.bound_name))
        .fixed("bound_dt_ms", 4, |e| e.bound * 1e3)
        .opt_fixed("middle_over_bound", 4, |e| e.middle().map(|v| v / e.bound))
        .col("non_monotone", |e| e.non_monotone.to_string())
        .opt_fixed("lower_edge_failed_dt_ms", 4, move |e| {
            ms(e.lower.map(|l| l.0))
        })
        .opt_fixed("lower_edge_held_dt_ms", 4, move |e| {
            ms(e.lower.map(|l| l.1))
        })
}

fn summary_json(
    maps: &[MapSpec],
    cells: &[Cell],
    edges: &[Edge],
    session: &Session,
    wall: f64,
    duration: f64,
) -> serde_json::Value {
    use serde_json::json;
    let round = |v: f64| round(v, 4);
    let edges_json: Vec<serde_json::Value> = edges
        .iter()
        .map(|e| {
            let spec = &maps[e.map];
            json!({
                "map": spec.key,
                "row": spec.rows[e.row].label(spec.method),
                "edge": edge_kind(e.kind),
                "held_dt_ms": e.held.map(|v| round(v as f64 * 1e3)),
                "failed_dt_ms": e.blew.map(|v| round(v as f64 * 1e3)),
                "bound": e.bound_name,
                "bound_dt_ms": round(e.bound * 1e3),
                "middle_over_bound": e.middle().map(|m| round(m / e.bound)),
                "non_monotone": e.non_monotone,
                "lower_edge_failed_dt_ms": e.lower.map(|(f, _)| round(f as f64 * 1e3)),
                "lower_edge_held_dt_ms": e.lower.map(|(_, h)| round(h as f64 * 1e3)),
            })
        })
        .collect();
    let mut summary = session.summary(json!({
        "scene": SCENE,
        "duration_s": duration,
        "inaccurate_above_mean_compression": INACCURATE_FACTOR as f64 * 0.001,
        "gains_energy_above": ENERGY_GAIN_LIMIT,
        "wall_seconds": round(wall),
        "runs": cells.len(),
        "edges": edges_json,
    }));
    for name in ["stable", "inaccurate", "gains_energy", "blown_up"] {
        summary[name] = json!(cells.iter().filter(|c| c.outcome.name() == name).count());
    }
    summary
}

/// The maps as text: one letter per cell and the edges.
fn text_maps(maps: &[MapSpec], cells: &[Cell], edges: &[Edge]) -> String {
    let mut s = String::new();
    for (m, spec) in maps.iter().enumerate() {
        let _ = writeln!(
            s,
            "\n{} — S stable, i inaccurate, E gains energy, X blown up",
            spec.title()
        );
        let _ = write!(s, "{:>26} |", "dt (ms)");
        for &dt in &spec.dts {
            let _ = write!(s, "{:>5}", ms_label(dt));
        }
        let _ = writeln!(
            s,
            " | edge (ms): held / failed    bound (ms)  edge/bound  lower edge: failed / held"
        );
        for (r, row) in spec.rows.iter().enumerate() {
            let _ = write!(s, "{:>26} |", row.label(spec.method));
            for &dt in &spec.dts {
                let letter = cells
                    .iter()
                    .find(|c| c.map == m && c.row == r && !c.refinement && c.dt == dt)
                    .map_or("?", |c| c.outcome.letter());
                let _ = write!(s, "{letter:>5}");
            }
            if let Some(e) = edges.iter().find(|e| e.map == m && e.row == r) {
                let fmt = |v: Option<f32>| v.map_or("-".to_owned(), |v| format!("{:.2}", v * 1e3));
                let _ = write!(
                    s,
                    " | {:>6} / {:<6}{}  {:>8.2}  {:>10}",
                    fmt(e.held),
                    fmt(e.blew),
                    if e.non_monotone { " (!)" } else { "    " },
                    e.bound * 1e3,
                    e.middle()
                        .map_or("-".to_owned(), |v| format!("{:.2}", v / e.bound))
                );
                if let Some((failed, held)) = e.lower {
                    let _ = write!(s, "  {:>6} / {:<6}", fmt(Some(failed)), fmt(Some(held)));
                }
            }
            let _ = writeln!(s);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal cell that held or failed (gained energy).
    fn cell(dt: f32, failed: bool) -> Cell {
        let outcome = if failed {
            Outcome::GainsEnergy { step: 1, time: 0.1 }
        } else {
            Outcome::Stable
        };
        Cell {
            dt,
            outcome,
            ..Cell::default()
        }
    }

    #[test]
    fn brackets_find_the_first_blow_up_and_flag_holes() {
        // Each case: the time steps of the cells and whether they failed.
        let of = |dts: &[(f32, bool)]| {
            let cells: Vec<Cell> = dts.iter().map(|&(dt, failed)| cell(dt, failed)).collect();
            bracket(&cells.iter().collect::<Vec<_>>())
        };
        assert_eq!(
            of(&[(0.004, true), (0.001, false), (0.002, false)]),
            (EdgeKind::Bracketed, Some(0.002), Some(0.004), None, false)
        );
        assert_eq!(
            of(&[(0.001, false), (0.002, true), (0.004, false)]),
            (EdgeKind::Bracketed, Some(0.001), Some(0.002), None, true)
        );
        assert_eq!(
            of(&[(0.001, true), (0.002, false), (0.004, false)]),
            (
                EdgeKind::AboveLadder,
                Some(0.004),
                None,
                Some((0.001, 0.002)),
                false
            )
        );
        assert_eq!(of(&[(0.001, false)]).0, EdgeKind::AboveLadder);
        assert_eq!(of(&[(0.001, true)]).0, EdgeKind::BelowLadder);
    }

    #[test]
    fn quick_plan_is_small_and_the_full_one_covers_the_paper_step() {
        let all = [
            MethodArg::Wcsph,
            MethodArg::Pcisph,
            MethodArg::Dfsph,
            MethodArg::Pbf,
        ];
        let quick: usize = plan(true, &all)
            .iter()
            .map(|m| m.dts.len() * m.rows.len())
            .sum();
        assert!(quick <= 12, "{quick}");
        let full = plan(false, &all);
        assert_eq!(full.len(), 5);
        let wcsph = &full[0];
        assert!(wcsph.dts.contains(&0.008));
        assert!(wcsph.rows.iter().any(|r| r.stiffness == Some(2000.0)));
        assert!(
            full.iter()
                .all(|m| m.rows.iter().any(|r| r.h_over_spacing.is_none()))
        );
    }
}
