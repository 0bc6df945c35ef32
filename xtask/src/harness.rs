//! The experiment harness every tool of the xtask runs on, so that a tool is mostly its own
//! declaration (which scenes, which ladder of runs, which columns, which chart):
//!
//! - [`Session`]: the output folder, the machine record (machine, command line, date, load
//!   average, wall time), the waits for a quiet machine and the repeats of a measurement that
//!   other processes disturbed ([`Session::repeat_while_disturbed`]); it writes the CSV, JSON
//!   and charts ([`Session::write`], [`Session::write_json`], [`Session::draw`]);
//! - [`Table`]: result rows declared once as named columns, written as CSV, as a text table or
//!   as a markdown table;
//! - [`Tally`]: what a run's steps add up to (compression, iterations, energy gain);
//! - the small pieces every tool needs: [`median`], [`dedup`], [`spacing_for`], number formats.

use crate::chart::{self, Chart};
use crate::machine::{CpuSample, Machine, Quiet, load_average, today_utc};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};
use sph_scenes::{LoadedScene, Overrides};
use sph_solver::{Method, Simulation, StepStats};
use std::cell::RefCell;
use std::fmt::Display;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A load average above this before a timed experiment is worth a warning.
const BUSY_LOAD: f64 = 0.5;

/// The workspace root (xtask lives one level below it).
pub fn workspace_root() -> PathBuf {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().map(PathBuf::from).unwrap_or(manifest)
}

/// A rayon pool of `threads` threads for a task's runs.
pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("building the thread pool")
}

/// The command line as a person would type it, for captions and reports.
pub fn command_line() -> String {
    let mut line = String::from("cargo xtask");
    for a in std::env::args().skip(1) {
        let quoted = a.is_empty() || a.contains(char::is_whitespace);
        line += &if quoted {
            format!(" '{a}'")
        } else {
            format!(" {a}")
        };
    }
    line
}

/// The cargo that runs this task (`$CARGO`), to build the other programs it runs.
pub fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned())
}

/// Builds the `sph` command (`cargo build --release -p sph-cli`, with the `mpi` feature when
/// `mpi`); returns its path.
pub fn build_sph(root: &Path, mpi: bool) -> Result<PathBuf> {
    let mut build = Command::new(cargo());
    build
        .current_dir(root)
        .args(["build", "--release", "-p", "sph-cli"]);
    if mpi {
        build.args(["--features", "mpi"]);
    }
    eprintln!("building the sph command ({build:?}) ...");
    let status = build
        .status()
        .context("running cargo to build the sph command")?;
    let sph = root
        .join("target/release")
        .join(format!("sph{}", std::env::consts::EXE_SUFFIX));
    anyhow::ensure!(
        status.success() && sph.exists(),
        "the sph command did not build ({status})"
    );
    Ok(sph)
}

/// The overrides of a scene's spacing and, where given, its method.
pub fn overrides(spacing: f32, method: Option<Method>) -> Overrides {
    Overrides {
        spacing: Some(spacing),
        method,
    }
}

/// Loads a scene file given relative to the workspace root.
pub fn load_scene(root: &Path, file: &str) -> Result<LoadedScene> {
    let path = root.join(file);
    sph_scenes::load(&path).with_context(|| format!("loading {}", path.display()))
}

/// One experiment as it runs: where it writes, on what, when, and how long it waited.
pub struct Session {
    pub root: PathBuf,
    /// The output folder (created).
    pub out: PathBuf,
    pub machine: Machine,
    /// The command line, as typed.
    pub command: String,
    /// Today's date (UTC).
    pub date: String,
    /// The one-minute load average at the start.
    pub load_before: Option<f64>,
    /// The waits for a quiet machine (`--wait-quiet`), and how long they took.
    pub quiet: Quiet,
    started: Instant,
    /// Every file written so far, in order ([`Session::written`]).
    files: RefCell<Vec<PathBuf>>,
}

impl Session {
    /// Starts an experiment writing to `out`, or to `default_out` under the workspace root,
    /// waiting at most `wait_quiet` seconds in all for other processes to leave the machine.
    pub fn start(out: Option<&Path>, default_out: &str, wait_quiet: f64) -> Result<Self> {
        let root = workspace_root();
        let out = out.map_or_else(|| root.join(default_out), Path::to_path_buf);
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        Ok(Self {
            root,
            out,
            machine: Machine::probe(),
            command: command_line(),
            date: today_utc(),
            load_before: load_average(),
            quiet: Quiet::new(wait_quiet),
            started: Instant::now(),
            files: RefCell::default(),
        })
    }

    /// `--threads`, or every core.
    pub fn threads(&self, arg: Option<usize>) -> usize {
        arg.unwrap_or(self.machine.cores).max(1)
    }

    /// Seconds since the start.
    pub fn wall_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Seconds waited for a quiet machine so far.
    pub fn waited_s(&self) -> f64 {
        self.quiet.waited.as_secs_f64()
    }

    /// Says so when the machine was busy at the start: timings will be noisy.
    pub fn warn_if_busy(&self, log: impl Fn(String)) {
        if let Some(load) = self.load_before.filter(|&l| l > BUSY_LOAD) {
            log(format!(
                "warning: load average {load:.2} before the run: other work on this machine \
                 makes the timings noisy"
            ));
        }
    }

    /// "machine; command; date": the caption every chart carries.
    pub fn caption(&self) -> String {
        format!(
            "{}; {}; {}",
            self.machine.describe(),
            self.command,
            self.date
        )
    }

    /// The summary's record of the machine and the command, with `fields` (an object) added.
    pub fn summary(&self, fields: Value) -> Value {
        let mut record = json!({
            "command": self.command,
            "date": self.date,
            "machine": { "cores": self.machine.cores, "cpu": self.machine.cpu },
        });
        if let (Some(record), Value::Object(fields)) = (record.as_object_mut(), fields) {
            record.extend(fields);
        }
        record
    }

    /// The load average at the start and now, as the summaries record it.
    pub fn load_json(&self) -> Value {
        json!({ "before": self.load_before, "after": load_average() })
    }

    /// Writes `text` to `name` in the output folder; returns its path.
    pub fn write(&self, name: &str, text: &str) -> Result<PathBuf> {
        let path = self.out.join(name);
        if let Some(folder) = path.parent() {
            std::fs::create_dir_all(folder)
                .with_context(|| format!("creating {}", folder.display()))?;
        }
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        self.files.borrow_mut().push(path.clone());
        Ok(path)
    }

    /// Writes `value` as pretty JSON to `name` in the output folder; returns its path.
    pub fn write_json(&self, name: &str, value: &Value) -> Result<PathBuf> {
        self.write(name, &(serde_json::to_string_pretty(value)? + "\n"))
    }

    /// Draws `chart` to `stem.svg` and `stem.png` in the output folder; returns both paths.
    pub fn draw(&self, stem: &str, chart: &impl Chart) -> Result<[PathBuf; 2]> {
        let paths = ["svg", "png"].map(|ext| self.out.join(format!("{stem}.{ext}")));
        chart::save(&paths[0], &paths[1], chart)?;
        self.files.borrow_mut().extend(paths.iter().cloned());
        Ok(paths)
    }

    /// The files written so far, in order, as the closing line of a tool lists them.
    pub fn written(&self) -> String {
        let files = self.files.borrow();
        let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
        names.join(", ")
    }

    /// Waits while other processes keep the machine busy, within `--wait-quiet`; `log` tells.
    pub fn wait_quiet(&mut self, log: &dyn Fn(String)) {
        self.quiet.wait(|busy, left| {
            log(format!(
                "other processes keep {busy:.2} cores busy: waiting (up to {:.0} s more)",
                left.as_secs_f64()
            ));
        });
    }

    /// Runs `attempt` (given its index) after waiting for a quiet machine, and again while it
    /// answers that it is worth repeating (other processes disturbed it and it is cheap), at
    /// most `retries` more times; returns every attempt in order. `log` tells of the waits.
    pub fn repeat_while_disturbed<T>(
        &mut self,
        retries: usize,
        log: &dyn Fn(String),
        mut attempt: impl FnMut(usize) -> Result<(T, bool)>,
    ) -> Result<Vec<T>> {
        let mut attempts = Vec::new();
        for k in 0..=retries {
            self.wait_quiet(log);
            let (value, again) = attempt(k)?;
            attempts.push(value);
            if !again || k == retries {
                break;
            }
            if self.quiet.limit.is_zero() {
                // Not waiting for quiet: a moment for the other process's burst to pass.
                std::thread::sleep(Duration::from_millis(500));
            }
        }
        Ok(attempts)
    }
}

/// Runs `f`; returns what it returned and the cores other processes kept busy meanwhile
/// (`None` under half a second: too short to tell).
pub fn busy_during<T>(f: impl FnOnce() -> T) -> (T, Option<f64>) {
    let before = CpuSample::now();
    let value = f();
    let other = before
        .zip(CpuSample::now())
        .and_then(|(a, b)| a.other_cores(&b));
    (value, other)
}

/// A progress bar of `len` steps on stderr with indicatif's `template`, hidden when stderr is
/// not a terminal (print above it with [`log_above`]).
pub fn progress_bar(len: usize, template: &str) -> ProgressBar {
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::new(len as u64)
    } else {
        ProgressBar::hidden()
    };
    let style =
        ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style.progress_chars("=> "));
    bar
}

/// Prints `line` on stderr, above `bar`.
pub fn log_above(bar: &ProgressBar, line: String) {
    if bar.is_hidden() {
        eprintln!("{line}");
    } else {
        bar.println(line);
    }
}

/// Result rows declared as named columns, each a function of a row, written as CSV, as an
/// aligned text table or as a markdown table: the header and the values cannot drift apart.
pub struct Table<'a, T> {
    columns: Vec<Column<'a, T>>,
}

/// One column: its name, its width in a text table (negative: left-aligned; 0: as it comes)
/// and its value.
struct Column<'a, T> {
    name: String,
    width: isize,
    value: Box<dyn Fn(&T) -> String + 'a>,
}

impl<'a, T> Table<'a, T> {
    pub fn new() -> Self {
        Self {
            columns: Vec::new(),
        }
    }

    /// Adds a column.
    pub fn col(self, name: impl Into<String>, value: impl Fn(&T) -> String + 'a) -> Self {
        self.aligned(name, 0, value)
    }

    /// Adds a column of numbers written with `digits` decimals.
    pub fn fixed(self, name: &str, digits: usize, value: impl Fn(&T) -> f64 + 'a) -> Self {
        self.col(name, move |r| fixed(value(r), digits))
    }

    /// Adds a column of numbers written with `digits` decimals, empty where absent.
    pub fn opt_fixed(
        self,
        name: &str,
        digits: usize,
        value: impl Fn(&T) -> Option<f64> + 'a,
    ) -> Self {
        self.col(name, move |r| opt_fixed(value(r), digits))
    }

    /// Adds a column `width` characters wide in the text table (negative: left-aligned).
    pub fn aligned(
        mut self,
        name: impl Into<String>,
        width: isize,
        value: impl Fn(&T) -> String + 'a,
    ) -> Self {
        self.columns.push(Column {
            name: name.into(),
            width,
            value: Box::new(value),
        });
        self
    }

    /// The rows as CSV, the header first (values are written as the columns give them).
    pub fn csv<'r>(&self, rows: impl IntoIterator<Item = &'r T>) -> String
    where
        T: 'r,
    {
        self.lines(rows, ",", |_, text| text, false)
    }

    /// The rows as a text table, the header first, columns padded to their widths.
    pub fn text<'r>(&self, rows: impl IntoIterator<Item = &'r T>) -> String
    where
        T: 'r,
    {
        let pad = |width: isize, text: String| match width {
            w if w < 0 => format!("{text:<w$}", w = w.unsigned_abs()),
            w => format!("{text:>w$}", w = w as usize),
        };
        self.lines(rows, " ", pad, true)
    }

    /// The rows as a markdown table: the header, its rule, then the rows.
    pub fn markdown<'r>(&self, rows: impl IntoIterator<Item = &'r T>) -> String
    where
        T: 'r,
    {
        let rule = vec!["---"; self.columns.len()].join("|");
        let cells = self.lines(rows, " | ", |_, text| text, false);
        let mut lines: Vec<String> = cells.lines().map(|l| format!("| {l} |\n")).collect();
        lines.insert(1, format!("|{rule}|\n"));
        lines.concat()
    }

    fn lines<'r>(
        &self,
        rows: impl IntoIterator<Item = &'r T>,
        separator: &str,
        pad: impl Fn(isize, String) -> String,
        trim: bool,
    ) -> String
    where
        T: 'r,
    {
        let line = |cell: &dyn Fn(&Column<'a, T>) -> String| {
            let cells: Vec<String> = self.columns.iter().map(|c| pad(c.width, cell(c))).collect();
            let line = cells.join(separator);
            // A text table's last column needs no padding; a CSV's values are kept as they are.
            (if trim { line.trim_end() } else { &line }).to_owned() + "\n"
        };
        let mut s = line(&|c| c.name.clone());
        for row in rows {
            s += &line(&|c| (c.value)(row));
        }
        s
    }
}

/// Quotes a CSV field that needs it (commas, quotes, newlines).
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// `v` with `digits` decimals.
pub fn fixed(v: f64, digits: usize) -> String {
    format!("{v:.digits$}")
}

/// `v` with `digits` decimals, empty when absent.
pub fn opt_fixed(v: Option<f64>, digits: usize) -> String {
    v.map(|v| fixed(v, digits)).unwrap_or_default()
}

/// `v` as it displays, empty when absent.
pub fn opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// `v` rounded to `digits` decimals (for JSON).
pub fn round(v: f64, digits: i32) -> f64 {
    let scale = 10f64.powi(digits);
    (v * scale).round() / scale
}

/// The median of `values` (sorted in place); NaN for none.
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// `value` if it is finite and positive; otherwise the error "`flag` must be positive".
pub fn positive<T: Copy + Display + Into<f64>>(flag: &str, value: T) -> Result<T> {
    let v: f64 = value.into();
    anyhow::ensure!(
        v.is_finite() && v > 0.0,
        "{flag} must be positive, got {value}"
    );
    Ok(value)
}

/// A tool's flags as clap parses `args` (for tests).
#[cfg(test)]
pub fn parse_args<A: clap::Args + clap::FromArgMatches>(args: &[&str]) -> A {
    let command = A::augment_args(clap::Command::new("xtask"));
    let matches = command.get_matches_from(std::iter::once("xtask").chain(args.iter().copied()));
    A::from_arg_matches(&matches).expect("flags parse")
}

/// The items in order, repeats dropped (a flag given `a,b,a` runs `a,b`).
pub fn dedup<T: PartialEq + Copy>(items: &[T]) -> Vec<T> {
    let firsts = items
        .iter()
        .enumerate()
        .filter(|&(i, x)| !items[..i].contains(x));
    firsts.map(|(_, &x)| x).collect()
}

/// Which spacing [`spacing_for`] keeps among those that give the same particle count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpacingTies {
    /// The smallest (bench-sweep's choice since its first results).
    Smallest,
    /// The one nearest the guess, so that the scene's round spacing (0.1, 0.05) wins.
    NearestGuess,
}

/// The spacing whose particle count is closest to `target`, and that count: counts grow as
/// (s0/s)³ from the scene's own spacing s0, rounded per block axis, so the guess from that
/// law is tried and up to 6 % either side of it.
pub fn spacing_for(scene: &LoadedScene, target: u64, ties: SpacingTies) -> Result<(f32, u64)> {
    let base_spacing = scene.spacing(&Overrides::default());
    let base_count = scene.particle_count(&Overrides::default())?;
    let guess = base_spacing * (base_count as f32 / target as f32).cbrt();
    let mut tries: Vec<i32> = (-6..=6).collect();
    if ties == SpacingTies::NearestGuess {
        tries.sort_by_key(|k| (k.abs(), *k));
    }
    let error = |count: u64| (count as f64 / target as f64).ln().abs();
    let mut best: Option<(f32, u64)> = None;
    for k in tries {
        let spacing = guess * (1.0 + 0.01 * k as f32);
        let count = scene.particle_count(&overrides(spacing, None))?;
        if best.is_none_or(|(_, c)| error(count) < error(c)) {
            best = Some((spacing, count));
        }
    }
    best.context("no spacing tried")
}

/// Kinetic + potential energy after a step.
pub fn energy(stats: &StepStats) -> f64 {
    stats.kinetic_energy + stats.potential_energy
}

/// The rise of `energy` over `initial`, relative to it.
pub fn energy_gain(initial: f64, energy: f64) -> f64 {
    (energy - initial) / initial.abs().max(f64::MIN_POSITIVE)
}

/// What the steps of a run that succeeded add up to.
#[derive(Clone, Copy, Debug, Default)]
pub struct Tally {
    initial_energy: f64,
    /// Steps that returned `Ok`.
    pub steps: u64,
    density_error_sum: f64,
    /// Largest per-step mean compression.
    pub density_error_peak: f32,
    /// Largest speed.
    pub max_speed: f32,
    iterations: f64,
    /// Largest rise of kinetic + potential energy over its initial value, relative to it.
    pub energy_gain: f64,
}

impl Tally {
    /// Nothing counted yet; the energy is measured from `sim`'s present state.
    pub fn new(sim: &Simulation) -> Self {
        Self {
            initial_energy: energy(sim.last_stats()),
            ..Self::default()
        }
    }

    /// Counts a step that succeeded.
    pub fn add(&mut self, s: &StepStats) {
        self.steps += 1;
        self.density_error_sum += f64::from(s.density_error_mean);
        self.density_error_peak = self.density_error_peak.max(s.density_error_mean);
        self.max_speed = self.max_speed.max(s.max_speed);
        self.iterations += f64::from(s.solver_iterations);
        self.energy_gain = self
            .energy_gain
            .max(energy_gain(self.initial_energy, energy(s)));
    }

    /// Mean over the steps of the mean compression (`StepStats::density_error_mean`); 0 for
    /// none.
    pub fn mean_density_error(&self) -> f64 {
        self.density_error_sum / self.steps.max(1) as f64
    }

    /// Mean pressure-solver iterations per step; 0 for none.
    pub fn mean_iterations(&self) -> f64 {
        self.iterations / self.steps.max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_write_the_header_and_every_row_in_column_order() {
        let rows = [(1, 0.5), (22, 0.25)];
        let table = Table::<(i32, f64)>::new()
            .aligned("n", 3, |r| r.0.to_string())
            .aligned("name", -6, |r| format!("r{}", r.0))
            .aligned("x", 5, |r| fixed(r.1, 2));
        assert_eq!(table.csv(&rows), "n,name,x\n1,r1,0.50\n22,r22,0.25\n");
        assert_eq!(
            table.text(&rows),
            "  n name       x\n  1 r1      0.50\n 22 r22     0.25\n"
        );
    }

    #[test]
    fn csv_quoting_medians_dedup_and_number_formats() {
        assert_eq!(csv_field("plain"), "plain");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
        assert_eq!(dedup(&[2, 1, 2, 3, 1]), [2, 1, 3]);
        assert_eq!(opt_fixed(Some(1.0 / 3.0), 2), "0.33");
        assert_eq!(opt_fixed(None, 2), "");
        assert_eq!(opt(Some(0.05f32)), "0.05");
        assert_eq!(round(1.23456, 3), 1.235);
    }

    #[test]
    fn disturbed_attempts_are_repeated_up_to_the_limit() {
        let mut session = Session::start(Some(&std::env::temp_dir()), "", -1.0).unwrap();
        // The wait is spent (no waits) and its limit is not zero (no pauses between attempts).
        session.quiet.limit = Duration::from_secs(1);
        session.quiet.waited = session.quiet.limit;
        let all = session
            .repeat_while_disturbed(2, &|_| {}, |k| Ok((k, true)))
            .unwrap();
        assert_eq!(all, [0, 1, 2]);
        let once = session
            .repeat_while_disturbed(2, &|_| {}, |k| Ok((k, false)))
            .unwrap();
        assert_eq!(once, [0]);
    }

    #[test]
    fn both_tie_rules_hit_the_target_and_nearest_keeps_the_round_spacing() {
        let scene = load_scene(&workspace_root(), "scenes/dam_break.ron").unwrap();
        let (nearest, count) = spacing_for(&scene, 8_000, SpacingTies::NearestGuess).unwrap();
        assert_eq!(count, 8_000);
        assert!((nearest - 0.05).abs() < 1e-6, "{nearest}");
        let (smallest, count) = spacing_for(&scene, 8_000, SpacingTies::Smallest).unwrap();
        assert_eq!(count, 8_000);
        assert!(smallest <= nearest);
    }
}
