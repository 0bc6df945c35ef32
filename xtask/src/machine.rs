//! What machine a measurement ran on, for captions and reports.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

#[derive(Clone, Debug)]
pub struct Machine {
    /// Hardware threads available to this process.
    pub cores: usize,
    /// CPU model from `/proc/cpuinfo`, when readable.
    pub cpu: Option<String>,
}

impl Machine {
    pub fn probe() -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| {
                text.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_owned())
                    .filter(|v| !v.is_empty())
            });
        Self { cores, cpu }
    }

    /// One line: "2 cores, AMD EPYC".
    pub fn describe(&self) -> String {
        let plural = if self.cores == 1 { "" } else { "s" };
        let cores = format!("{} core{plural}", self.cores);
        match &self.cpu {
            Some(cpu) => format!("{cores}, {cpu}"),
            None => cores,
        }
    }
}

/// The one-minute load average from `/proc/loadavg`, when readable: other work on the machine
/// makes timings noisy and multi-threaded ones meaningless.
pub fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// CPU time counters, to tell how much of the machine other processes used over an interval.
#[derive(Clone, Copy, Debug)]
pub struct CpuSample {
    /// Busy clock ticks of all CPUs (`/proc/stat`).
    busy: u64,
    /// Clock ticks used by this process (`/proc/self/stat`, user + system).
    own: u64,
    /// Clock ticks of this process's waited-for children (`cutime + cstime`).
    children: u64,
    at: Instant,
}

impl CpuSample {
    /// Reads the counters now; `None` where `/proc` is not readable.
    pub fn now() -> Option<Self> {
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        let fields: Vec<u64> = stat
            .lines()
            .next()?
            .split_whitespace()
            .skip(1)
            .map(|f| f.parse().unwrap_or(0))
            .collect();
        let total: u64 = fields.iter().take(8).sum();
        let idle = fields.get(3).copied().unwrap_or(0) + fields.get(4).copied().unwrap_or(0);
        let own = std::fs::read_to_string("/proc/self/stat").ok()?;
        // Fields after the command name (which may contain spaces) start at field 3.
        let after = own.rsplit_once(')')?.1;
        let mut rest = after.split_whitespace().skip(11);
        let mut tick = || rest.next()?.parse::<u64>().ok();
        let (utime, stime, cutime, cstime) = (tick()?, tick()?, tick()?, tick()?);
        Some(Self {
            busy: total - idle,
            own: utime + stime,
            children: cutime + cstime,
            at: Instant::now(),
        })
    }

    /// Cores the children waited for between `self` and `later` kept busy over `seconds`.
    pub fn children_cores(&self, later: &Self, seconds: f64) -> f64 {
        later.children.saturating_sub(self.children) as f64 / (seconds * 100.0)
    }

    /// Cores kept busy by other processes between `self` and `later`, on average; `None` for
    /// intervals under half a second, where the kernel's 100 Hz tick accounting is too coarse.
    pub fn other_cores(&self, later: &Self) -> Option<f64> {
        let ticks = later.at.duration_since(self.at).as_secs_f64() * 100.0;
        if ticks < 50.0 {
            return None;
        }
        let other =
            later.busy.saturating_sub(self.busy) as f64 - later.own.saturating_sub(self.own) as f64;
        Some((other / ticks).max(0.0))
    }
}

/// A run timed while other processes kept more than this many cores busy counts as disturbed
/// (on 2 cores, one busy process halves a 2-thread run); `--wait-quiet` waits while they do.
pub const BUSY_CORES: f64 = 0.3;

/// Waiting for other processes to leave the machine alone (`--wait-quiet`), up to a limit in
/// all; what was waited is kept, to be reported and left out of time budgets.
#[derive(Clone, Debug)]
pub struct Quiet {
    /// The most to wait in all.
    pub limit: Duration,
    /// Time spent waiting so far.
    pub waited: Duration,
}

impl Quiet {
    /// Waits at most `limit_s` seconds in all (`--wait-quiet S`; negative: not at all).
    pub fn new(limit_s: f64) -> Self {
        Self {
            limit: Duration::from_secs_f64(limit_s.max(0.0)),
            waited: Duration::ZERO,
        }
    }

    /// Waits while other processes keep more than [`BUSY_CORES`] busy, within the limit;
    /// `tell(busy, left)` is called once when it starts waiting, with the cores other processes
    /// keep busy and the time left to wait.
    pub fn wait(&mut self, tell: impl FnOnce(f64, Duration)) {
        if self.waited >= self.limit {
            return;
        }
        let start = Instant::now();
        let mut tell = Some(tell);
        while let Some(a) = CpuSample::now() {
            std::thread::sleep(Duration::from_millis(600));
            let Some(busy) = CpuSample::now().and_then(|b| a.other_cores(&b)) else {
                break;
            };
            if busy <= BUSY_CORES || self.waited + start.elapsed() >= self.limit {
                break;
            }
            if let Some(tell) = tell.take() {
                tell(busy, self.limit - self.waited - start.elapsed());
            }
            std::thread::sleep(Duration::from_secs(2));
        }
        self.waited += start.elapsed();
    }
}

/// Today's date in UTC as `YYYY-MM-DD`.
pub fn today_utc() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (y, m, d) = civil_from_days((secs / 86_400) as i64);
    format!("{y:04}-{m:02}-{d:02}")
}

/// Gregorian date of a day count since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::civil_from_days;

    #[test]
    fn known_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(19_782), (2024, 2, 29));
        assert_eq!(civil_from_days(20_000), (2024, 10, 4));
    }
}
