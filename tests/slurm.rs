//! Scale-out on a real Slurm cluster (scripts/slurm_cluster.sh stands one up; CI does): a
//! 4-task array of a 2 000-run campaign plus its dependent report, submitted with `ascentmc
//! submit`, equals the unsharded campaign exactly and its report covers 2 000 runs; a
//! cancelled array task, resubmitted with --resume, completes the same table. Skipped with a
//! reason where Slurm is absent, a failure under ASCENTMC_REQUIRE_SLURM=1.

mod common;

use ascentmc::campaign::analysis::report::read_runs;
use ascentmc::campaign::run;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const SPEC: &str = r#"
name = "slurm_test"
runs = 2000
seed = 314
sampling = "mc"
backend = "cpu"
alpha_constraint = true
chunk = 250

[report]
histories = 20

[dispersions]
v0_mps = { dist = "normal", sigma = 1.0 }
gamma0_deg = { dist = "normal", sigma = 0.1 }
iyy_scale = { dist = "truncated_normal", sigma = 0.05, lo = -0.15, hi = 0.15 }
cd_scale = { dist = "normal", sigma = 0.05 }
exhaust_velocity_scale = { dist = "normal", sigma = 0.002 }
"#;

/// Whether a Slurm cluster answers (a node idle, mixed or allocated).
fn slurm_up() -> bool {
    let up = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .map(|o| {
            let s = String::from_utf8_lossy(&o.stdout);
            o.status.success() && ["idle", "mix", "alloc"].iter().any(|k| s.contains(k))
        })
        .unwrap_or(false);
    if !up {
        assert!(
            std::env::var("ASCENTMC_REQUIRE_SLURM").as_deref() != Ok("1"),
            "ASCENTMC_REQUIRE_SLURM=1 but no Slurm cluster answers (scripts/slurm_cluster.sh start)"
        );
        println!(
            "SKIPPED: no Slurm cluster (sinfo finds no node; scripts/slurm_cluster.sh start \
            stands one up; ASCENTMC_REQUIRE_SLURM=1 makes this a failure)"
        );
    }
    up
}

fn spec_file(name: &str) -> (PathBuf, PathBuf) {
    let dir = common::tmp_dir("slurm", name);
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, SPEC).unwrap();
    (dir, spec)
}

/// The unsharded campaign's table, flown in this process.
fn unsharded() -> &'static ascentmc::output::Table {
    static T: OnceLock<ascentmc::output::Table> = OnceLock::new();
    T.get_or_init(|| {
        let (dir, spec) = spec_file("unsharded");
        let out = dir.join("out");
        run(&spec, &common::campaign_options(&out)).unwrap();
        read_runs(&out).unwrap()
    })
}

use common::ascentmc;

/// The job ids `ascentmc submit` printed: (array, report).
fn job_ids(out: &str) -> (String, String) {
    let line = out
        .lines()
        .find(|l| l.starts_with("submitted array job"))
        .unwrap_or_else(|| panic!("no job ids in:\n{out}"));
    let w: Vec<&str> = line.split_whitespace().collect();
    let report = w
        .iter()
        .position(|x| *x == "report")
        .map(|i| w[i + 2].to_string())
        .unwrap();
    (w[3].to_string(), report)
}

/// `ascentmc submit` of the test's spec as 4 tasks into a fresh folder (with `extra` options):
/// the folder, what it printed and the (array, report) job ids.
fn submit(name: &str, extra: &[&str]) -> (PathBuf, String, (String, String)) {
    let (dir, spec) = spec_file(name);
    let out = dir.join("out");
    let (spec_s, out_s) = (spec.display().to_string(), out.display().to_string());
    let mut args = vec![
        "submit", &spec_s, "--slurm", "--tasks", "4", "--out", &out_s,
    ];
    args.extend_from_slice(extra);
    let (code, so, se) = ascentmc(&args);
    assert_eq!(code, 0, "{se}");
    let ids = job_ids(&so);
    (out, so, ids)
}

/// Wait until none of `jobs` is queued or running.
fn wait_for(jobs: &[&str], limit_s: u64) {
    let t = Instant::now();
    loop {
        let o = Command::new("squeue")
            .args(["-h", "-o", "%i %T", "-j", &jobs.join(",")])
            .output()
            .expect("squeue");
        let s = String::from_utf8_lossy(&o.stdout).to_string();
        if s.trim().is_empty() {
            return;
        }
        assert!(
            t.elapsed().as_secs() < limit_s,
            "jobs {jobs:?} still queued after {limit_s} s:\n{s}"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

fn summary_runs(out: &Path) -> u64 {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    v["runs"].as_u64().unwrap()
}

#[test]
fn a_four_task_array_and_its_report_equal_the_unsharded_campaign() {
    if !slurm_up() {
        return;
    }
    let expected = unsharded();
    let t0 = Instant::now();
    let (out, so, (array, report)) = submit("array", &[]);
    println!("{}", so.trim());
    wait_for(&[&array, &report], 600);
    println!(
        "array {array} (4 tasks x 500 runs) and report {report} done in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    common::tables_equal(expected, &read_runs(&out).unwrap());
    assert!(
        out.join("report.html").exists(),
        "the report job wrote the report: {:?}",
        std::fs::read_dir(out.join("slurm")).map(|d| d.count())
    );
    assert_eq!(summary_runs(&out), 2000);
    // Each task logged its own shard and left the report alone.
    for i in 0..4 {
        let log = std::fs::read_to_string(out.join(format!("slurm/task-{array}_{i}.log"))).unwrap();
        assert!(
            log.contains("2 chunks run") && (log.contains("shard") || log.contains("left to")),
            "task {i}: {log}"
        );
    }
}

#[test]
fn a_cancelled_task_resubmitted_with_resume_completes_the_same_table() {
    if !slurm_up() {
        return;
    }
    let expected = unsharded();
    let (out, _, (array, report)) = submit("cancel", &["--hold"]);
    // Cancel task 2 while the array is held, then let the rest run.
    let ok = |c: &mut Command| assert!(c.status().unwrap().success(), "{c:?}");
    ok(Command::new("scancel").arg(format!("{array}_2")));
    ok(Command::new("scontrol").args(["release", &array]));
    wait_for(&[&array, &report], 600);
    // The report job found the campaign unfinished and refused it, naming what is missing.
    assert!(!out.join("report.md").exists());
    let (code, st, _) = ascentmc(&["status", &out.display().to_string(), "--shards", "4"]);
    println!("{}", st.trim());
    assert_eq!(code, 4, "an unfinished campaign: status exits 4");
    assert!(st.contains("shard 2/4: 0 done, 2 missing"), "{st}");
    assert!(
        st.contains("sbatch --array=2 "),
        "status says what to resubmit: {st}"
    );
    let rlog: String = std::fs::read_dir(out.join("slurm"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("report-"))
        .map(|e| std::fs::read_to_string(e.path()).unwrap())
        .collect();
    assert!(
        rlog.contains("--resume"),
        "the report job says how to finish: {rlog}"
    );
    // Resubmit the one task with --resume, wait, report: the same table as unsharded.
    let o = Command::new("sbatch")
        .args(["--wait", "--array=2"])
        .arg(out.join("slurm/campaign.sbatch"))
        .arg("--resume")
        .env("ASCENTMC_CACHE_DIR", common::schedule_cache())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    common::tables_equal(expected, &read_runs(&out).unwrap());
    let (code, _, se) = ascentmc(&["report", &out.display().to_string()]);
    assert_eq!(code, 0, "{se}");
    assert_eq!(summary_runs(&out), 2000);
}
