//! Campaign integrity: a results folder is one campaign, complete and verifiable, or it says
//! why not. One test per failure the integrity issue numbered (1-7), named after it.

mod common;

use ascentmc::backend::{BackendChoice, CpuBackend};
use ascentmc::campaign::analysis::report::{read_runs, write_report};
use ascentmc::campaign::definition::inputs::{domain_violation, run_params};
use ascentmc::campaign::definition::sampling::deviations;
use ascentmc::campaign::execution::cache::{
    default_cache_dir, reference_and_schedule, schedule_cache_key,
};
use ascentmc::campaign::execution::manifest::Manifest;
use ascentmc::campaign::execution::parts::fly_chunk;
use ascentmc::campaign::{run, CampaignError, CampaignOptions, CampaignOutcome, Spec};
use ascentmc::guidance::inner::Variant;
use ascentmc::output::Table;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    common::tmp_dir("integrity", name)
}

fn cache() -> PathBuf {
    common::schedule_cache()
}

const SMALL: &str = r#"
name = "small"
runs = 60
seed = 11
sampling = "mc"
backend = "cpu"
alpha_constraint = true
chunk = 16

[dispersions]
v0_mps = { dist = "normal", sigma = 1.0 }
cd_scale = { dist = "normal", sigma = 0.05 }
"#;

fn spec_file(dir: &Path, text: &str) -> PathBuf {
    common::write_spec(dir, text)
}

fn opts(out: &Path) -> CampaignOptions {
    CampaignOptions {
        backend: Some(BackendChoice::Cpu),
        ..common::campaign_options(out)
    }
}

/// The campaign of `spec` in `out` finished with --resume (the CPU, as `opts`).
fn resume(spec: &Path, out: &Path) -> Result<CampaignOutcome, CampaignError> {
    run(
        spec,
        &CampaignOptions {
            resume: true,
            ..opts(out)
        },
    )
}

fn tables_equal(a: &Table, b: &Table) {
    common::tables_equal(a, b)
}

#[test]
fn resume_checks_what_it_resumes_and_names_the_field() {
    let d = tmp("resume");
    let spec = spec_file(&d, SMALL);
    let out = d.join("out");
    // Killed after two of four chunks.
    let o = run(
        &spec,
        &CampaignOptions {
            max_chunks: Some(2),
            ..opts(&out)
        },
    )
    .unwrap();
    assert!(!o.complete);
    let before = std::fs::read_to_string(out.join("spec.toml")).unwrap();
    let resume = |text: &str, runs: Option<usize>| {
        let s = spec_file(&d, text);
        run(
            &s,
            &CampaignOptions {
                resume: true,
                runs,
                ..opts(&out)
            },
        )
    };
    let e = resume(&SMALL.replace("sigma = 1.0", "sigma = 2.0"), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("differs from this one in dispersions.v0_mps.sigma: 1.0 there, 2.0 now: nothing was run"),
        "the changed key with both values: {e}"
    );
    // A key the manifest reads no field from is named by the spec's own key.
    let e = resume(&format!("{SMALL}\n[wind]\njet_peak_mps = 3.0\n"), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("spec.wind: (absent) there, {\"jet_peak_mps\":3.0} now"),
        "{e}"
    );
    let e = resume(&SMALL.replace("chunk = 16", "chunk = 10"), None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("chunk:"), "{e}");
    let e = resume(SMALL, Some(40)).unwrap_err().to_string();
    assert!(e.contains("cannot shrink"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("spec.toml")).unwrap(),
        before,
        "spec.toml not overwritten by a refused resume"
    );
    // Comments and layout do not count: the spec's values are compared, not its text.
    let o = resume(
        &format!(
            "# the same campaign, commented\n{}",
            SMALL.replace("seed = 11", "seed   =   11  # kept")
        ),
        None,
    )
    .unwrap();
    assert!(o.complete, "a comment-only edit resumes");
    // The one exception: raising --runs of a Monte Carlo campaign extends it.
    let o = resume(SMALL, Some(100)).unwrap();
    assert!(o.complete);
    let fresh = d.join("fresh");
    run(
        &spec_file(&d, SMALL),
        &CampaignOptions {
            runs: Some(100),
            ..opts(&fresh)
        },
    )
    .unwrap();
    tables_equal(&read_runs(&out).unwrap(), &read_runs(&fresh).unwrap());
    assert_eq!(Manifest::load(&out).unwrap().unwrap().runs(), 100);
    // ... and is refused for designs that depend on the number of runs.
    let lhs = SMALL.replace("\"mc\"", "\"lhs\"");
    let out2 = d.join("lhs");
    run(
        &spec_file(&d, &lhs),
        &CampaignOptions {
            max_chunks: Some(1),
            ..opts(&out2)
        },
    )
    .unwrap();
    let e = run(
        &spec_file(&d, &lhs),
        &CampaignOptions {
            resume: true,
            runs: Some(100),
            ..opts(&out2)
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("only Monte Carlo campaigns can be extended"),
        "{e}"
    );
}

#[test]
fn one_folder_one_campaign_process_per_shard() {
    let d = tmp("shards");
    let spec = spec_file(&d, SMALL);
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    // A live holder (this very process) of the whole-campaign lock.
    std::fs::write(
        out.join(".lock-all"),
        serde_json::json!({"pid": std::process::id(), "host": std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default().trim(), "since": "test", "command": "another campaign"}).to_string(),
    )
    .unwrap();
    let e = run(&spec, &opts(&out)).unwrap_err().to_string();
    assert!(
        e.contains("already being run by pid") && e.contains("another campaign"),
        "{e}"
    );
    let e = run(
        &spec,
        &CampaignOptions {
            shard: Some((0, 2)),
            ..opts(&out)
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("in use by another campaign process"), "{e}");
    std::fs::remove_file(out.join(".lock-all")).unwrap();
    // Shards of one campaign still share the folder; the result is the unsharded campaign.
    let a = std::thread::spawn({
        let (s, o) = (spec.clone(), out.clone());
        move || {
            run(
                &s,
                &CampaignOptions {
                    shard: Some((0, 2)),
                    ..opts(&o)
                },
            )
            .map(|_| ())
            .map_err(|e| e.to_string())
        }
    });
    let b = run(
        &spec,
        &CampaignOptions {
            shard: Some((1, 2)),
            ..opts(&out)
        },
    )
    .map(|_| ())
    .map_err(|e| e.to_string());
    a.join().unwrap().unwrap();
    b.unwrap();
    let whole = d.join("whole");
    run(&spec, &opts(&whole)).unwrap();
    tables_equal(&read_runs(&out).unwrap(), &read_runs(&whole).unwrap());
    // A campaign on another backend (or with other options) into the same folder is refused.
    let mut other = Manifest::load(&out).unwrap().unwrap();
    other.fields.insert("backend".into(), "some GPU".into());
    let e = Manifest::load(&out).unwrap().unwrap().differences(&other);
    assert_eq!(e.len(), 1);
    assert_eq!(e[0].0, "backend");
    let e = resume(&spec, &out).map(|_| ()).map_err(|e| e.to_string());
    assert!(e.is_ok(), "the same campaign resumes: {e:?}");
}

#[test]
fn the_schedule_cache_is_keyed_by_the_build_and_kept_apart() {
    let (key, src) = schedule_cache_key(ascentmc::model::VehicleDef::als(), Variant::Paper, 1.0);
    assert!(
        src.contains(ascentmc::build_info::BUILD_FINGERPRINT),
        "{src}"
    );
    assert_eq!(key.len(), 16);
    assert_ne!(
        key,
        schedule_cache_key(ascentmc::model::VehicleDef::als(), Variant::Paper, 0.5).0
    );
    let out = PathBuf::from("/somewhere/results/baseline");
    assert_ne!(
        default_cache_dir(&out),
        PathBuf::from("/somewhere/results/.cache"),
        "never beside --out"
    );
    // Two shards building the same entry at once: both succeed, one entry, no temporaries.
    let c = tmp("cache");
    let a = std::thread::spawn({
        let c = c.clone();
        move || {
            reference_and_schedule(&c, ascentmc::model::VehicleDef::als(), Variant::Paper, 1.0)
                .map(|r| r.2)
                .map_err(|e| e.to_string())
        }
    });
    let b = reference_and_schedule(&c, ascentmc::model::VehicleDef::als(), Variant::Paper, 1.0)
        .map(|r| r.2)
        .map_err(|e| e.to_string());
    assert_eq!(a.join().unwrap().unwrap(), b.unwrap());
    let names: Vec<String> = std::fs::read_dir(&c)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(
        names,
        vec![key.clone()],
        "one entry and nothing else: {names:?}"
    );
}

/// Specs that cannot be flown: what is wrong, the `[dispersions]` line (none where the case
/// builds its own spec) and the field the refusal names.
const UNFLYABLE: [(&str, &str, &str); 11] = [
    (
        "negative air",
        "density_scale = { dist = \"fixed\", value = -4.0 }",
        "dispersions.density_scale",
    ),
    (
        "thrust through zero",
        "thrust_scale = { dist = \"uniform\", lo = -2.0, hi = 0.5 }",
        "dispersions.thrust_scale",
    ),
    (
        "exhaust velocity through zero",
        "exhaust_velocity_scale = { dist = \"normal\", sigma = 0.5 }",
        "dispersions.exhaust_velocity_scale",
    ),
    (
        "Iyy through zero",
        "iyy_scale = { dist = \"fixed\", value = -1.0 }",
        "dispersions.iyy_scale",
    ),
    (
        "m0 below staging",
        "m0_kg = { dist = \"normal\", sigma = 300000.0 }",
        "dispersions.m0_kg",
    ),
    (
        "infinite bounds",
        "cd_scale = { dist = \"uniform\", lo = -inf, hi = inf }",
        "dispersions.cd_scale",
    ),
    (
        "absurd bounds",
        "h0_m = { dist = \"uniform\", lo = -1e308, hi = 1e308 }",
        "dispersions.h0_m",
    ),
    (
        "absurd sigma",
        "v0_mps = { dist = \"normal\", sigma = 1e300 }",
        "dispersions.v0_mps",
    ),
    ("runs beyond streaming", "", "runs"),
    ("sobol not a power of two", "", "runs"),
    ("cases with dispersions", "", "dispersions"),
];

#[test]
fn specs_that_cannot_be_flown_are_refused_naming_the_field_and_write_nothing() {
    let d = tmp("refused");
    for (what, line, field) in UNFLYABLE {
        let text = match what {
            "runs beyond streaming" => "name = \"x\"\nruns = 9000000000000000\n".to_string(),
            "sobol not a power of two" => {
                "name = \"x\"\nruns = 1000\nsampling = \"sobol\"\n".to_string()
            }
            "cases with dispersions" => "name = \"x\"\nruns = 1\n[dispersions]\nv0_mps = { dist = \
                \"normal\", sigma = 1.0 }\n[[case]]\nname = \"a\"\nv0_mps = 1.0\n"
                .to_string(),
            _ => format!("name = \"x\"\nruns = 10\n[dispersions]\n{line}\n"),
        };
        let out = d.join(what.replace(' ', "_"));
        let e = run(&spec_file(&d, &text), &opts(&out))
            .unwrap_err()
            .to_string();
        println!("{what}: {e}");
        assert!(e.contains(field) && e.contains("spec.toml:"), "{what}: {e}");
        assert!(!out.exists(), "{what}: nothing written");
    }
}

#[test]
fn a_campaign_of_a_trillion_runs_streams() {
    let d = tmp("huge");
    // A campaign of 10^12 runs streams: one chunk runs without O(runs) memory or time (an
    // O(runs) step would not finish), and writes one part of 8 rows.
    let huge = "name = \"huge\"\nruns = 1000000000000\nbackend = \"cpu\"\nchunk = 8\n";
    let o = run(
        &spec_file(&d, huge),
        &CampaignOptions {
            max_chunks: Some(1),
            ..opts(&d.join("huge"))
        },
    )
    .unwrap();
    assert_eq!(o.chunks_run, 1);
    let part = ascentmc::output::Table::read_parquet(&d.join("huge/runs/part-00000.parquet"))
        .expect("the one part");
    assert_eq!(part.rows(), 8);
    // runs/ holds the parts and nothing else (their records are in records/), so that every
    // Parquet reader takes runs/* as it is.
    let names = |sub: &str| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d.join("huge").join(sub))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names("runs"), ["part-00000.parquet"]);
    assert_eq!(names("records"), ["part-00000.parquet.record"]);
    // status and report --partial cost the parts present, not the 1.25e11 chunks planned.
    let bin = |args: &[&str]| {
        let (code, out, err) = common::ascentmc(args);
        (Some(code), out + &err)
    };
    let dir = d.join("huge");
    let dir = dir.to_str().unwrap();
    let (code, text) = bin(&["status", dir]);
    assert_eq!(code, Some(4), "{text}");
    assert!(
        text.contains("1 done, 124999999999 missing, 0 in flight, 0 damaged"),
        "{text}"
    );
    let (code, text) = bin(&["status", dir, "--json"]);
    assert_eq!(code, Some(4), "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).expect("status --json");
    assert_eq!(v["points"][0]["missing"], 124999999999u64);
    assert_eq!(v["points"][0]["found"][0]["state"], "done");
    let (code, text) = bin(&["report", dir, "--partial"]);
    assert_eq!(code, Some(0), "{text}");
    // A Parquet file that is none of the campaign's parts is foreign, for status as for report.
    std::fs::copy(
        d.join("huge/runs/part-00000.parquet"),
        d.join("huge/runs/copy.parquet"),
    )
    .unwrap();
    let (code, text) = bin(&["status", dir]);
    assert_eq!(code, Some(3), "{text}");
    assert!(text.contains("copy.parquet: foreign"), "{text}");
    let (code, text) = bin(&["report", dir, "--partial"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains("copy.parquet: not one of this campaign's"),
        "{text}"
    );
}

#[test]
fn a_truncated_normal_far_in_its_tail_is_drawn_inside_its_bounds() {
    // A truncated normal far in its tail (5 sigma out) is drawn directly, inside its bounds: a
    // rejection sampler would need ~3.5 million tries per draw.
    let tail = Spec::parse(
        "name = \"t\"\nruns = 2000\n[dispersions]\ncd_scale = { dist = \
        \"truncated_normal\", sigma = 0.01, lo = 0.05, hi = 0.06 }\n",
        "t",
    )
    .unwrap();
    for i in 0..2000 {
        let x = deviations(&tail, i)[8];
        assert!((0.05..=0.06).contains(&x), "{x}");
    }
}

#[test]
fn all_64_seed_bits_make_different_sobol_campaigns() {
    // 64-bit seeds: seed 1 and 2^32 + 1 are different Sobol campaigns.
    let s = |seed: u64| {
        Spec::parse(
            &format!(
                "name = \"s\"\nruns = 64\nsampling = \"sobol\"\nseed = \
            {seed}\n[dispersions]\nv0_mps = {{ dist = \"normal\", sigma = 1.0 }}\n"
            ),
            "s",
        )
        .unwrap()
    };
    assert_ne!(deviations(&s(1), 3), deviations(&s((1 << 32) + 1), 3));
}

#[test]
fn a_sweep_point_without_gains_stops_the_campaign_before_anything_is_written() {
    let d = tmp("sweep");
    // A sweep point whose gains cannot be built stops the campaign before anything is written.
    let sweep = "name = \"sw\"\nruns = 4\nbackend = \"cpu\"\n[sweep]\niyy_scale = [1.0, 1e-6]\n";
    let out = d.join("sweep");
    let e = run(&spec_file(&d, sweep), &opts(&out)).unwrap_err();
    println!("sweep: {e:#}");
    assert!(
        !out.exists(),
        "nothing written for a sweep that cannot be built"
    );
}

#[test]
fn a_draw_outside_its_domain_is_not_flown_but_marked_invalid_input() {
    // A draw that still leaves its domain is not flown: status invalid_input.
    let spec = Spec::parse(SMALL, "s").unwrap();
    let mut devs = vec![deviations(&spec, 0), deviations(&spec, 1)];
    devs[1][11] = -3.0; // density x -2
    assert_eq!(
        domain_violation(spec.vehicle, &devs[1]),
        Some("density_scale")
    );
    let params: Vec<_> = devs
        .iter()
        .map(|d| run_params(spec.vehicle, d, spec.alpha_constraint))
        .collect();
    let (sched, _, _) = reference_and_schedule(
        &cache(),
        ascentmc::model::VehicleDef::als(),
        Variant::Paper,
        1.0,
    )
    .unwrap();
    let res = fly_chunk(
        &CpuBackend::default(),
        &sched,
        &Default::default(),
        &spec.sim_settings(),
        &params,
        &devs,
    )
    .unwrap();
    assert_eq!(res[0].status, ascentmc::sim::Status::Ok);
    assert_eq!(res[1].status, ascentmc::sim::Status::InvalidInput);
    assert!(res[1].m_f.is_nan() && res[1].steps == 0);
}

#[test]
fn a_damaged_part_is_found_named_and_run_again() {
    let d = tmp("damaged");
    let spec = spec_file(&d, SMALL);
    let out = d.join("out");
    run(&spec, &opts(&out)).unwrap();
    let good = read_runs(&out).unwrap();
    let p1 = out.join("runs/part-00001.parquet");
    let p2 = out.join("runs/part-00002.parquet");
    let bytes = std::fs::read(&p1).unwrap();
    std::fs::write(&p1, &bytes[..bytes.len() / 2]).unwrap(); // truncated
    let mut b2 = std::fs::read(&p2).unwrap();
    let k = b2.len() / 3;
    b2[k] ^= 0x10; // one flipped bit inside the data
    std::fs::write(&p2, &b2).unwrap();
    let e = write_report(&out, false).unwrap_err();
    assert!(e.contains("part-0000") && e.contains("--resume"), "{e}");
    let o = resume(&spec, &out).unwrap();
    assert_eq!(
        o.chunks_repaired, 2,
        "both damaged parts found and run again"
    );
    assert!(o.complete);
    tables_equal(&read_runs(&out).unwrap(), &good);
    let left: Vec<_> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(left.is_empty());
}

#[test]
fn report_refuses_what_is_not_one_complete_campaign() {
    let d = tmp("report");
    let spec = spec_file(&d, SMALL);
    let out = d.join("results").join("small");
    run(&spec, &opts(&out)).unwrap();
    let runs = out.join("runs");
    write_report(&out, false).unwrap();
    // Duplicated part.
    std::fs::copy(
        runs.join("part-00000.parquet"),
        runs.join("part-00009.parquet"),
    )
    .unwrap();
    let e = write_report(&out, false).unwrap_err();
    assert!(
        e.contains("part-00009") && e.contains("not one of this campaign's 4 parts"),
        "{e}"
    );
    // The old report was of runs the folder no longer holds as they were: removed, and said.
    assert!(e.contains("report.md") && e.contains("removed"), "{e}");
    for f in ["report.md", "report.html", "summary.json"] {
        assert!(!out.join(f).exists(), "stale {f} removed");
    }
    std::fs::remove_file(runs.join("part-00009.parquet")).unwrap();
    // Another campaign's part in place of one of ours.
    let other = d.join("other");
    run(
        &spec_file(&d, &SMALL.replace("seed = 11", "seed = 12")),
        &opts(&other),
    )
    .unwrap();
    let mine = std::fs::read(runs.join("part-00001.parquet")).unwrap();
    std::fs::copy(
        other.join("runs/part-00001.parquet"),
        runs.join("part-00001.parquet"),
    )
    .unwrap();
    let e = write_report(&out, false).unwrap_err();
    assert!(e.contains("belongs to another campaign"), "{e}");
    // `status` agrees with `report`: the foreign part is not counted done (exit 3).
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ascentmc"))
        .args(["status", out.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{text}");
    assert!(
        text.contains("3 done, 0 missing, 0 in flight, 1 damaged")
            && text.contains("part-00001: damaged (belongs to another campaign"),
        "{text}"
    );
    std::fs::write(runs.join("part-00001.parquet"), mine).unwrap();
    // Missing part: refused, or reported as partial with the count at the top.
    std::fs::remove_file(runs.join("part-00003.parquet")).unwrap();
    let e = write_report(&out, false).unwrap_err();
    assert!(
        e.contains("48 of 60 runs") && e.contains("--partial"),
        "{e}"
    );
    write_report(&out, true).unwrap();
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.lines()
            .take(4)
            .any(|l| l.contains("Partial: 48 of 60 runs")),
        "{md}"
    );
    // The parent folder is not a campaign.
    let e = write_report(&d.join("results"), false).unwrap_err();
    assert!(
        e.contains("not a campaign folder") && e.contains("small"),
        "{e}"
    );
}

#[test]
fn failed_writes_leave_no_temporaries_and_errors_print_once() {
    let d = tmp("writes");
    // A write that fails at the rename (the target is a non-empty folder) leaves nothing.
    let target = d.join("taken");
    std::fs::create_dir_all(target.join("inside")).unwrap();
    assert!(ascentmc::output::write_atomic(&target, b"data").is_err());
    let mut t = Table::default();
    t.push_f64("x", vec![1.0]);
    assert!(t.write_parquet(&target).is_err());
    let left: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    // Errors once, with their chain; an unreadable spec without a made-up location.
    let bin = env!("CARGO_BIN_EXE_ascentmc");
    let bad = spec_file(
        &d,
        "name = \"x\"\nruns = 10\n[dispersions]\nv0_mps = { dist = \"normal\", sigma = -1.0 }\n",
    );
    let o = std::process::Command::new(bin)
        .args(["campaign", bad.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(err.matches("sigma must be >= 0").count(), 1, "{err}");
    assert!(
        err.contains("dispersions.v0_mps.sigma: "),
        "the key in full: {err}"
    );
    // A uniform too wide for f64 names the domain, not "probability NaN".
    let huge = spec_file(
        &d,
        "name = \"x\"\nruns = 10\n[dispersions]\nv0_mps = { dist = \"uniform\", lo = -1e308, hi = 1e308 }\n",
    );
    let o = std::process::Command::new(bin)
        .args(["campaign", huge.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err.contains("dispersions.v0_mps: ")
            && err.contains("physical domain")
            && !err.contains("NaN"),
        "{err}"
    );
    let o = std::process::Command::new(bin)
        .args(["campaign", "/nonexistent/spec.toml"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("/nonexistent/spec.toml: ") && !err.contains(":0:0"),
        "{err}"
    );
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}

#[test]
fn status_says_which_chunks_are_done_missing_or_damaged_per_shard() {
    use ascentmc::campaign::execution::manifest::{chunk_states, ChunkState};
    let d = tmp("status");
    let spec = spec_file(&d, SMALL);
    let out = d.join("out");
    run(
        &spec,
        &CampaignOptions {
            max_chunks: Some(2),
            ..opts(&out)
        },
    )
    .unwrap();
    let p0 = out.join("runs/part-00000.parquet");
    let b = std::fs::read(&p0).unwrap();
    std::fs::write(&p0, &b[..b.len() - 10]).unwrap();
    let (m, points) = chunk_states(&out).unwrap();
    assert_eq!(m.chunks(), 4);
    let st = &points[0];
    assert!(
        matches!(st.state(0), ChunkState::Damaged { .. }),
        "{:?}",
        st.state(0)
    );
    assert_eq!(st.state(1), ChunkState::Done);
    assert_eq!(
        (st.state(2), st.state(3)),
        (ChunkState::Missing, ChunkState::Missing)
    );
    assert_eq!(st.found.len(), 2, "only the chunks with a file are kept");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ascentmc"))
        .args(["status", out.to_str().unwrap(), "--shards", "2"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(3),
        "a damaged folder: exit 3; {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        text.contains("shard 0/2: 0 done, 1 missing, 0 in flight, 1 damaged")
            && text.contains("shard 1/2: 1 done, 1 missing"),
        "{text}"
    );
    assert!(text.contains("--resume"), "{text}");
    // The line to finish with names the folder's own spec (this spec names no vehicle file).
    assert!(
        text.contains(&format!(
            "finish with: ascentmc campaign {} --runs {} --out",
            out.join("spec.toml").display(),
            m.runs()
        )),
        "{text}"
    );
    // Without the damaged part (moved away), the folder is incomplete: exit 4; finished, 0.
    std::fs::remove_file(&p0).unwrap();
    let status = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_ascentmc"))
            .args(["status", out.to_str().unwrap()])
            .output()
            .unwrap()
            .status
            .code()
    };
    assert_eq!(
        status(),
        Some(4),
        "missing chunks: exit 4 (2 is a usage error)"
    );
    resume(&spec, &out).unwrap();
    assert_eq!(status(), Some(0), "every chunk done: exit 0");
}

#[test]
fn a_watched_campaign_counts_its_runs_and_stops_between_chunks() {
    use ascentmc::campaign::{run_text, Watch};
    use std::sync::Arc;
    let d = tmp("watch");
    let out = d.join("out");
    // A stop asked before the first chunk: the folder is set up, nothing is flown.
    let w = Arc::new(Watch::default());
    w.stop();
    let o = run_text(
        SMALL,
        &d.join("<string>"),
        &CampaignOptions {
            watch: Some(w.clone()),
            ..opts(&out)
        },
    )
    .unwrap();
    assert!(o.stopped && !o.complete && o.chunks_run == 0, "{o:?}");
    assert_eq!(w.progress(), (0, 60));
    // Resumed under a new watch: every run counted, the campaign the file's.
    let w = Arc::new(Watch::default());
    let o = run_text(
        SMALL,
        &d.join("<string>"),
        &CampaignOptions {
            resume: true,
            watch: Some(w.clone()),
            ..opts(&out)
        },
    )
    .unwrap();
    assert!(o.complete && !o.stopped && o.chunks_run == 4, "{o:?}");
    assert_eq!(w.progress(), (60, 60));
    let whole = d.join("whole");
    run(&spec_file(&d, SMALL), &opts(&whole)).unwrap();
    tables_equal(&read_runs(&out).unwrap(), &read_runs(&whole).unwrap());
    // Text that is not a spec: the error names the origin and the place.
    let e = run_text(
        "runs = \"many\"\n",
        &d.join("<string>"),
        &opts(&d.join("bad")),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("<string>:1:"), "{e}");
}

#[test]
fn a_long_description_is_kept_once_not_copied_into_every_part() {
    let d = tmp("description");
    let long = "x".repeat(5_000_000);
    for (k, literal) in [
        ("basic", format!("\"{long}\"")),
        ("multiline", format!("\"\"\"\n{long}\n\"\"\"")),
    ] {
        let text = format!(
            "name = \"described\"\ndescription = {literal}\nruns = 10\nchunk = 5\nbackend = \
             \"cpu\"\n\n[dispersions]\nv0_mps = {{ dist = \"normal\", sigma = 1.0 }}\n"
        );
        let out = d.join(k);
        run(&spec_file(&d, &text), &opts(&out)).unwrap();
        for c in 0..2 {
            let part = out.join(format!("runs/part-0000{c}.parquet"));
            let bytes = std::fs::metadata(&part).unwrap().len();
            assert!(bytes < 200_000, "{k}: part {c} is {bytes} bytes");
            let t = Table::read_parquet(&part).unwrap();
            let copy = t.meta_value("spec").unwrap();
            let described = Spec::parse(&text, "x").unwrap().description.len();
            assert!(described >= 5_000_000);
            assert!(
                copy.contains(&format!(
                    "description = \"(a description of {described} bytes: see the campaign \
                    folder's spec.toml)\""
                )),
                "{k}: {}",
                &copy[..200.min(copy.len())]
            );
            // The part's copy is still the spec: it parses to the same campaign.
            let again = Spec::parse(copy, "part").expect("the part's spec parses");
            assert_eq!(again.runs, 10);
            assert_eq!(
                again.dispersions,
                Spec::parse(&text, "x").unwrap().dispersions
            );
        }
        // The folder's spec.toml keeps the description whole.
        assert_eq!(
            std::fs::read_to_string(out.join("spec.toml")).unwrap(),
            text,
            "{k}"
        );
    }
}

#[test]
fn a_report_that_cannot_be_written_says_the_runs_are_safe_and_names_the_folder() {
    let d = tmp("unwritable");
    let spec = spec_file(&d, SMALL);
    let out = d.join("out");
    run(
        &spec,
        &CampaignOptions {
            max_chunks: Some(2),
            ..opts(&out)
        },
    )
    .unwrap();
    // The report cannot be written (report.md is taken by a folder): the campaign finishes its
    // runs, then says they are safe and how to make the report.
    std::fs::create_dir_all(out.join("report.md/taken")).unwrap();
    let bin = |args: &[&str]| {
        let (code, _, err) = common::ascentmc(args);
        (Some(code), err)
    };
    let (o, s) = (out.to_str().unwrap(), spec.to_str().unwrap());
    let (code, err) = bin(&["campaign", s, "--out", o, "--resume", "--backend", "cpu"]);
    assert_ne!(code, Some(0), "{err}");
    assert!(
        err.contains("report.md") && err.contains("every run is done and safe"),
        "{err}"
    );
    assert!(
        err.contains(&format!("make the report again with `ascentmc report {o}`")),
        "{err}"
    );
    assert_eq!(read_runs(&out).unwrap().rows(), 60, "the runs are there");
    std::fs::remove_dir_all(out.join("report.md")).unwrap();
    assert_eq!(bin(&["report", o]).0, Some(0), "the report made again");
    // A folder that cannot be written is named as the folder, not by a hidden temporary. (As
    // root permissions do not bind: there a file in the folder's place stands for it.)
    let ro = d.join("readonly");
    std::fs::create_dir_all(&ro).unwrap();
    let mut p = std::fs::metadata(&ro).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut p, 0o555);
    std::fs::set_permissions(&ro, p).unwrap();
    let target = if std::fs::write(ro.join("probe"), b"").is_err() {
        ro.join("report.md")
    } else {
        let file = d.join("a_file");
        std::fs::write(&file, b"").unwrap();
        file.join("report.md")
    };
    let e = ascentmc::output::write_atomic(&target, b"x")
        .unwrap_err()
        .to_string();
    let folder = target.parent().unwrap().display().to_string();
    assert!(
        e.starts_with(&format!("{folder} (writing report.md): ")) && !e.contains(".tmp"),
        "{e}"
    );
}

/// The histories are written while the chunks fly: where they cannot be (histories.parquet is
/// taken by a folder) the campaign still flies every run, then fails naming the file; once the
/// folder is gone, --resume writes them and flies nothing again.
#[test]
fn histories_that_cannot_be_written_are_named_after_the_runs_are_flown() {
    let d = tmp("histories_unwritable");
    let spec = spec_file(&d, SMALL);
    let out = d.join("out");
    std::fs::create_dir_all(out.join("histories.parquet/taken")).unwrap();
    let e = run(&spec, &opts(&out)).unwrap_err().to_string();
    assert!(e.contains("histories.parquet"), "{e}");
    assert_eq!(read_runs(&out).unwrap().rows(), 60, "the runs are there");
    assert!(
        !out.join("report.md").exists(),
        "no report without the histories"
    );
    std::fs::remove_dir_all(out.join("histories.parquet")).unwrap();
    let o = resume(&spec, &out).unwrap();
    assert_eq!((o.chunks_run, o.chunks_skipped), (0, 4));
    assert!(out.join("histories.parquet").is_file());
    assert!(out.join("report.md").is_file());
}
