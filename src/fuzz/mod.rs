//! The fuzz harness (`ascentmc fuzz`): seeded mutants of the shipped vehicle files, specs and
//! a wind table (mutate.rs), each answered as the commands answer it (answer.rs), on every
//! core. Three things must never happen: a panic, an input left unanswered past the time
//! limit (a hang: the harness keeps the input and exits), and an accepted input whose change
//! was silently ignored. Input i of a seed is always the same input, so a finding is named by
//! its seed and index and made again from them.

pub mod answer;
pub mod mutate;

use answer::{Base, Kind, Verdict, Workspace};
use mutate::{Op, SplitMix64};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The share of the answer's time limit each solve may take (a vehicle's answer is a reference
/// and the gains' re-solves, each of the two guarded, then a flight).
const SOLVE_SHARE: f64 = 0.35;

/// What the harness is asked to do.
#[derive(Clone, Debug)]
pub struct FuzzOptions {
    pub seed: u64,
    /// The first input's index (inputs first..first + inputs are answered).
    pub first: usize,
    pub inputs: usize,
    /// An input not answered within this is a hang \[s\].
    pub limit_s: f64,
    /// Where the inputs behind findings are written (and a hang's input before the exit).
    pub keep: PathBuf,
}

/// Input `i` of `seed`: which base file, the mutant's bytes and the changes made.
pub fn input(seed: u64, i: usize, bases: &[Base]) -> (usize, Vec<u8>, Vec<Op>) {
    let mut rng = SplitMix64::new(seed ^ (i as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
    rng.next();
    // The kind first, then the file: the one wind table weighs as much as the six vehicles.
    let kinds = [Kind::Vehicle, Kind::Spec, Kind::Wind];
    let kind = kinds[rng.below(kinds.len())];
    let of_kind: Vec<usize> = (0..bases.len())
        .filter(|k| bases[*k].kind == kind)
        .collect();
    let b = of_kind[rng.below(of_kind.len())];
    let (bytes, ops) = mutate::mutate(&mut rng, bases[b].text.as_bytes());
    (b, bytes, ops)
}

/// A finding: an input that panicked or was accepted with its change ignored.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Finding {
    pub input: usize,
    pub base: String,
    pub changes: Vec<String>,
    pub what: String,
    pub message: String,
    /// Where the input was kept.
    pub kept: String,
}

/// The counts of one kind of file.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct KindCounts {
    pub inputs: usize,
    pub refused: usize,
    pub accepted: usize,
    /// Accepted and flown (the others were refused by a later stage: the solver, the gains).
    pub flown: usize,
}

/// What a harness run found.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct FuzzReport {
    pub seed: u64,
    pub inputs: usize,
    pub vehicle: KindCounts,
    pub spec: KindCounts,
    pub wind: KindCounts,
    pub panics: usize,
    pub hangs: usize,
    pub ignored: usize,
    pub findings: Vec<Finding>,
    /// The slowest answer \[s\], its input, and what that input is (its base file and changes).
    pub slowest_s: f64,
    pub slowest_input: usize,
    pub slowest_is: String,
    pub seconds: f64,
}

/// The inputs the workers are answering now: (since, input index) per worker.
struct InFlight(Vec<Mutex<Option<(Instant, usize)>>>);

/// Run the harness; `done` is called after each input (a progress bar). A hang ends the
/// process (exit code 3) once its input is kept: the thread that hangs cannot be stopped.
pub fn run(opts: &FuzzOptions, done: &(dyn Fn() + Sync)) -> Result<FuzzReport, String> {
    use rayon::prelude::*;
    let t0 = Instant::now();
    let bases = answer::bases();
    std::fs::create_dir_all(&opts.keep).map_err(|e| format!("{}: {e}", opts.keep.display()))?;
    let threads = rayon::current_num_threads() + 1;
    let flight = InFlight((0..threads).map(|_| Mutex::new(None)).collect());
    let workspaces: Vec<Workspace> = (0..threads)
        .map(|k| {
            Workspace::new(
                opts.keep.join("workspace").join(k.to_string()),
                SOLVE_SHARE * opts.limit_s,
            )
        })
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{}: {e}", opts.keep.display()))?;
    let originals: Vec<Option<String>> = bases
        .iter()
        .map(|b| fingerprint_only(&workspaces[0], b.kind, b.text.as_bytes()))
        .collect();
    let stop = std::sync::atomic::AtomicBool::new(false);
    let report = std::thread::scope(|sc| {
        sc.spawn(|| watchdog(opts, &bases, &flight, &stop));
        let answers: Vec<(usize, Option<Finding>, Option<bool>, f64)> = (opts.first
            ..opts.first + opts.inputs)
            .into_par_iter()
            .map(|i| {
                let w = rayon::current_thread_index().unwrap_or(threads - 1);
                let (b, bytes, ops) = input(opts.seed, i, &bases);
                *flight.0[w].lock().unwrap_or_else(|e| e.into_inner()) = Some((Instant::now(), i));
                let t = Instant::now();
                let verdict = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    answer::answer(&workspaces[w], bases[b].kind, &bytes)
                }));
                let secs = t.elapsed().as_secs_f64();
                *flight.0[w].lock().unwrap_or_else(|e| e.into_inner()) = None;
                done();
                let finding = |what: &str, message: String| {
                    let kept = keep(&opts.keep, opts.seed, i, &bases[b], &bytes);
                    Some(Finding {
                        input: i,
                        base: bases[b].name.to_string(),
                        changes: ops.iter().map(Op::describe).collect(),
                        what: what.to_string(),
                        message,
                        kept,
                    })
                };
                match verdict {
                    Err(p) => (b, finding("panic", panic_message(&p)), None, secs),
                    Ok(v) => {
                        let accepted = match &v {
                            Verdict::Refused(_) => None,
                            Verdict::Accepted { chain, .. } => Some(chain.starts_with("flown")),
                        };
                        let f = if answer::ignored(&ops, &v, originals[b].as_deref()) {
                            finding("ignored", format!("{v:?}"))
                        } else {
                            None
                        };
                        (b, f, accepted, secs)
                    }
                }
            })
            .collect();
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        tally(opts, &bases, answers, t0)
    });
    Ok(report)
}

/// The counts and findings of the answers.
fn tally(
    opts: &FuzzOptions,
    bases: &[Base],
    answers: Vec<(usize, Option<Finding>, Option<bool>, f64)>,
    t0: Instant,
) -> FuzzReport {
    let mut r = FuzzReport {
        seed: opts.seed,
        inputs: opts.inputs,
        ..Default::default()
    };
    for (k, (b, finding, accepted, secs)) in answers.into_iter().enumerate() {
        let i = opts.first + k;
        let c = match bases[b].kind {
            Kind::Vehicle => &mut r.vehicle,
            Kind::Spec => &mut r.spec,
            Kind::Wind => &mut r.wind,
        };
        c.inputs += 1;
        match accepted {
            None => c.refused += 1,
            Some(flown) => {
                c.accepted += 1;
                c.flown += flown as usize;
            }
        }
        if secs > r.slowest_s {
            r.slowest_s = secs;
            r.slowest_input = i;
        }
        if let Some(f) = finding {
            match f.what.as_str() {
                "panic" => r.panics += 1,
                _ => r.ignored += 1,
            }
            r.findings.push(f);
        }
    }
    let (b, _, ops) = input(opts.seed, r.slowest_input, bases);
    let changes: Vec<String> = ops.iter().map(Op::describe).collect();
    r.slowest_is = format!("{}: {}", bases[b].name, changes.join("; "));
    r.seconds = t0.elapsed().as_secs_f64();
    r
}

/// The base file's fingerprint (None where the base itself is refused, which a test forbids).
fn fingerprint_only(ws: &Workspace, kind: Kind, bytes: &[u8]) -> Option<String> {
    match answer::answer(ws, kind, bytes) {
        Verdict::Accepted { fingerprint, .. } => Some(fingerprint),
        Verdict::Refused(_) => None,
    }
}

/// Watch the workers; an input unanswered past the limit is kept and the process ends.
fn watchdog(
    opts: &FuzzOptions,
    bases: &[Base],
    flight: &InFlight,
    stop: &std::sync::atomic::AtomicBool,
) {
    let limit = Duration::from_secs_f64(opts.limit_s);
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(100));
        for slot in &flight.0 {
            let Some((since, i)) = *slot.lock().unwrap_or_else(|e| e.into_inner()) else {
                continue;
            };
            if since.elapsed() > limit {
                let (b, bytes, ops) = input(opts.seed, i, bases);
                let kept = keep(&opts.keep, opts.seed, i, &bases[b], &bytes);
                let changes: Vec<String> = ops.iter().map(Op::describe).collect();
                eprintln!(
                    "ascentmc fuzz: HANG: input {i} of seed {} ({}: {}) unanswered after {} s; \
                    kept as {kept}",
                    opts.seed,
                    bases[b].name,
                    changes.join("; "),
                    opts.limit_s
                );
                std::process::exit(3);
            }
        }
    }
}

/// Write input `i` into the folder of its kind in `dir` (`vehicle/`, `spec/`, `wind/`, as
/// `--replay` reads them), under a name saying what it is; its path.
fn keep(dir: &Path, seed: u64, i: usize, base: &Base, bytes: &[u8]) -> String {
    let (folder, ext) = match base.kind {
        Kind::Vehicle => ("vehicle", "toml"),
        Kind::Spec => ("spec", "toml"),
        Kind::Wind => ("wind", "csv"),
    };
    let stem = base
        .name
        .rsplit('/')
        .next()
        .unwrap_or(base.name)
        .trim_end_matches(".toml");
    let _ = std::fs::create_dir_all(dir.join(folder));
    let p = dir.join(folder).join(format!("{seed}_{i}_{stem}.{ext}"));
    let _ = std::fs::write(&p, bytes);
    p.display().to_string()
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// The kind of a regression file by its folder (`vehicle/`, `spec/`, `wind/`).
pub fn kind_of(path: &Path) -> Option<Kind> {
    match path.parent()?.file_name()?.to_str()? {
        "vehicle" => Some(Kind::Vehicle),
        "spec" => Some(Kind::Spec),
        "wind" => Some(Kind::Wind),
        _ => None,
    }
}

/// Answer a kept input again (a regression file), within `limit_s`: its verdict and how long
/// it took \[s\]; an error for a panic or a hang.
pub fn replay(path: &Path, keep: &Path, limit_s: f64) -> Result<(Verdict, f64), String> {
    let kind = kind_of(path).ok_or_else(|| {
        format!(
            "{}: not in a vehicle/, spec/ or wind/ folder",
            path.display()
        )
    })?;
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let ws = Workspace::new(keep.join("replay"), SOLVE_SHARE * limit_s)
        .map_err(|e| format!("{}: {e}", keep.display()))?;
    let (tx, rx) = std::sync::mpsc::channel();
    let t = Instant::now();
    // A thread of its own, so that a hang is seen (and left behind) rather than waited on.
    std::thread::spawn(move || {
        let v = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            answer::answer(&ws, kind, &bytes)
        }));
        let _ = tx.send(v.map_err(|p| panic_message(&p)));
    });
    match rx.recv_timeout(Duration::from_secs_f64(limit_s)) {
        Ok(Ok(v)) => Ok((v, t.elapsed().as_secs_f64())),
        Ok(Err(p)) => Err(format!("{}: PANIC: {p}", path.display())),
        Err(_) => Err(format!(
            "{}: HANG: unanswered after {limit_s} s",
            path.display()
        )),
    }
}
