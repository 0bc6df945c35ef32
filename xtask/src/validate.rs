//! `cargo xtask validate`: SPHERIC Test 2 (Kleefsman et al. 2005) against the experiment.
//!
//! Runs `scenes/validation/spheric_test2.ron` for the benchmark's 6 s with each method at each
//! spacing, its 13 probes sampled at 1 kHz, and compares with the MARIN measurements in
//! `tests/data/kleefsman_2005/`: the RMS error of each water height over the run, the first
//! arrival at P1 (above 1 kPa) and the peaks of P1 and P2. Writes into the output folder
//! (default `docs/validation/spheric_test2/`):
//!
//! - `runs/METHOD_SPACING.csv`: the probe series of each run (the `probes.csv` of `sph run`) and
//!   `runs/METHOD_SPACING.json`: its particles, steps, wall time and status. With `--reuse`, a run
//!   whose two files exist is read instead of run again (to add a resolution to a table); with
//!   `--skip-missing` too, absent runs are left out instead of run.
//! - `results.csv`, `results.json`, `summary.md`: one row per run, the targets and the verdicts.
//! - `heights.svg/png` (H1–H4) and `pressures.svg/png` (P1–P8): every run against the experiment.

use crate::chart::{Chart, FAMILY, frame};
use crate::harness::{Session, Table, csv_field, opt_fixed, overrides};
use anyhow::{Context, Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use sph_io::{ProbeSeries, ProbeWriter, read_probes};
use sph_solver::Method;
use sph_solver::probes::{ProbeSchedule, ProbeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

crate::chart::plot_result!("validation chart");

/// The scene, relative to the workspace root.
pub const SCENE: &str = "scenes/validation/spheric_test2.ron";
/// The experiment's data folder, relative to the workspace root.
pub const DATA: &str = "tests/data/kleefsman_2005";
/// The water's initial depth (m): heights' errors are also given as a share of it.
const DEPTH: f64 = 0.55;
/// P1's first arrival is the first sample above this (Pa).
const ARRIVAL_THRESHOLD: f64 = 1000.0;
/// The first impact's peaks are looked for before this time (s).
const FIRST_IMPACT_END: f64 = 1.0;
/// The window (s) after the first impact over which P1–P4's mean levels are compared.
const MEAN_WINDOW: (f64, f64) = (0.6, 3.0);
const HEIGHTS: [&str; 4] = ["H1", "H2", "H3", "H4"];
const PRESSURES: [&str; 8] = ["P1", "P2", "P3", "P4", "P5", "P6", "P7", "P8"];

/// Targets of issue 15 (what a good SPH code reaches).
const TARGET_HEIGHT_RMS: f64 = 0.02;
const TARGET_ARRIVAL: f64 = 0.010;
const TARGET_P2_PEAK: f64 = 0.15;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Particle spacings (m), coarse to fine: 0.04 ≈ 11k particles, 0.02 ≈ 85k, 0.01 ≈ 680k.
    #[arg(long, value_delimiter = ',', default_value = "0.04,0.02")]
    spacings: Vec<f32>,
    /// Methods: wcsph, pcisph, dfsph, pbf.
    #[arg(long, value_delimiter = ',', default_value = "wcsph,dfsph")]
    methods: Vec<String>,
    /// Simulated seconds (the benchmark's 6).
    #[arg(long, default_value_t = 6.0)]
    duration: f64,
    /// Worker threads (default: all).
    #[arg(long)]
    threads: Option<usize>,
    /// Output folder (default docs/validation/spheric_test2, or target/validate-quick with
    /// --quick).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Read runs already in the output folder instead of running them again.
    #[arg(long)]
    reuse: bool,
    /// With --reuse: leave the runs that are not in the output folder out of the table instead
    /// of running them (to table runs made by several invocations).
    #[arg(long, requires = "reuse")]
    skip_missing: bool,
    /// A smoke run: WCSPH at 0.05 m for 0.6 s (the first impact), into target/validate-quick.
    #[arg(long)]
    quick: bool,
}

/// The value of `column` of `series` at `t`, linearly interpolated (`None` outside the series).
fn value_at(series: &ProbeSeries, column: &[f64], t: f64) -> Option<f64> {
    let times = &series.times;
    let k = times.partition_point(|&x| x < t);
    if k == 0 {
        return (times.first() == Some(&t)).then(|| column[0]);
    }
    if k == times.len() {
        return None;
    }
    let (t0, t1) = (times[k - 1], times[k]);
    let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    Some(column[k - 1] + f * (column[k] - column[k - 1]))
}

/// The experiment with columns named like the probes (`H1_m`, `P1_Pa`).
fn experiment(root: &Path) -> Result<ProbeSeries> {
    let heights = read_probes(root.join(DATA).join("kleefsman_2005_heights.csv"))?;
    let pressures = read_probes(root.join(DATA).join("kleefsman_2005_pressures.csv"))?;
    if heights.times != pressures.times {
        bail!("the experiment's height and pressure files have different times");
    }
    let mut columns = heights.columns.clone();
    columns.extend(pressures.columns.iter().cloned());
    let values = heights
        .values
        .iter()
        .zip(&pressures.values)
        .map(|(h, p)| h.iter().chain(p).copied().collect())
        .collect();
    Ok(ProbeSeries {
        times: heights.times,
        columns,
        values,
    })
}

/// One run's record beside its probe series (`runs/METHOD_SPACING.json`).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct RunRecord {
    method: String,
    #[serde(rename = "spacing_m")]
    spacing: f32,
    particles: usize,
    steps: u64,
    simulated_s: f64,
    wall_s: f64,
    threads: usize,
    status: String,
}

impl RunRecord {
    /// The record as JSON (its keys sorted, as every summary writes them).
    fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a run record is JSON")
    }

    fn label(&self) -> String {
        format!("{} {} m", self.method, self.spacing)
    }
}

fn run_file(out: &Path, method: &str, spacing: f32, ext: &str) -> PathBuf {
    out.join("runs").join(format!("{method}_{spacing}.{ext}"))
}

/// Runs the scene with `method` at `spacing` for `duration`, writing the probe series as it goes.
fn simulate(
    root: &Path,
    out: &Path,
    method: Method,
    spacing: f32,
    duration: f64,
    threads: usize,
) -> Result<RunRecord> {
    let scene = sph_scenes::load(root.join(SCENE))?;
    let setup = scene.build(&overrides(spacing, Some(method)))?;
    let probes = ProbeSet::new(&setup.config, setup.probes.clone())?;
    let path = run_file(out, method.name(), spacing, "csv");
    std::fs::create_dir_all(path.parent().unwrap_or(out))?;
    let mut writer = ProbeWriter::create(&path, &probes.columns())?;
    let every = setup.probe_every_s;
    let particles = setup.positions.len();
    let mut sim = sph_solver::Simulation::new(setup.config, setup.positions, setup.velocities)?;
    eprintln!(
        "{} at {spacing} m: {particles} particles, {duration} s",
        method.name()
    );
    let start = Instant::now();
    let mut schedule = ProbeSchedule::new(every);
    let mut status = "completed".to_owned();
    let mut report_at = 0.5;
    while sim.time() < duration - 1e-9 {
        if let Err(e) = sim.step() {
            status = format!("blew up: {e}");
            eprintln!("  {status}");
            break;
        }
        let t = sim.time();
        if schedule.due(t) {
            writer.write(t, &probes.read(&sim))?;
        }
        if t >= report_at {
            eprintln!(
                "  t = {t:.2} s after {:.0} s ({} steps)",
                start.elapsed().as_secs_f64(),
                sim.steps()
            );
            report_at += 0.5;
        }
    }
    let record = RunRecord {
        method: method.name().to_owned(),
        spacing,
        particles,
        steps: sim.steps(),
        simulated_s: sim.time(),
        wall_s: start.elapsed().as_secs_f64(),
        threads,
        status,
    };
    let json = serde_json::to_string_pretty(&record.to_json())?;
    std::fs::write(run_file(out, method.name(), spacing, "json"), json)?;
    Ok(record)
}

/// The figures of one run (or of the experiment) that the table compares.
#[derive(Clone, Debug, Default)]
struct Figures {
    /// RMS height error (m) per gauge over the run's samples up to 6 s: the highest crossing
    /// (H1–H4) and the water connected to the floor (H1_wire–H4_wire, as a wave probe reads).
    height_rms: [Option<f64>; 4],
    wire_rms: [Option<f64>; 4],
    /// P1 first above 1 kPa (s).
    p1_arrival: Option<f64>,
    /// P1–P4's mean over [`MEAN_WINDOW`] over the experiment's (the level after the impact,
    /// without its spikes).
    face_ratio: [Option<f64>; 4],
    /// (peak Pa, time s) of P1 and P2 in the first impact.
    p1_peak: Option<(f64, f64)>,
    p2_peak: Option<(f64, f64)>,
}

fn peak(series: &ProbeSeries, column: &[f64]) -> Option<(f64, f64)> {
    series
        .times
        .iter()
        .zip(column)
        .filter(|(t, _)| **t <= FIRST_IMPACT_END)
        .map(|(t, v)| (*v, *t))
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

fn figures(run: &ProbeSeries, experiment: &ProbeSeries) -> Figures {
    let mut f = Figures::default();
    let rms = |column: &str, gauge: &str| -> Option<f64> {
        let (sim, exp) = (
            run.column(column)?,
            experiment.column(&format!("{gauge}_m"))?,
        );
        let squares: Vec<f64> = (run.times.iter().zip(&sim))
            .filter_map(|(t, v)| Some((v - value_at(experiment, &exp, *t)?).powi(2)))
            .collect();
        (!squares.is_empty()).then(|| (squares.iter().sum::<f64>() / squares.len() as f64).sqrt())
    };
    for (k, name) in HEIGHTS.iter().enumerate() {
        f.height_rms[k] = rms(&format!("{name}_m"), name);
        // The experiment's own reading serves as both (it has one per gauge).
        f.wire_rms[k] = rms(&format!("{name}_wire_m"), name)
            .or_else(|| std::ptr::eq(run, experiment).then_some(0.0));
    }
    let window_mean = |series: &ProbeSeries, column: &[f64]| {
        let values: Vec<f64> = series
            .times
            .iter()
            .zip(column)
            .filter(|(t, _)| (MEAN_WINDOW.0..MEAN_WINDOW.1).contains(*t))
            .map(|(_, v)| *v)
            .collect();
        let covers = series
            .times
            .last()
            .is_some_and(|t| *t >= MEAN_WINDOW.1 - 0.01);
        (covers && !values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
    };
    for (k, name) in PRESSURES[..4].iter().enumerate() {
        let column = format!("{name}_Pa");
        if let (Some(sim), Some(exp)) = (run.column(&column), experiment.column(&column)) {
            f.face_ratio[k] = window_mean(run, &sim)
                .zip(window_mean(experiment, &exp))
                .map(|(s, e)| s / e);
        }
    }
    if let Some(p1) = run.column("P1_Pa") {
        f.p1_arrival = run
            .times
            .iter()
            .zip(&p1)
            .find(|(_, v)| **v > ARRIVAL_THRESHOLD)
            .map(|(t, _)| *t);
        f.p1_peak = peak(run, &p1);
    }
    if let Some(p2) = run.column("P2_Pa") {
        f.p2_peak = peak(run, &p2);
    }
    f
}

pub fn run(mut args: Args) -> Result<()> {
    let root = crate::harness::workspace_root();
    if args.quick {
        (args.spacings, args.methods, args.duration) = (vec![0.05], vec!["wcsph".to_owned()], 0.6);
    }
    let default_out = if args.quick {
        "target/validate-quick"
    } else {
        "docs/validation/spheric_test2"
    };
    if args.spacings.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        bail!("--spacings must be positive");
    }
    let methods: Vec<Method> = args
        .methods
        .iter()
        .map(|m| {
            Method::from_name(m)
                .with_context(|| format!("unknown method {m:?} (wcsph, pcisph, dfsph, pbf)"))
        })
        .collect::<Result<_>>()?;
    let session = Session::start(args.out.as_deref(), default_out, 0.0)?;
    let out = session.out.clone();
    let threads = session.threads(args.threads);
    let experiment = experiment(&root)?;
    let pool = crate::harness::thread_pool(threads)?;
    let mut runs = Vec::new();
    for &method in &methods {
        for &spacing in &args.spacings {
            let [csv, json] =
                ["csv", "json"].map(|ext| run_file(&out, method.name(), spacing, ext));
            let present = csv.exists() && json.exists();
            if args.skip_missing && !present {
                eprintln!(
                    "{} at {spacing} m: not in {}, left out",
                    method.name(),
                    out.display()
                );
                continue;
            }
            let record = if args.reuse && present {
                let text = std::fs::read_to_string(&json)?;
                serde_json::from_str::<RunRecord>(&text)
                    .with_context(|| format!("{} is not a run record", json.display()))?
            } else {
                pool.install(|| simulate(&root, &out, method, spacing, args.duration, threads))?
            };
            let series = read_probes(&csv)?;
            runs.push((record, series));
        }
    }
    let experiment_figures = figures(&experiment, &experiment);
    let rows: Vec<(RunRecord, Figures)> = runs
        .iter()
        .map(|(r, s)| (r.clone(), figures(s, &experiment)))
        .collect();
    write_tables(&session, &rows, &experiment_figures)?;
    let caption = format!(
        "SPHERIC Test 2 (Kleefsman et al. 2005): probes of {SCENE} against the MARIN experiment (black). {}; {}. Rerun: {}",
        session.machine.describe(),
        session.date,
        session.command
    );
    let labelled: Vec<(String, &ProbeSeries)> = runs.iter().map(|(r, s)| (r.label(), s)).collect();
    let columns = |probes: &[&str], unit: &str| -> Vec<String> {
        probes.iter().map(|p| format!("{p}_{unit}")).collect()
    };
    for (file, title, columns, grid) in [
        (
            "heights",
            "Water heights H1–H4 (m) against time (s)",
            columns(&HEIGHTS, "m"),
            (2, 2),
        ),
        (
            "pressures",
            "Pressures P1–P8 on the box (kPa) against time (s)",
            columns(&PRESSURES, "Pa"),
            (4, 2),
        ),
    ] {
        let chart = ProbeChart {
            title,
            caption: &caption,
            columns: &columns,
            grid,
            experiment: &experiment,
            runs: &labelled,
        };
        session.draw(file, &chart)?;
    }
    println!("wrote {}", out.display());
    Ok(())
}

/// The mean of the values present.
fn mean(values: &[Option<f64>; 4]) -> Option<f64> {
    let v: Vec<f64> = values.iter().flatten().copied().collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The columns of `results.csv`: one row per run.
fn results_csv() -> Table<'static, (RunRecord, Figures)> {
    let mut table = Table::<(RunRecord, Figures)>::new()
        .col("method", |(r, _)| r.method.clone())
        .col("spacing_m", |(r, _)| r.spacing.to_string())
        .col("particles", |(r, _)| r.particles.to_string())
        .col("threads", |(r, _)| r.threads.to_string())
        .col("status", |(r, _)| csv_field(&r.status))
        .col("steps", |(r, _)| r.steps.to_string())
        .col("wall_s", |(r, _)| format!("{:.1}", r.wall_s));
    for (wire, name) in [(false, ""), (true, "_wire")] {
        let rms = move |f: &Figures| if wire { f.wire_rms } else { f.height_rms };
        for k in 0..4 {
            let column = format!("H{}{name}_rms_m", k + 1);
            table = table.col(column, move |(_, f)| opt_fixed(rms(f)[k], 4));
        }
        let column = format!("H{name}_rms_mean_m");
        table = table.col(column, move |(_, f)| opt_fixed(mean(&rms(f)), 4));
    }
    table = table
        .col("P1_arrival_s", |(_, f)| opt_fixed(f.p1_arrival, 4))
        .col("P1_peak_Pa", |(_, f)| opt_fixed(f.p1_peak.map(|p| p.0), 0))
        .col("P1_peak_t_s", |(_, f)| opt_fixed(f.p1_peak.map(|p| p.1), 4))
        .col("P2_peak_Pa", |(_, f)| opt_fixed(f.p2_peak.map(|p| p.0), 0))
        .col("P2_peak_t_s", |(_, f)| opt_fixed(f.p2_peak.map(|p| p.1), 4));
    for k in 0..4 {
        let column = format!("P{}_mean_ratio", k + 1);
        table = table.col(column, move |(_, f)| opt_fixed(f.face_ratio[k], 3));
    }
    table
}

fn write_tables(
    session: &Session,
    rows: &[(RunRecord, Figures)],
    experiment: &Figures,
) -> Result<()> {
    session.write("results.csv", &results_csv().csv(rows))?;
    let mut json = Vec::new();
    for (r, f) in rows {
        let mut record = r.to_json();
        record["height_rms_m"] = serde_json::json!(f.height_rms);
        record["wire_height_rms_m"] = serde_json::json!(f.wire_rms);
        record["p1_p4_mean_ratio"] = serde_json::json!(f.face_ratio);
        record["p1_arrival_s"] = serde_json::json!(f.p1_arrival);
        record["p1_peak_pa"] = serde_json::json!(f.p1_peak.map(|p| p.0));
        record["p1_peak_t_s"] = serde_json::json!(f.p1_peak.map(|p| p.1));
        record["p2_peak_pa"] = serde_json::json!(f.p2_peak.map(|p| p.0));
        record["p2_peak_t_s"] = serde_json::json!(f.p2_peak.map(|p| p.1));
        json.push(record);
    }
    let record = serde_json::json!({
        "machine": session.machine.describe(),
        "date": session.date,
        "command": session.command,
        "runs": json,
    });
    session.write_json("results.json", &record)?;

    let (exp_arrival, exp_p1, exp_p2) = (
        experiment.p1_arrival.unwrap_or(f64::NAN),
        experiment.p1_peak.unwrap_or((f64::NAN, f64::NAN)),
        experiment.p2_peak.unwrap_or((f64::NAN, f64::NAN)),
    );
    let mut md = format!(
        "# SPHERIC Test 2: measured\n\n`{}` on {} ({}). Experiment: P1 above 1 kPa at {exp_arrival:.3} s, \
         P1 peak {:.2} kPa at {:.3} s, P2 peak {:.2} kPa at {:.3} s.\n\n\
         Heights: the RMS of each gauge against the experiment over the run, read as the highest crossing of the \
         fluid fraction 0.5 (DualSPHysics) and as the water connected to the floor (\"wire\", as a wave probe reads it).\n\n",
        session.command,
        session.machine.describe(),
        session.date,
        exp_p1.0 / 1e3,
        exp_p1.1,
        exp_p2.0 / 1e3,
        exp_p2.1,
    );
    let list = |values: &[Option<f64>; 4], digits| {
        let values: Vec<String> = values.iter().map(|v| opt_fixed(*v, digits)).collect();
        values.join(" / ")
    };
    let share = |m: Option<f64>| {
        m.map_or(String::new(), |m| {
            format!("{m:.3} ({:.1} %)", 100.0 * m / DEPTH)
        })
    };
    // A peak in kPa and its error against the experiment's `exp` (Pa).
    let against = |peak: Option<(f64, f64)>, exp: f64| {
        peak.map_or(String::new(), |(p, _)| {
            format!("{:.2} ({:+.0} %)", p / 1e3, 100.0 * (p / exp - 1.0))
        })
    };
    let arrival = move |t: Option<f64>| {
        t.map_or("never".into(), |t| {
            format!("{t:.3} ({:+.0})", 1e3 * (t - exp_arrival))
        })
    };
    md += &Table::<(RunRecord, Figures)>::new()
        .col("run", |(r, _)| r.label())
        .col("particles", |(r, _)| r.particles.to_string())
        .fixed("wall s", 0, |(r, _)| r.wall_s)
        .col("H1–H4 RMS (m)", |(_, f)| list(&f.height_rms, 3))
        .col("mean (m, % of 0.55 m)", |(_, f)| share(mean(&f.height_rms)))
        .col("wire H1–H4 RMS (m)", |(_, f)| list(&f.wire_rms, 3))
        .col("wire mean (m, %)", |(_, f)| share(mean(&f.wire_rms)))
        .col("P1 arrival (s, error ms)", |(_, f)| arrival(f.p1_arrival))
        .col("P1 peak (kPa, error)", |(_, f)| {
            against(f.p1_peak, exp_p1.0)
        })
        .col("P2 peak (kPa, error)", |(_, f)| {
            against(f.p2_peak, exp_p2.0)
        })
        .col("P1–P4 mean 0.6–3 s / experiment", |(_, f)| {
            list(&f.face_ratio, 2)
        })
        .col("status", |(r, _)| r.status.clone())
        .markdown(rows);
    md.push_str(&format!(
        "\nTargets (issue 15): every height's RMS ≤ {TARGET_HEIGHT_RMS} m at the finest run; P1 arrival within \
         {:.0} ms; P2 peak within {:.0} %; results converge as the spacing halves.\n\n",
        TARGET_ARRIVAL * 1e3,
        TARGET_P2_PEAK * 100.0
    ));
    for (r, f) in rows {
        let within = |values: &[Option<f64>; 4]| {
            values
                .iter()
                .all(|v| v.is_some_and(|v| v <= TARGET_HEIGHT_RMS))
        };
        let (heights_ok, wire_ok) = (within(&f.height_rms), within(&f.wire_rms));
        let arrival_ok = f
            .p1_arrival
            .is_some_and(|t| (t - exp_arrival).abs() <= TARGET_ARRIVAL);
        let p2_ok = f
            .p2_peak
            .is_some_and(|(p, _)| (p / exp_p2.0 - 1.0).abs() <= TARGET_P2_PEAK);
        let verdict = |ok: bool| if ok { "met" } else { "not met" };
        md.push_str(&format!(
            "- {}: heights {} (wire reading {}), P1 arrival {}, P2 peak {}\n",
            r.label(),
            verdict(heights_ok),
            verdict(wire_ok),
            verdict(arrival_ok),
            verdict(p2_ok)
        ));
    }
    session.write("summary.md", &md)?;
    print!("{md}");
    Ok(())
}

const RUN_COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(230, 120, 0),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// `(t, v)` decimated to the minimum and maximum of every 10 ms (peaks survive, files stay small).
fn decimate(times: &[f64], values: &[f64], scale: f64) -> Vec<(f64, f64)> {
    let bin = 0.01;
    let mut out = Vec::new();
    let mut k = 0;
    while k < times.len() {
        let end_time = (times[k] / bin).floor() * bin + bin;
        let mut j = k;
        let (mut lo, mut hi) = ((times[k], values[k]), (times[k], values[k]));
        while j < times.len() && times[j] < end_time {
            if values[j] < lo.1 {
                lo = (times[j], values[j]);
            }
            if values[j] > hi.1 {
                hi = (times[j], values[j]);
            }
            j += 1;
        }
        let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
        out.push((a.0, a.1 * scale));
        if b != a {
            out.push((b.0, b.1 * scale));
        }
        k = j.max(k + 1);
    }
    out
}

/// One chart: a panel per probe column, every run over the experiment.
struct ProbeChart<'a> {
    title: &'a str,
    caption: &'a str,
    columns: &'a [String],
    /// Panel rows and columns.
    grid: (usize, usize),
    experiment: &'a ProbeSeries,
    runs: &'a [(String, &'a ProbeSeries)],
}

impl Chart for ProbeChart<'_> {
    const WHAT: &'static str = "validation chart";
    fn size(&self) -> (u32, u32) {
        (1600, 380 * self.grid.0 as u32 + 120)
    }
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (experiment, runs) = (self.experiment, self.runs);
        let body = frame(root, (self.title, 30), (self.caption, 15), 100)?;
        let panels = body.split_evenly(self.grid);
        let end = runs
            .iter()
            .filter_map(|(_, s)| s.times.last().copied())
            .fold(0.0f64, f64::max)
            .clamp(0.5, 6.0);
        for (panel, column) in panels.iter().zip(self.columns) {
            let pressure = column.ends_with("_Pa");
            let scale = if pressure { 1e-3 } else { 1.0 };
            let name = column.split('_').next().unwrap_or(column);
            let exp = experiment.column(column).unwrap_or_default();
            let exp_points = decimate(&experiment.times, &exp, scale);
            let mut y_max = exp_points
                .iter()
                .filter(|p| p.0 <= end)
                .fold(0.0f64, |m, p| m.max(p.1));
            // Each run's index (its colour), label and decimated points.
            let run_points: Vec<_> = runs
                .iter()
                .enumerate()
                .filter_map(|(k, (label, s))| {
                    s.column(column)
                        .map(|v| (k, label, decimate(&s.times, &v, scale)))
                })
                .collect();
            for (_, _, points) in &run_points {
                y_max = points.iter().fold(y_max, |m, p| m.max(p.1));
            }
            let y_max = (y_max * 1.1).max(if pressure { 1.0 } else { 0.1 });
            let y_min = if pressure { -0.1 * y_max } else { 0.0 };
            let mut chart = ChartBuilder::on(panel)
                .margin(12)
                .caption(name, (FAMILY, 20))
                .x_label_area_size(30)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..end, y_min..y_max)
                .plot()?;
            chart
                .configure_mesh()
                .label_style((FAMILY, 13))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .plot()?;
            chart
                .draw_series(LineSeries::new(
                    exp_points.into_iter().filter(|p| p.0 <= end),
                    BLACK.stroke_width(1),
                ))
                .plot()?
                .label("experiment")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
            for (k, label, points) in run_points {
                let color = RUN_COLORS[k % RUN_COLORS.len()];
                chart
                    .draw_series(LineSeries::new(points, color.stroke_width(2)))
                    .plot()?
                    .label(label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .label_font((FAMILY, 13))
                .background_style(WHITE.mix(0.8))
                .border_style(RGBColor(180, 180, 180))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .plot()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_experiments_landmarks_are_those_its_readme_gives() {
        let e = experiment(&crate::harness::workspace_root()).unwrap();
        let f = figures(&e, &e);
        assert!((f.p1_arrival.unwrap() - 0.394).abs() < 0.001);
        let (p1, t1) = f.p1_peak.unwrap();
        assert!((p1 - 11240.0).abs() < 10.0 && (t1 - 0.415).abs() < 0.001);
        let (p2, t2) = f.p2_peak.unwrap();
        assert!((p2 - 8130.0).abs() < 10.0 && (t2 - 0.426).abs() < 0.001);
        assert!(f.height_rms.iter().all(|v| *v == Some(0.0)));
        assert!(f.wire_rms.iter().all(|v| *v == Some(0.0)));
        assert!(f.face_ratio.iter().all(|v| *v == Some(1.0)));
    }

    #[test]
    fn decimation_keeps_the_extremes_of_every_bin() {
        let times: Vec<f64> = (0..100).map(|k| k as f64 * 0.001).collect();
        let values: Vec<f64> = (0..100).map(|k| if k == 37 { 5.0 } else { 0.0 }).collect();
        let points = decimate(&times, &values, 1.0);
        assert!(points.contains(&(0.037, 5.0)));
        assert!(points.len() <= 20);
    }
}
