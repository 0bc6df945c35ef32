//! `sph view`: the simulation live in a web page, or a written series played back.
//!
//! One process serves a page (embedded: HTML, hand-written WebGL2, the font) on
//! 127.0.0.1 and streams frames (see [`FrameHeader`]) over a WebSocket. Live, the solver runs flat out on the
//! rayon pool in its own thread and publishes its state at most `--fps` times a second (a copy
//! of four arrays); each browser tab has a thread of its own that sends the newest published
//! state when the page asks for one (`ready`, sent after it drew the last), so a slow browser
//! skips states instead of queueing them and never holds up the solver. Playback serves the
//! frame the page asks for (`seek`).

mod frame;
mod server;

pub use frame::{BLEW_UP, FINISHED, Field, FrameHeader, HEADER_BYTES, PAUSED, RawFrame};

use crate::render::Source;
use anyhow::{Context, Result, bail};
use sph_solver::Simulation;
use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener};
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// Arguments of `sph view`.
#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    /// A scene (.ron file or bundled name) to simulate live, or the output of a run to play
    /// back (a directory with series.pvd or frame_*.csv, or a .pvd file).
    pub source: String,
    /// Port to serve on (0 picks a free one; the URL is printed).
    #[arg(long, default_value_t = 8000)]
    pub port: u16,
    /// Address to serve on. Anything but loopback lets every machine that reaches this one
    /// watch and control the simulation.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// Open the page in the default browser.
    #[arg(long)]
    pub open: bool,
    /// Most frames per second sent to a page (the solver runs flat out regardless).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f32,
    /// Live: how long, how fine, with which solver and how many threads (as for `sph run`).
    #[command(flatten)]
    pub simulation: crate::SimulationArgs,
    /// Live: start paused.
    #[arg(long)]
    pub paused: bool,
    /// Live: stop serving and exit when the run reaches its end (scripts and benchmarks),
    /// printing its steps per second.
    #[arg(long)]
    pub exit_at_end: bool,
}

/// What the page is told when it connects (the `hello` message).
#[derive(Clone, Debug, serde::Serialize)]
pub(crate) struct Hello {
    #[serde(rename = "type")]
    kind: &'static str,
    /// `"live"` or `"playback"`.
    mode: &'static str,
    scene: String,
    particles: usize,
    /// Drawn radius of a particle (m): half the spacing.
    radius: f32,
    /// The box to frame and outline: the container, or the first frame's particles.
    domain_min: [f32; 3],
    domain_max: [f32; 3],
    /// Frames of the series (playback; 0 live).
    frames: usize,
    method: String,
}

/// What the simulation (or the series) and the connections share.
pub(crate) struct Shared {
    pub(crate) hello: Hello,
    /// The newest published state (live), and its number.
    latest: Mutex<(u64, Option<Arc<RawFrame>>)>,
    published: Condvar,
    /// A line for the page's status bar (a blow-up, the end of the run), and its number.
    status: Mutex<(u64, String)>,
    /// Set to stop everything (Ctrl-C, `--exit-at-end`).
    pub(crate) stop: AtomicBool,
    /// Commands from the pages to the live simulation.
    pub(crate) controls: std::sync::mpsc::Sender<Control>,
    /// The series played back (empty live).
    pub(crate) series: Vec<Source>,
    /// Bytes sent to pages, for the closing line.
    pub(crate) bytes_sent: AtomicU64,
    /// Open pages: with none the solver publishes nothing.
    pub(crate) pages: AtomicUsize,
}

impl Shared {
    fn publish(&self, frame: RawFrame) {
        let mut latest = self.latest.lock().unwrap_or_else(|e| e.into_inner());
        latest.0 += 1;
        latest.1 = Some(Arc::new(frame));
        self.published.notify_all();
    }

    /// The newest state if it is newer than number `seen`, waiting up to `wait` for one.
    pub(crate) fn newer_than(&self, seen: u64, wait: Duration) -> Option<(u64, Arc<RawFrame>)> {
        let latest = self.latest.lock().unwrap_or_else(|e| e.into_inner());
        let (latest, _) = self
            .published
            .wait_timeout_while(latest, wait, |l| l.0 <= seen)
            .unwrap_or_else(|e| e.into_inner());
        match &latest.1 {
            Some(frame) if latest.0 > seen => Some((latest.0, frame.clone())),
            _ => None,
        }
    }

    fn set_status(&self, text: String) {
        let mut status = self.status.lock().unwrap_or_else(|e| e.into_inner());
        status.0 += 1;
        status.1 = text;
    }

    /// The status line if it changed since number `seen`.
    pub(crate) fn status_after(&self, seen: u64) -> Option<(u64, String)> {
        let status = self.status.lock().unwrap_or_else(|e| e.into_inner());
        (status.0 > seen).then(|| (status.0, status.1.clone()))
    }
}

/// A page's command to the live simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Control {
    Pause,
    Resume,
    Step,
    Restart,
}

pub(crate) fn view(args: &ViewArgs) -> Result<ExitCode> {
    crate::run::catch_interrupts();
    if !(args.fps.is_finite() && args.fps > 0.0) {
        bail!("--fps must be positive, got {}", args.fps);
    }
    let path = Path::new(&args.source);
    let is_series = path.is_dir() || path.extension().is_some_and(|e| e == "pvd");
    let (controls, commands) = std::sync::mpsc::channel();
    let (shared, live) = if is_series {
        let s = &args.simulation;
        if s.steps.is_some() || s.duration.is_some() || s.spacing.is_some() {
            bail!("--steps, --duration and --spacing are for a live scene, not a series");
        }
        (playback(path, controls)?, None)
    } else {
        let (shared, live) = live(args, controls)?;
        (shared, Some(live))
    };
    let address = SocketAddr::new(args.bind, args.port);
    let listener = TcpListener::bind(address).map_err(|e| match e.kind() {
        std::io::ErrorKind::AddrInUse => anyhow::anyhow!(
            "port {} on {} is in use: choose another with --port (--port 0 picks a free one)",
            args.port,
            args.bind
        ),
        _ => anyhow::anyhow!("cannot serve on {address}: {e}"),
    })?;
    let bound = listener.local_addr().context("the server has no address")?;
    if !args.bind.is_loopback() {
        eprintln!(
            "warning: serving on {bound}: anyone who can reach this machine can watch and control the simulation"
        );
    }
    let host = if args.bind.is_unspecified() {
        SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), bound.port())
    } else {
        bound
    };
    let url = format!("http://{host}/");
    println!(
        "sph view: {url}  ({} {}, {} particles; Ctrl-C stops)",
        shared.hello.mode, shared.hello.scene, shared.hello.particles
    );
    use std::io::Write;
    let _ = std::io::stdout().flush();
    if args.open {
        open_browser(&url);
    }
    let shared = Arc::new(shared);
    let simulation = live.map(|live| {
        let shared = shared.clone();
        std::thread::Builder::new()
            .name("sph-view-solver".into())
            .spawn(move || live.run(&shared, commands))
    });
    let simulation = match simulation {
        Some(spawned) => Some(spawned.context("cannot start the solver thread")?),
        None => None,
    };
    server::serve(listener, shared.clone())?;
    shared.stop.store(true, Ordering::SeqCst);
    let outcome = match simulation {
        Some(handle) => handle
            .join()
            .map_err(|_| anyhow::anyhow!("the solver thread panicked"))??,
        None => Outcome::Served,
    };
    let sent = shared.bytes_sent.load(Ordering::Relaxed) as f64 / 1e6;
    let interrupted = crate::run::interrupted();
    match outcome {
        Outcome::Served => println!("sph view: stopped ({sent:.1} MB sent to pages)"),
        Outcome::Ran {
            steps,
            seconds,
            blew_up,
        } => {
            println!(
                "sph view: {steps} steps in {seconds:.2} s ({:.1} steps/s, frames published included), {sent:.1} MB sent to pages",
                steps as f64 / seconds.max(1e-9)
            );
            if let Some(message) = blew_up
                && !interrupted
            {
                eprintln!("error: {message}");
                return Ok(ExitCode::from(3));
            }
        }
    }
    Ok(if interrupted {
        ExitCode::from(130)
    } else {
        ExitCode::SUCCESS
    })
}

/// How the live simulation ended.
enum Outcome {
    /// Playback: nothing simulated.
    Served,
    /// Steps taken since the last (re)start, wall seconds spent in them (publishing frames to
    /// the pages included, pauses excluded), and a blow-up.
    Ran {
        steps: u64,
        seconds: f64,
        blew_up: Option<String>,
    },
}

fn open_browser(url: &str) {
    let opener = if cfg!(target_os = "macos") {
        "open"
    } else if cfg!(windows) {
        "explorer"
    } else {
        "xdg-open"
    };
    match std::process::Command::new(opener)
        .arg(url)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
    {
        Ok(_) => {}
        Err(e) => eprintln!("note: cannot open a browser ({opener}: {e}); open {url} by hand"),
    }
}

fn shared(hello: Hello, controls: std::sync::mpsc::Sender<Control>, series: Vec<Source>) -> Shared {
    Shared {
        hello,
        latest: Mutex::new((0, None)),
        published: Condvar::new(),
        status: Mutex::new((0, String::new())),
        stop: AtomicBool::new(false),
        controls,
        series,
        bytes_sent: AtomicU64::new(0),
        pages: AtomicUsize::new(0),
    }
}

fn playback(path: &Path, controls: std::sync::mpsc::Sender<Control>) -> Result<Shared> {
    let (series, dir) = crate::render::discover(path)?;
    let first = series[0]
        .read()
        .with_context(|| format!("cannot read the first frame of {}", dir.display()))?;
    let radius = crate::mesh::particle_spacing(&first.positions).unwrap_or(0.01) * 0.5;
    let (lo, hi) = frame::bounds(&first.positions);
    let hello = Hello {
        kind: "hello",
        mode: "playback",
        scene: dir.display().to_string(),
        particles: first.len(),
        radius,
        domain_min: lo.to_array(),
        domain_max: hi.to_array(),
        frames: series.len(),
        method: String::new(),
    };
    Ok(shared(hello, controls, series))
}

/// The frame `index` of a series played back, as the page reads it.
pub(crate) fn playback_frame(shared: &Shared, index: usize) -> Result<RawFrame> {
    let source = shared
        .series
        .get(index)
        .with_context(|| format!("there is no frame {index}"))?;
    let owned = source
        .read()
        .with_context(|| format!("cannot read {}", source.path.display()))?;
    let mut frame = RawFrame::new(
        source.time.unwrap_or(index as f64),
        index as u64,
        &owned.positions,
        &owned.velocities,
        &owned.densities,
        &owned.pressures,
    );
    frame.frame = index as u32;
    frame.frames = shared.series.len() as u32;
    Ok(frame)
}

/// The live simulation: its set-up (to restart from), its end and its cadence.
struct Live {
    setup: sph_scenes::Setup,
    /// The simulation to start with (built before serving, so that a scene that cannot be
    /// simulated fails first); restarts build a new one from `setup`.
    first: Option<Simulation>,
    end: End,
    pool: rayon::ThreadPool,
    frame_interval: Duration,
    paused: bool,
    exit_at_end: bool,
}

#[derive(Clone, Copy)]
enum End {
    Steps(u64),
    Time(f64),
}

fn live(args: &ViewArgs, controls: std::sync::mpsc::Sender<Control>) -> Result<(Shared, Live)> {
    let loaded = crate::load_scene(&args.source)?;
    let setup = args.simulation.build(&loaded)?;
    let end = match (args.simulation.steps, args.simulation.duration) {
        (Some(n), _) => End::Steps(n),
        (None, Some(d)) if d.is_finite() && d > 0.0 => End::Time(d),
        (None, Some(d)) => bail!("--duration must be positive and finite, got {d}"),
        (None, None) => End::Time(setup.duration),
    };
    let pool = crate::run::pool(args.simulation.threads())?;
    let (lo, hi) = match &setup.config.container {
        Some(c) => (c.min, c.max),
        None => frame::bounds(&setup.positions),
    };
    let hello = Hello {
        kind: "hello",
        mode: "live",
        scene: setup.name.clone(),
        particles: setup.positions.len(),
        radius: 0.5 * setup.spacing,
        domain_min: lo.to_array(),
        domain_max: hi.to_array(),
        frames: 0,
        method: setup.config.method.name().to_owned(),
    };
    let mut live = Live {
        setup,
        first: None,
        end,
        pool,
        frame_interval: Duration::from_secs_f32(1.0 / args.fps),
        paused: args.paused,
        exit_at_end: args.exit_at_end,
    };
    live.first = Some(live.start()?);
    Ok((shared(hello, controls, Vec::new()), live))
}

impl Live {
    /// A new simulation from the set-up, built on the solver's pool, and settled when the scene
    /// settles before its start (a WCSPH tank by default), so that the first picture is the
    /// state the run starts from.
    fn start(&self) -> Result<Simulation> {
        let s = &self.setup;
        let mut simulation = self
            .pool
            .install(|| {
                Simulation::new(s.config.clone(), s.positions.clone(), s.velocities.clone())
            })
            .with_context(|| format!("scene `{}` cannot be simulated", s.name))?;
        self.pool
            .install(|| simulation.settle_before_start())
            .with_context(|| format!("scene `{}` blew up while settling before t = 0", s.name))?;
        Ok(simulation)
    }

    fn finished(&self, simulation: &Simulation) -> bool {
        match self.end {
            End::Steps(n) => simulation.steps() >= n,
            // Half a step of slack: the last step lands on the duration up to rounding.
            End::Time(t) => simulation.time() + 0.5 * simulation.config().time_step as f64 >= t,
        }
    }

    /// The step loop: steps flat out unless paused, publishes at most every frame interval.
    fn run(mut self, shared: &Shared, commands: Receiver<Control>) -> Result<Outcome> {
        let mut simulation = match self.first.take() {
            Some(simulation) => simulation,
            None => self.start()?,
        };
        let mut blew_up: Option<String> = None;
        let mut solving = Duration::ZERO;
        let mut last_publish: Option<Instant> = None;
        let mut steps_at_publish = 0;
        let mut rate = 0.0f32;
        let mut announced_end = false;
        loop {
            if shared.stop.load(Ordering::SeqCst) || crate::run::interrupted() {
                break;
            }
            let iteration = Instant::now();
            let mut stepped = false;
            let mut single = false;
            let mut restarted = false;
            let mut apply = |control: Control, this: &mut Live| match control {
                Control::Pause => this.paused = true,
                Control::Resume => this.paused = false,
                Control::Step => {
                    this.paused = true;
                    single = true;
                }
                Control::Restart => restarted = true,
            };
            let done = blew_up.is_some() || self.finished(&simulation);
            if self.paused || done {
                match commands.recv_timeout(Duration::from_millis(50)) {
                    Ok(control) => apply(control, &mut self),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => break,
                }
            }
            while let Ok(control) = commands.try_recv() {
                apply(control, &mut self);
            }
            let mut publish_now = single;
            if restarted {
                simulation = self.start()?;
                blew_up = None;
                solving = Duration::ZERO;
                steps_at_publish = 0;
                announced_end = false;
                shared.set_status("restarted".into());
                publish_now = true;
            }
            let done = blew_up.is_some() || self.finished(&simulation);
            if !done && (!self.paused || single) {
                stepped = true;
                if let Err(e) = self.pool.install(|| simulation.step()) {
                    let message = format!("the simulation blew up: {e}");
                    eprintln!("sph view: {message}");
                    shared.set_status(message.clone());
                    blew_up = Some(message);
                    publish_now = true;
                }
            }
            let done = blew_up.is_some() || self.finished(&simulation);
            if done && blew_up.is_none() && !announced_end {
                announced_end = true;
                shared.set_status(format!(
                    "finished at t = {:.3} s after {} steps",
                    simulation.time(),
                    simulation.steps()
                ));
                publish_now = true;
            }
            let watched = shared.pages.load(Ordering::SeqCst) > 0;
            if watched
                && (publish_now || last_publish.is_none_or(|t| t.elapsed() >= self.frame_interval))
            {
                if let Some(at) = last_publish {
                    let seconds = at.elapsed().as_secs_f32();
                    let taken = simulation.steps().saturating_sub(steps_at_publish) as f32;
                    if seconds > 0.0 && (taken > 0.0 || !self.paused) {
                        rate = taken / seconds;
                    }
                }
                last_publish = Some(Instant::now());
                steps_at_publish = simulation.steps();
                let p = simulation.particles();
                let mut frame = RawFrame::new(
                    simulation.time(),
                    simulation.steps(),
                    &p.positions,
                    &p.velocities,
                    &p.densities,
                    &p.pressures,
                );
                frame.steps_per_s = rate;
                frame.flags = (self.paused as u32 * PAUSED)
                    | ((done && blew_up.is_none()) as u32 * FINISHED)
                    | (blew_up.is_some() as u32 * BLEW_UP);
                shared.publish(frame);
            }
            if stepped {
                // The step and the publishing after it: what the page costs the solver shows.
                solving += iteration.elapsed();
            }
            if done && self.exit_at_end {
                shared.stop.store(true, Ordering::SeqCst);
                break;
            }
        }
        Ok(Outcome::Ran {
            steps: simulation.steps(),
            seconds: solving.as_secs_f64(),
            blew_up,
        })
    }
}
