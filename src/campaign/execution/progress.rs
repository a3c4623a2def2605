//! A campaign's progress on stderr: a bar where stderr is a terminal; elsewhere (a Slurm task
//! log, a pipe, a file) a line about every 10 s with the runs done, the rate and the time left,
//! stamped RFC 3339, and a last line at the end. `ASCENTMC_PROGRESS_EVERY_S` sets the
//! interval of the lines (seconds; 0 writes one per chunk).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

/// The environment variable that sets the interval of the log lines, in seconds.
pub const EVERY_ENV: &str = "ASCENTMC_PROGRESS_EVERY_S";
/// The interval of the log lines where the environment does not set one.
pub const DEFAULT_EVERY: Duration = Duration::from_secs(10);

/// Where a campaign's progress goes.
pub(crate) enum Progress {
    /// Not asked for.
    Off,
    /// stderr is a terminal.
    Bar(indicatif::ProgressBar),
    /// stderr is not a terminal: lines.
    Lines(Mutex<Lines>),
}

/// A campaign watched from another thread (the Python package's progress bar and Ctrl-C):
/// the runs this process will do, those done so far, and a stop asked for (honoured between
/// chunks: a stopped campaign leaves the folder a kill leaves, finished by resume).
#[derive(Debug, Default)]
pub struct Watch {
    total: AtomicUsize,
    done: AtomicUsize,
    stop: AtomicBool,
}

impl Watch {
    /// Runs done so far (flown or found complete) and the runs this process will do (0 until
    /// the campaign has read its folder).
    pub fn progress(&self) -> (usize, usize) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    /// Ask the campaign to stop before its next chunk.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    pub(crate) fn stop_asked(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    pub(crate) fn set_total(&self, n: usize) {
        self.total.store(n, Ordering::Relaxed);
    }

    pub(crate) fn add_done(&self, n: usize) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }
}

/// The state of the log lines.
pub(crate) struct Lines {
    name: String,
    total: usize,
    /// Runs done: flown here or found complete.
    done: usize,
    /// Runs flown by this process (the rate counts these only).
    flown: usize,
    start: Instant,
    last: Instant,
    every: Duration,
}

impl Progress {
    /// Progress over `total` runs of the campaign `name`, where `asked`.
    pub(crate) fn new(asked: bool, name: &str, total: usize) -> Progress {
        if !asked {
            return Progress::Off;
        }
        if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{msg} [{bar:40}] {pos}/{len} runs, {per_sec}, eta {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_message(name.to_string());
            return Progress::Bar(b);
        }
        let now = Instant::now();
        Progress::Lines(Mutex::new(Lines {
            name: name.to_string(),
            total,
            done: 0,
            flown: 0,
            start: now,
            last: now,
            every: every_from_env(),
        }))
    }

    /// `n` runs found complete (not flown: they do not count in the rate).
    pub(crate) fn found(&self, n: usize) {
        self.add(n, false);
    }

    /// `n` runs flown.
    pub(crate) fn flown(&self, n: usize) {
        self.add(n, true);
    }

    fn add(&self, n: usize, flown: bool) {
        match self {
            Progress::Off => {}
            Progress::Bar(b) => b.inc(n as u64),
            Progress::Lines(l) => {
                let mut l = l.lock().unwrap_or_else(|e| e.into_inner());
                l.done += n;
                if flown {
                    l.flown += n;
                }
                let now = Instant::now();
                if now.duration_since(l.last) >= l.every && l.done < l.total {
                    l.last = now;
                    eprintln!("{}", l.line(now));
                }
            }
        }
    }

    /// The end: the bar cleared, or the last line.
    pub(crate) fn finish(&self) {
        match self {
            Progress::Off => {}
            Progress::Bar(b) => b.finish_and_clear(),
            Progress::Lines(l) => {
                let l = l.lock().unwrap_or_else(|e| e.into_inner());
                let t = l.start.elapsed().as_secs_f64();
                eprintln!(
                    "{} {}: {}/{} runs, {} flown in {t:.1} s{}",
                    crate::output::rfc3339_utc(SystemTime::now()),
                    l.name,
                    l.done,
                    l.total,
                    l.flown,
                    rate(l.flown, t)
                        .map(|r| format!(" ({r:.0} runs/s)"))
                        .unwrap_or_default()
                );
            }
        }
    }
}

impl Lines {
    /// `TIME NAME: DONE/TOTAL runs (P%), R runs/s, ETA S s`.
    fn line(&self, now: Instant) -> String {
        let t = now.duration_since(self.start).as_secs_f64();
        let pct = 100.0 * self.done as f64 / self.total.max(1) as f64;
        let pace = match rate(self.flown, t) {
            Some(r) => format!(
                "{r:.0} runs/s, ETA {}",
                eta((self.total - self.done) as f64 / r)
            ),
            None => "no runs flown yet".to_string(),
        };
        format!(
            "{} {}: {}/{} runs ({pct:.1}%), {pace}",
            crate::output::rfc3339_utc(SystemTime::now()),
            self.name,
            self.done,
            self.total
        )
    }
}

/// Runs per second, where any were flown.
fn rate(flown: usize, seconds: f64) -> Option<f64> {
    (flown > 0 && seconds > 0.0).then(|| flown as f64 / seconds)
}

/// A time left in words: `42 s`, `7 min 05 s`, `3 h 02 min`.
fn eta(s: f64) -> String {
    let s = s.round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

/// The interval the environment asks for, else the default (an unreadable value: the default,
/// said once).
fn every_from_env() -> Duration {
    match std::env::var(EVERY_ENV) {
        Err(_) => DEFAULT_EVERY,
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && x >= 0.0 => Duration::from_secs_f64(x),
            _ => {
                eprintln!(
                    "{EVERY_ENV}={v:?} is not a number of seconds >= 0; progress lines every {} s",
                    DEFAULT_EVERY.as_secs()
                );
                DEFAULT_EVERY
            }
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_left_reads_in_words() {
        assert_eq!(eta(0.2), "0 s");
        assert_eq!(eta(42.4), "42 s");
        assert_eq!(eta(425.0), "7 min 05 s");
        assert_eq!(eta(3.0 * 3600.0 + 125.0), "3 h 02 min");
    }

    #[test]
    fn a_line_says_done_rate_and_time_left() {
        let start = Instant::now();
        let l = Lines {
            name: "baseline".into(),
            total: 10_000,
            done: 4_000,
            flown: 3_000,
            start,
            last: start,
            every: DEFAULT_EVERY,
        };
        let s = l.line(start + Duration::from_secs(3));
        assert!(
            s.ends_with("baseline: 4000/10000 runs (40.0%), 1000 runs/s, ETA 6 s"),
            "{s}"
        );
        assert!(
            s.as_bytes()[4] == b'-' && s.contains('T') && s.contains("Z "),
            "{s}"
        );
        let none = Lines { flown: 0, ..l };
        assert!(none.line(start).ends_with("no runs flown yet"));
    }
}
