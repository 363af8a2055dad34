//! How far a job has come, and who is told.
//!
//! The runner's workers feed a [`Feed`] (trials done, replications
//! finished); the feed tells one [`Observer`] the job's [`Status`] at most
//! every [`TICK`], from whichever worker fed it, and never makes a worker
//! wait for it. [`stderr`] picks the observer of the command line: a bar on
//! a terminal ([`Bar`]), otherwise one line every 30 s ([`Lines`]; the
//! interval is the environment variable [`EVERY_VAR`]). A binding (e.g. a
//! Python callback) implements [`Observer`] itself. Progress never changes
//! a result.

use crate::error::{Error, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The least time between two calls of a feed's observer.
pub const TICK: Duration = Duration::from_millis(100);

/// The environment variable giving the seconds between two progress lines
/// when stderr is not a terminal (default: 30; 0: no lines).
pub const EVERY_VAR: &str = "IMSIM_PROGRESS_EVERY";

/// The seconds between two progress lines when [`EVERY_VAR`] is not set.
pub const DEFAULT_EVERY_SECS: u64 = 30;

/// A job's progress at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Status {
    /// Replications finished.
    pub replications: u64,
    /// Replications of the job.
    pub total_replications: u64,
    /// Training trials done (those a resume took from checkpoints too).
    pub trials: u64,
    /// Training trials of the job.
    pub total_trials: u64,
    /// Training trials per second of this process's work so far, rounded down.
    pub rate: u64,
    /// The time left at that rate (none before any trial was made here).
    pub eta: Option<Duration>,
    /// Time since the feed was made.
    pub elapsed: Duration,
}

/// Who is told a job's progress (a bar, lines, a binding's callback).
pub trait Observer: Send + Sync {
    /// The job's progress now; called at most every [`TICK`], never by two
    /// threads at once.
    fn update(&self, status: &Status);
    /// The job's progress at its end (or interruption), once.
    fn finish(&self, status: &Status);
}

/// What the workers feed: counts (atomic, so any thread may feed) and the
/// observer told of them.
pub struct Feed {
    total_replications: u64,
    total_trials: u64,
    replications: AtomicU64,
    trials: AtomicU64,
    /// Trials taken from checkpoints: done, but not by this process.
    resumed: AtomicU64,
    start: Instant,
    /// When the observer was last told (`None`: being told now, or never).
    told: Mutex<Option<Instant>>,
    observer: Arc<dyn Observer>,
}

impl Feed {
    /// A feed of a job of `replications` replications and `trials` training
    /// trials in all, telling `observer`.
    pub fn new(replications: u64, trials: u64, observer: Arc<dyn Observer>) -> Self {
        Self {
            total_replications: replications,
            total_trials: trials,
            replications: AtomicU64::new(0),
            trials: AtomicU64::new(0),
            resumed: AtomicU64::new(0),
            start: Instant::now(),
            told: Mutex::new(None),
            observer,
        }
    }

    /// A feed nobody observes (a test's, a bench's).
    pub fn quiet() -> Self {
        Self::new(0, 0, Arc::new(Quiet))
    }

    /// `trials` more training trials done and `replications` more
    /// replications finished (from any thread).
    pub fn add(&self, trials: u64, replications: u64) {
        self.trials.fetch_add(trials, Ordering::Relaxed);
        self.replications.fetch_add(replications, Ordering::Relaxed);
        self.tell();
    }

    /// What a group resumed from its checkpoint had done: counted as done,
    /// not in the rate.
    pub fn resumed(&self, trials: u64, replications: u64) {
        self.resumed.fetch_add(trials, Ordering::Relaxed);
        self.add(trials, replications);
    }

    /// The job's progress now.
    pub fn status(&self) -> Status {
        let trials = self.trials.load(Ordering::Relaxed);
        let fresh = trials.saturating_sub(self.resumed.load(Ordering::Relaxed));
        let elapsed = self.start.elapsed();
        let rate = (fresh as f64 / elapsed.as_secs_f64().max(1e-9)) as u64;
        let left = self.total_trials.saturating_sub(trials);
        let eta =
            (fresh > 0).then(|| Duration::from_secs_f64(left as f64 * elapsed.as_secs_f64() / fresh as f64));
        Status {
            replications: self.replications.load(Ordering::Relaxed),
            total_replications: self.total_replications,
            trials,
            total_trials: self.total_trials,
            rate,
            eta,
            elapsed,
        }
    }

    /// Tells the observer the job's end.
    pub fn finish(&self) {
        if let Ok(_told) = self.told.lock() {
            self.observer.finish(&self.status());
        }
    }

    /// Tells the observer, unless it was told less than [`TICK`] ago or
    /// another thread is telling it now.
    fn tell(&self) {
        let Ok(mut told) = self.told.try_lock() else { return };
        let now = Instant::now();
        if told.is_some_and(|t| now.duration_since(t) < TICK) {
            return;
        }
        *told = Some(now);
        self.observer.update(&self.status());
    }
}

/// The observer that is told nothing.
pub struct Quiet;

impl Observer for Quiet {
    fn update(&self, _: &Status) {}
    fn finish(&self, _: &Status) {}
}

/// `n` with commas between groups of three digits (`1,234,567`).
pub fn grouped(n: u64) -> String {
    let digits = n.to_string();
    let mut s = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            s.push(',');
        }
        s.push(c);
    }
    s
}

/// A duration in whole seconds, as `1h 02m 03s`, `4m 05s` or `6s`.
fn clock(d: Duration) -> String {
    let s = d.as_secs();
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}m {s:02}s"),
        (h, m, s) => format!("{h}h {m:02}m {s:02}s"),
    }
}

/// The progress of `status` in words: replications and trials done of
/// their totals, the integer rate and the time left.
pub fn describe(status: &Status) -> String {
    let eta = status.eta.map_or_else(|| "?".to_string(), clock);
    format!(
        "{}/{} replications, {}/{} trials, {} trials/s, eta {eta}",
        grouped(status.replications),
        grouped(status.total_replications),
        grouped(status.trials),
        grouped(status.total_trials),
        grouped(status.rate),
    )
}

/// The terminal's bar: the share of trials done, then [`describe`].
pub struct Bar(ProgressBar);

impl Bar {
    /// A bar labelled `label` (e.g. the condition), drawn on stderr.
    pub fn new(label: &str) -> Self {
        let bar = ProgressBar::new(1);
        if let Ok(style) = ProgressStyle::with_template("{prefix} {bar:30} {msg}") {
            bar.set_style(style);
        }
        bar.set_prefix(label.to_string());
        Self(bar)
    }
}

impl Observer for Bar {
    fn update(&self, status: &Status) {
        self.0.set_length(status.total_trials.max(1));
        self.0.set_position(status.trials);
        self.0.set_message(describe(status));
    }

    fn finish(&self, _: &Status) {
        self.0.finish_and_clear();
    }
}

/// Progress lines (for stderr that is no terminal: a batch scheduler's
/// log, `nohup`, CI): `imsim: LABEL: ` and [`describe`], one every `every`.
pub struct Lines {
    label: String,
    every: Duration,
    start: Instant,
    /// The number of lines written, and where they go.
    out: Mutex<(u32, Box<dyn Write + Send>)>,
}

impl Lines {
    /// Lines labelled `label` into `out`, the first `every` after now.
    pub fn new(label: &str, every: Duration, out: Box<dyn Write + Send>) -> Self {
        Self { label: label.to_string(), every, start: Instant::now(), out: Mutex::new((0, out)) }
    }
}

impl Observer for Lines {
    fn update(&self, status: &Status) {
        let Ok(mut out) = self.out.lock() else { return };
        let due = self.every.saturating_mul(out.0 + 1);
        if self.every.is_zero() || self.start.elapsed() < due {
            return;
        }
        // Lines that fell behind (a long pause) are not made up for.
        out.0 = (self.start.elapsed().as_secs_f64() / self.every.as_secs_f64()) as u32;
        let _ = writeln!(out.1, "imsim: {}: {}", self.label, describe(status));
    }

    fn finish(&self, _: &Status) {}
}

/// The interval between progress lines as [`EVERY_VAR`] gives it
/// (seconds, decimals allowed; 0: none), or [`DEFAULT_EVERY_SECS`].
pub fn every_from_env() -> Result<Duration> {
    let Ok(value) = std::env::var(EVERY_VAR) else { return Ok(Duration::from_secs(DEFAULT_EVERY_SECS)) };
    value
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|s| s.is_finite() && *s >= 0.0 && *s < 1e9)
        .map(Duration::from_secs_f64)
        .ok_or_else(|| {
            Error::Input(format!(
                "{EVERY_VAR}={}: expected the seconds between two progress lines (e.g. 30; 0: none)",
                crate::console::print::quoted(&value)
            ))
        })
}

/// Makes a job's observer from its label, in place of [`stderr`]'s.
pub type MakeObserver = dyn Fn(&str) -> Arc<dyn Observer> + Send + Sync;

/// The observers a program embedding imsim set ([`observe_with`]).
static EMBEDDED: Mutex<Option<Arc<MakeObserver>>> = Mutex::new(None);

/// Makes every later job of this process tell the observer `make(label)`
/// gives instead of the command line's (a binding's: the Python package
/// draws its own bar, or calls the user's function); `None` restores the
/// command line's.
pub fn observe_with(make: Option<Arc<MakeObserver>>) {
    if let Ok(mut embedded) = EMBEDDED.lock() {
        *embedded = make;
    }
}

/// The command line's observer, labelled `label`: a [`Bar`] when stderr is a
/// terminal, else [`Lines`] on stderr every [`every_from_env`]; or the
/// embedding program's ([`observe_with`]).
pub fn stderr(label: &str) -> Result<Arc<dyn Observer>> {
    if let Some(make) = EMBEDDED.lock().ok().and_then(|e| e.clone()) {
        return Ok(make(label));
    }
    if std::io::stderr().is_terminal() {
        return Ok(Arc::new(Bar::new(label)));
    }
    Ok(Arc::new(Lines::new(label, every_from_env()?, Box::new(std::io::stderr()))))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Remembers what it was told.
    #[derive(Default)]
    struct Told(Mutex<Vec<Status>>, Mutex<Option<Status>>);

    impl Observer for Told {
        fn update(&self, s: &Status) {
            self.0.lock().unwrap().push(*s);
        }
        fn finish(&self, s: &Status) {
            *self.1.lock().unwrap() = Some(*s);
        }
    }

    #[test]
    fn a_feed_counts_and_tells_at_most_every_tick() {
        let told = Arc::new(Told::default());
        let feed = Feed::new(4, 1000, told.clone());
        feed.resumed(300, 1);
        for _ in 0..100 {
            feed.add(1, 0);
        }
        feed.add(0, 2);
        let s = feed.status();
        assert_eq!((s.replications, s.trials, s.total_replications, s.total_trials), (3, 400, 4, 1000));
        // The first feed tells at once; the next ones within a tick do not.
        assert_eq!(told.0.lock().unwrap().len(), 1);
        assert_eq!(told.0.lock().unwrap()[0].trials, 300);
        std::thread::sleep(TICK);
        feed.add(100, 0);
        let updates = told.0.lock().unwrap().clone();
        assert_eq!(updates.len(), 2);
        assert_eq!(updates[1].trials, 500);
        // 200 fresh trials: the rate leaves the 300 resumed ones out, and
        // the time left is the 500 trials left at it.
        let eta = updates[1].eta.unwrap().as_secs_f64();
        let at_rate = 500.0 / (200.0 / updates[1].elapsed.as_secs_f64());
        assert!((eta - at_rate).abs() < 1e-6 * at_rate, "{eta} vs {at_rate}");
        feed.finish();
        assert_eq!(told.1.lock().unwrap().map(|s| s.trials), Some(500));
    }

    #[test]
    fn status_lines_give_counts_an_integer_rate_and_the_time_left() {
        let s = Status {
            replications: 12,
            total_replications: 1280,
            trials: 1_234_567,
            total_trials: 192_000_000,
            rate: 11_354,
            eta: Some(Duration::from_secs(3 * 3600 + 2 * 60 + 5)),
            elapsed: Duration::from_secs(100),
        };
        assert_eq!(
            describe(&s),
            "12/1,280 replications, 1,234,567/192,000,000 trials, 11,354 trials/s, eta 3h 02m 05s"
        );
        let early = Status { rate: 0, eta: None, ..s };
        assert!(describe(&early).ends_with(", 0 trials/s, eta ?"));
        assert_eq!(clock(Duration::from_secs(65)), "1m 05s");
        assert_eq!(clock(Duration::from_millis(5900)), "5s");
        assert_eq!((grouped(0), grouped(999), grouped(1000)), ("0".into(), "999".into(), "1,000".into()));
    }

    /// A shared buffer standing in for stderr.
    #[derive(Clone, Default)]
    struct Buffer(Arc<Mutex<Vec<u8>>>);

    impl Write for Buffer {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().write(b)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn lines_come_once_per_interval_and_never_at_zero() {
        let buffer = Buffer::default();
        let lines = Lines::new("tp", Duration::from_millis(150), Box::new(buffer.clone()));
        let s = Status {
            replications: 1,
            total_replications: 2,
            trials: 10,
            total_trials: 20,
            rate: 5,
            eta: Some(Duration::from_secs(2)),
            elapsed: Duration::ZERO,
        };
        lines.update(&s);
        assert!(buffer.0.lock().unwrap().is_empty(), "none before the first interval");
        std::thread::sleep(Duration::from_millis(160));
        lines.update(&s);
        lines.update(&s);
        let text = String::from_utf8(buffer.0.lock().unwrap().clone()).unwrap();
        assert_eq!(text, "imsim: tp: 1/2 replications, 10/20 trials, 5 trials/s, eta 2s\n");
        let silent = Buffer::default();
        let off = Lines::new("tp", Duration::ZERO, Box::new(silent.clone()));
        off.update(&s);
        assert!(silent.0.lock().unwrap().is_empty());
    }
}
