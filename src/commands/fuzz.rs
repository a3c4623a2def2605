//! `ascentmc fuzz`: the fuzz harness (src/fuzz) over seeded mutants of the shipped inputs, or
//! `--replay` of kept inputs (the regression files under tests/data/fuzz).

use anyhow::Result;
use std::path::PathBuf;

/// The inputs of the long mode (docs/reliability.md's figures).
pub const LONG_INPUTS: usize = 100_000;

/// Exit code where the harness found a panic, an ignored input or (in a replay) a hang; a hang
/// while fuzzing exits 3 from the watchdog.
pub const FOUND_EXIT: i32 = 3;

#[derive(clap::Args)]
pub struct FuzzArgs {
    /// The mutants' seed (input i of a seed is always the same input).
    #[arg(long, default_value_t = 20261224)]
    pub seed: u64,
    /// How many inputs.
    #[arg(long, default_value_t = 3000)]
    pub inputs: usize,
    /// The first input's index (one input again: `--first I --inputs 1`).
    #[arg(long, default_value_t = 0)]
    pub first: usize,
    /// The long mode: 100 000 inputs.
    #[arg(long, conflicts_with = "inputs")]
    pub long: bool,
    /// An input unanswered after this many seconds is a hang.
    #[arg(long, default_value_t = 10.0)]
    pub limit_s: f64,
    /// Where the inputs behind findings are kept (and the workers' scratch files).
    #[arg(long, default_value = "results/fuzz")]
    pub out: PathBuf,
    /// Answer these kept inputs again instead (files, or folders of vehicle/, spec/ and wind/).
    #[arg(long, num_args = 1..)]
    pub replay: Vec<PathBuf>,
    /// Print the counts as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Run the harness (or the replay); true where nothing was found.
pub fn fuzz(a: &FuzzArgs) -> Result<bool> {
    anyhow::ensure!(
        a.limit_s.is_finite() && a.limit_s > 0.0,
        "--limit-s must be a positive number of seconds, got {}",
        a.limit_s
    );
    if !a.replay.is_empty() {
        return replay(a);
    }
    let opts = crate::fuzz::FuzzOptions {
        seed: a.seed,
        first: a.first,
        inputs: if a.long { LONG_INPUTS } else { a.inputs },
        limit_s: a.limit_s,
        keep: a.out.clone(),
    };
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) && !a.json {
        let b = indicatif::ProgressBar::new(opts.inputs as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "fuzz [{bar:40}] {pos}/{len} inputs, {per_sec}, eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let r = crate::fuzz::run(&opts, &|| bar.inc(1)).map_err(anyhow::Error::msg)?;
    bar.finish_and_clear();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print_report(&r);
    }
    Ok(r.findings.is_empty())
}

fn print_report(r: &crate::fuzz::FuzzReport) {
    println!(
        "fuzz: {} inputs of seed {} in {:.0} s; slowest answer {:.2} s (input {}, {})",
        r.inputs, r.seed, r.seconds, r.slowest_s, r.slowest_input, r.slowest_is
    );
    println!("  | file | inputs | refused | accepted | accepted and flown |");
    println!("  |---|---|---|---|---|");
    for (name, c) in [
        ("vehicle", &r.vehicle),
        ("spec", &r.spec),
        ("wind table", &r.wind),
    ] {
        println!(
            "  | {name} | {} | {} | {} | {} |",
            c.inputs, c.refused, c.accepted, c.flown
        );
    }
    println!(
        "  panics {}, hangs {}, accepted and silently ignored {}",
        r.panics, r.hangs, r.ignored
    );
    for f in &r.findings {
        println!(
            "  {} at input {} ({}: {}): {}; kept as {}",
            f.what.to_uppercase(),
            f.input,
            f.base,
            f.changes.join("; "),
            f.message,
            f.kept
        );
    }
}

/// The files to replay: each file given, and every file of the vehicle/, spec/ and wind/
/// folders of a folder given.
fn replay_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut v = Vec::new();
    for p in paths {
        if p.is_dir() {
            for sub in ["vehicle", "spec", "wind"] {
                if let Ok(rd) = std::fs::read_dir(p.join(sub)) {
                    let mut files: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
                    files.sort();
                    v.extend(files);
                }
            }
        } else {
            v.push(p.clone());
        }
    }
    anyhow::ensure!(!v.is_empty(), "--replay: no files in {paths:?}");
    Ok(v)
}

fn replay(a: &FuzzArgs) -> Result<bool> {
    let mut clean = true;
    let mut rows = Vec::new();
    for f in replay_files(&a.replay)? {
        let (verdict, secs, finding) = match crate::fuzz::replay(&f, &a.out, a.limit_s) {
            Ok((crate::fuzz::answer::Verdict::Refused(why), s)) => ("refused".to_string(), s, why),
            Ok((crate::fuzz::answer::Verdict::Accepted { chain, .. }, s)) => {
                ("accepted".to_string(), s, chain)
            }
            Err(e) => {
                clean = false;
                ("FOUND".to_string(), f64::NAN, e)
            }
        };
        if a.json {
            rows.push(serde_json::json!({"file": f, "verdict": verdict, "seconds": secs, "message": finding}));
        } else {
            println!("{}: {verdict} in {secs:.2} s: {finding}", f.display());
        }
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(clean)
}
