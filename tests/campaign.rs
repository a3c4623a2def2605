//! Dispersion campaigns: bad specs rejected with their location (and nothing written),
//! reproducible sampling, kill-and-resume and 4-way shards equal the uninterrupted campaign,
//! pyarrow reads the parts, the epsilon sweep's qualitative finding as a statistic.

mod common;

use ascentmc::backend::BackendChoice;
use ascentmc::campaign::analysis::report::read_runs;
use ascentmc::campaign::definition::sampling::deviations;
use ascentmc::campaign::{run, CampaignOptions, Spec};
use ascentmc::output::Table;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    common::tmp_dir("campaign", name)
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
gamma0_deg = { dist = "uniform", lo = -0.2, hi = 0.2 }
iyy_scale = { dist = "truncated_normal", sigma = 0.05, lo = -0.1, hi = 0.1 }
cd_scale = { dist = "normal", sigma = 0.05 }
m0_kg = { dist = "fixed", value = 100.0 }
"#;

fn write_spec(dir: &Path, text: &str) -> PathBuf {
    common::write_spec(dir, text)
}

fn opts(out: &Path) -> CampaignOptions {
    common::campaign_options(out)
}

/// Specs that must be refused: what is wrong, the spec text, the line:column the error names
/// and the field it names.
const BAD_SPECS: [(&str, &str, &str, &str); 14] = [
    (
        "gimbal limit not a number",
        "name = \"x\"\nruns = 10\ngimbal_limit_deg = \"wide\"\n",
        "3:20",
        "gimbal_limit_deg",
    ),
    (
        "gimbal limit zero",
        "name = \"x\"\nruns = 10\ngimbal_limit_deg = 0\n",
        "3:20",
        "gimbal_limit_deg",
    ),
    (
        "step below 1 ms",
        "name = \"x\"\nruns = 10\n[integration]\ndt = 1e-9\n",
        "4:1",
        "integration.dt",
    ),
    (
        "step budget zero",
        "name = \"x\"\nruns = 10\n[integration]\nmax_steps = 0\n",
        "4:1",
        "integration.max_steps",
    ),
    (
        "unknown key",
        "name = \"x\"\nruns = 10\nbogus = 3\n",
        "3:1",
        "bogus",
    ),
    (
        "wrong type",
        "name = \"x\"\nruns = \"ten\"\n",
        "2:8",
        "runs",
    ),
    ("runs <= 0", "name = \"x\"\nruns = 0\n", "2:8", "runs"),
    (
        "sigma < 0",
        "name = \"x\"\nruns = 10\n[dispersions]\nv0_mps = { dist = \"normal\", sigma \
        = -1.0 }\n",
        "4:10",
        "dispersions.v0_mps",
    ),
    (
        "lo >= hi",
        "name = \"x\"\nruns = 10\n[dispersions]\nh0_m = { dist = \"uniform\", lo = \
        5.0, hi = 1.0 }\n",
        "4:8",
        "dispersions.h0_m",
    ),
    (
        "unknown parameter",
        "name = \"x\"\nruns = 10\n[dispersions]\nwind_mps = { dist = \
        \"normal\", sigma = 1.0 }\n",
        "4:1",
        "dispersions.wind_mps",
    ),
    (
        "unknown distribution",
        "name = \"x\"\nruns = 10\n[dispersions]\nv0_mps = { dist = \
        \"cauchy\", sigma = 1.0 }\n",
        "4:",
        "v0_mps",
    ),
    (
        "name over 255 bytes",
        "name = \"aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\"\nruns = 10\n",
        "1:8",
        "name",
    ),
    (
        "a nested key of the wrong type",
        "name = \"x\"\nruns = 10\n[dispersions]\nh0_m = { dist = \"normal\", sigma = \"a\" }\n",
        "4:8",
        "dispersions.h0_m.sigma: invalid type: string \"a\"",
    ),
    (
        "a whole number past 64 bits",
        "name = \"x\"\nruns = 99999999999999999999\n",
        "2:8",
        "runs: 99999999999999999999 is too large: whole numbers here are at most \
        9223372036854775807",
    ),
];

#[test]
fn bad_specs_are_rejected_with_file_line_column_and_field_and_nothing_is_written() {
    for (what, text, at, field) in BAD_SPECS {
        let dir = tmp(&format!(
            "bad-{}",
            what.replace(' ', "_").replace(['<', '=', '>'], "")
        ));
        let spec = write_spec(&dir, text);
        let out = dir.join("out");
        let err = run(&spec, &opts(&out)).expect_err(what).to_string();
        println!("{what}: {err}");
        assert!(
            err.starts_with(&spec.display().to_string()),
            "{what}: names the file: {err}"
        );
        assert!(
            err.contains(&format!(":{at}")),
            "{what}: line:column {at}: {err}"
        );
        assert!(
            err.contains(field),
            "{what}: names the field {field}: {err}"
        );
        assert!(!out.exists(), "{what}: nothing written");
    }
}

#[test]
fn run_i_draws_from_seed_and_i_alone() {
    let a = Spec::parse(SMALL, "a").unwrap();
    let mut b = a.clone();
    b.runs = 5000;
    b.chunk = 7;
    for i in [0usize, 1, 17, 59] {
        assert_eq!(deviations(&a, i), deviations(&b, i), "run {i}");
    }
    let mut c = a.clone();
    c.seed = 12;
    assert_ne!(deviations(&a, 3), deviations(&c, 3));
    // Sobol: the same (seed, i) gives the same point whatever the campaign size.
    let s1 = Spec::parse(
        &SMALL
            .replace("\"mc\"", "\"sobol\"")
            .replace("runs = 60", "runs = 64"),
        "s",
    )
    .unwrap();
    let mut s2 = s1.clone();
    s2.runs = 1024;
    assert_eq!(deviations(&s1, 5), deviations(&s2, 5));
    // Truncated normals stay inside their bounds (drawn by inverse CDF, never clamped to the edge).
    let mut edge = 0;
    for i in 0..2000 {
        let d = deviations(&b, i)[6];
        assert!((-0.1..=0.1).contains(&d));
        if d.abs() == 0.1 {
            edge += 1;
        }
    }
    assert_eq!(edge, 0);
}

fn tables_equal(a: &Table, b: &Table) {
    common::tables_equal(a, b)
}

#[test]
fn killed_and_resumed_campaign_equals_the_uninterrupted_one() {
    let dir = tmp("resume");
    let spec = write_spec(&dir, SMALL);
    let full = dir.join("full");
    let o = run(&spec, &opts(&full)).unwrap();
    assert!(o.complete && o.chunks_run == 4);
    let part = dir.join("part");
    // A "kill" after two chunks: two parts on disk, one chunk lost in flight.
    let o = run(
        &spec,
        &CampaignOptions {
            max_chunks: Some(2),
            ..opts(&part)
        },
    )
    .unwrap();
    assert!(!o.complete && o.chunks_run == 2);
    std::fs::write(
        part.join("runs").join("part-00002.parquet.tmp"),
        b"half-written",
    )
    .unwrap();
    // Without --resume the folder is refused; with it the campaign finishes.
    assert!(run(&spec, &opts(&part))
        .unwrap_err()
        .to_string()
        .contains("--resume"));
    let o = run(
        &spec,
        &CampaignOptions {
            resume: true,
            ..opts(&part)
        },
    )
    .unwrap();
    assert!(o.complete && o.chunks_run == 2 && o.chunks_skipped == 2);
    tables_equal(&read_runs(&full).unwrap(), &read_runs(&part).unwrap());
    assert!(full.join("report.md").exists() && full.join("summary.json").exists());
}

#[test]
fn four_shards_together_equal_the_unsharded_campaign() {
    let dir = tmp("shards");
    let spec = write_spec(&dir, SMALL);
    let full = dir.join("full");
    run(&spec, &opts(&full)).unwrap();
    let sharded = dir.join("sharded");
    for i in 0..4 {
        let o = run(
            &spec,
            &CampaignOptions {
                shard: Some((i, 4)),
                resume: true,
                ..opts(&sharded)
            },
        )
        .unwrap();
        assert_eq!(o.chunks_run, 1, "shard {i}");
    }
    tables_equal(&read_runs(&full).unwrap(), &read_runs(&sharded).unwrap());
    assert!(
        sharded.join("report.md").exists(),
        "the shard that completes the campaign writes the report"
    );
}

#[test]
fn pyarrow_reads_the_runs_and_finds_the_columns() {
    let dir = tmp("pyarrow");
    let spec = write_spec(&dir, SMALL);
    let out = dir.join("out");
    run(&spec, &opts(&out)).unwrap();
    let script = format!(
        "import pyarrow.parquet as pq, pyarrow.dataset as ds\nt = ds.dataset('{}', \
            format='parquet').to_table()\nneed = \
            ['run_id','status','t_f_s','m_f_kg','perigee_km','apogee_km','a_re','e','max_qbar_pa','alpha_at_staging_deg','v0_mps','iyy_scale','success']\nmissing \
            = [c for c in need if c not in t.column_names]\nassert not missing, missing\nassert \
            t.num_rows == 60, t.num_rows\nmd = pq.read_metadata('{}').metadata\nassert b'spec' in \
            md and b'git_revision' in md and b'seed' in md, md.keys()\nprint('pyarrow', \
            t.num_rows, 'rows', len(t.column_names), 'columns')\n",
        out.join("runs").display(),
        out.join("runs").join("part-00000.parquet").display()
    );
    let py = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let r = std::process::Command::new(&py)
        .arg("-c")
        .arg(&script)
        .output();
    match r {
        Ok(o) if o.status.success() => println!("{}", String::from_utf8_lossy(&o.stdout).trim()),
        Ok(o) => {
            let err = String::from_utf8_lossy(&o.stderr);
            if err.contains("No module named 'pyarrow'")
                && std::env::var("ASCENTMC_REQUIRE_PYARROW").as_deref() != Ok("1")
            {
                println!(
                    "SKIPPED: pyarrow not installed (set ASCENTMC_REQUIRE_PYARROW=1 to fail \
                    instead)"
                );
            } else {
                panic!("pyarrow read-back failed: {err}");
            }
        }
        Err(e) => panic!("cannot run {py}: {e}"),
    }
}

#[test]
fn epsilon_sweep_smallest_iyy_meets_alpha_zero_at_staging_best() {
    let dir = tmp("sweep");
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("dispersions/eps_sweep.toml"),
    )
    .unwrap();
    let spec = write_spec(&dir, &text);
    let out = dir.join("out");
    let o = run(
        &spec,
        &CampaignOptions {
            runs: Some(192),
            backend: Some(BackendChoice::Cpu),
            ..opts(&out)
        },
    )
    .unwrap();
    assert!(o.complete);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for p in v["points"].as_array().unwrap() {
        println!(
            "Iyy x {}: mean |alpha(ts)| = {:.4} deg over {} runs",
            p["sweep_iyy_scale"],
            p["mean_abs_alpha_at_staging_deg"].as_f64().unwrap(),
            p["reached_orbit"]
        );
    }
    assert_eq!(v["best_alpha_at_staging_iyy_scale"].as_f64(), Some(0.1));
    assert!(out.join("report.md").exists() && out.join("alpha_at_staging_vs_epsilon.svg").exists());
}

#[test]
fn the_shipped_specs_validate() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("dispersions");
    let mut specs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    specs.sort();
    assert!(specs.len() >= 9, "{specs:?}");
    for p in specs {
        let f = p.file_name().unwrap().to_string_lossy().to_string();
        let s = Spec::load(&p).unwrap_or_else(|e| panic!("{e}"));
        println!(
            "{f}: {} runs, {} dispersed parameters, {} cases",
            s.runs,
            s.dispersions.len(),
            s.cases.len()
        );
    }
}

#[test]
fn the_gpu_backend_drops_into_a_campaign() {
    if ascentmc::gpu::GpuContext::new().is_err() {
        assert!(!common::gpu_required(), "ASCENTMC_REQUIRE_GPU=1 but no GPU");
        println!("SKIPPED: no GPU adapter");
        return;
    }
    let dir = tmp("gpu");
    let spec = write_spec(&dir, SMALL);
    let (c, g) = (dir.join("cpu"), dir.join("gpu"));
    run(
        &spec,
        &CampaignOptions {
            backend: Some(BackendChoice::Cpu),
            ..opts(&c)
        },
    )
    .unwrap();
    run(
        &spec,
        &CampaignOptions {
            backend: Some(BackendChoice::Gpu),
            ..opts(&g)
        },
    )
    .unwrap();
    let (a, b) = (read_runs(&c).unwrap(), read_runs(&g).unwrap());
    assert_eq!(a.get("status"), b.get("status"));
    let worst = a
        .f64("perigee_km")
        .unwrap()
        .iter()
        .zip(b.f64("perigee_km").unwrap())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f64, f64::max);
    // The adapter column: rayon on the CPU, the adapter's name on the GPU (as `bench --json`).
    let adapter = |t: &Table| match t.get("adapter") {
        Some(ascentmc::output::Column::Str(v)) => v[0].clone(),
        other => panic!("adapter column: {other:?}"),
    };
    assert_eq!(adapter(&a), "rayon");
    assert_ne!(adapter(&b), "rayon");
    let gm = Table::read_parquet(&g.join("runs/part-00000.parquet")).unwrap();
    assert_eq!(
        gm.meta_value("backend"),
        Some("gpu"),
        "the part names its backend"
    );
    let mode = gm
        .meta_value("backend_mode")
        .expect("the part names the shader precision");
    // The campaign flies the default step control in still air: a run may take a round-off
    // step decision (a gimbal crossing, a node interval's error near 1) apart on the two
    // sides, and from there they differ by the integration error. That is what
    // tests/gpu_parity.rs bounds for every run of its set (kink_tolerance, in metres).
    let (t64, t32) = common::parity::kink_tolerance("perigee_m");
    let tol = 1e-3 * if mode.starts_with("f64") { t64 } else { t32 };
    println!("GPU ({mode}) vs CPU campaign: worst |d perigee| {worst:.3e} km");
    assert!(worst < tol, "perigee differs by {worst} km ({mode})");
    assert_eq!(
        a.f64("v0_mps"),
        b.f64("v0_mps"),
        "same sampled inputs on both backends"
    );
}
