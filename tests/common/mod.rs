//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The test data shipped with the repository (tests/data/).
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("data")
}

/// True when the environment demands a GPU (CI): "no adapter" is then a failure, not a skip.
pub fn gpu_required() -> bool {
    std::env::var("ASCENTMC_REQUIRE_GPU")
        .map(|v| v == "1")
        .unwrap_or(false)
}

/// Rows of `tests/data/model_points.csv` (independent test values, tests/data/README.md) as
/// name -> value maps, in file order.
pub fn model_points() -> Vec<std::collections::BTreeMap<String, f64>> {
    let path = data_dir().join("model_points.csv");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(
                    l.split(',')
                        .map(|v| v.trim().parse::<f64>().expect("number")),
                )
                .collect()
        })
        .collect()
}

/// The GPU context for a GPU test: prints the adapter line; without an adapter, None (the
/// test skips with a message) unless ASCENTMC_REQUIRE_GPU=1, where it panics.
pub fn gpu_context() -> Option<ascentmc::gpu::GpuContext> {
    match ascentmc::gpu::GpuContext::new() {
        Ok(c) => {
            println!("GPU adapter: {}", c.adapter_line());
            Some(c)
        }
        Err(e) if !gpu_required() => {
            println!("SKIPPED (no GPU adapter; set ASCENTMC_REQUIRE_GPU=1 to fail instead): {e}");
            None
        }
        Err(e) => panic!("ASCENTMC_REQUIRE_GPU=1 but no GPU: {e}"),
    }
}

/// A fresh temporary folder for one test (`prefix` names the test binary).
pub fn tmp_dir(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ascentmc-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The schedule cache the test binaries share (the reference is solved once per build).
pub fn schedule_cache() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("schedule-cache");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Two tables equal column by column, bit for bit.
pub fn tables_equal(a: &ascentmc::output::Table, b: &ascentmc::output::Table) {
    assert_eq!(a.columns.len(), b.columns.len());
    for ((n1, c1), (n2, c2)) in a.columns.iter().zip(&b.columns) {
        assert_eq!(n1, n2);
        assert_eq!(c1, c2, "column {n1}");
    }
}

/// The nominal reference and its gain build (default settings), solved once per test binary.
pub fn nominal() -> &'static (ascentmc::ocp::Reference, ascentmc::guidance::GainBuild) {
    use ascentmc::ocp::{Problem, Reference, SolveSettings};
    static R: std::sync::OnceLock<(Reference, ascentmc::guidance::GainBuild)> =
        std::sync::OnceLock::new();
    R.get_or_init(|| {
        let r =
            Reference::solve(&Problem::default(), &SolveSettings::default()).expect("reference");
        let b = ascentmc::guidance::build(&r, &ascentmc::guidance::ScheduleOptions::default())
            .expect("schedule");
        (r, b)
    })
}

/// Campaign options writing into `out` with the tests' shared schedule cache.
pub fn campaign_options(out: &std::path::Path) -> ascentmc::campaign::CampaignOptions {
    ascentmc::campaign::CampaignOptions {
        out: Some(out.to_path_buf()),
        cache: Some(schedule_cache()),
        ..Default::default()
    }
}

/// Write a spec's text as `dir/spec.toml`; its path.
pub fn write_spec(dir: &std::path::Path, text: &str) -> PathBuf {
    let p = dir.join("spec.toml");
    std::fs::write(&p, text).unwrap();
    p
}
