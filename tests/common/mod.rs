//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod parity;

use std::path::{Path, PathBuf};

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

/// The binary run with `args` and the shared schedule cache: (exit code, stdout, stderr).
pub fn ascentmc(args: &[&str]) -> (i32, String, String) {
    ascentmc_in(Path::new("."), args)
}

/// `ascentmc` run in the folder `cwd`.
pub fn ascentmc_in(cwd: &Path, args: &[&str]) -> (i32, String, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ascentmc"))
        .args(args)
        .current_dir(cwd)
        .env("ASCENTMC_CACHE_DIR", schedule_cache())
        .output()
        .expect("run ascentmc");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Two tables equal column by column, bit for bit (a null, read as NaN, equals a null).
pub fn tables_equal(a: &ascentmc::output::Table, b: &ascentmc::output::Table) {
    use ascentmc::output::Column;
    assert_eq!(a.columns.len(), b.columns.len());
    for ((n1, c1), (n2, c2)) in a.columns.iter().zip(&b.columns) {
        assert_eq!(n1, n2);
        match (c1, c2) {
            (Column::F64(x), Column::F64(y)) => {
                let bits = |v: &[f64]| -> Vec<Option<u64>> {
                    v.iter()
                        .map(|x| (!x.is_nan()).then(|| x.to_bits()))
                        .collect()
                };
                assert_eq!(bits(x), bits(y), "column {n1}");
            }
            _ => assert_eq!(c1, c2, "column {n1}"),
        }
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

/// The paper's vehicle as ../MODEL.md tabulates it (paper 2.1, Appendix A, R3, R5), typed here
/// from the spec so that the tests check `vehicles/als.toml` rather than read it back
/// (tests/vehicle_file.rs holds the file to these values bit for bit).
pub mod paper {
    /// Earth radius Re [m].
    pub const RE: f64 = 6_377_940.0;
    /// Surface gravity g0 [m/s^2].
    pub const G0: f64 = 9.807;
    /// mu = g0 Re^2 [m^3/s^2].
    pub const MU: f64 = G0 * RE * RE;
    /// Initial (full-fuel) mass m0 = m_t [kg].
    pub const M0: f64 = 1_569_340.69;
    /// Mass just before staging m_s- [kg].
    pub const M_STAGE_MINUS: f64 = 936_518.0;
    /// Mass dropped at staging [kg].
    pub const M_DROPPED_AT_STAGING: f64 = 98_582.0;
    /// Reference area S [m^2] and length cbar [m].
    pub const S_REF: f64 = 131.306369;
    pub const CBAR: f64 = 84.205877;
    /// Initial radius [m], speed [m/s], flight-path angle [deg].
    pub const R0: f64 = 6_378_833.0;
    pub const V0: f64 = 118.63;
    pub const GAMMA0_DEG: f64 = 78.0;
    /// Target perigee and apogee altitudes [m].
    pub const PERIGEE_TARGET: f64 = 148_164.0;
    pub const APOGEE_TARGET: f64 = 277_813.0;
    /// Per-engine vacuum thrust [N], exhaust velocity [m/s], exit area [m^2], engines.
    pub const TVAC_PER_ENGINE: f64 = 2_585_880.0;
    pub const EXHAUST_VELOCITY: f64 = 4217.0;
    pub const EXIT_AREA_PER_ENGINE: f64 = 3.751467368;
    pub const ENGINES_STAGE1: f64 = 10.0;
    pub const ENGINES_STAGE2: f64 = 3.0;
    /// Iyy = A m / m_t + B [kg m^2].
    pub const IYY_A: f64 = 5.47844e8;
    pub const IYY_B: f64 = 2.62200e6;
    pub const M_T: f64 = M0;
    /// Thrust moment arm l [m] (R3).
    pub const MOMENT_ARM: f64 = 34.2;
    /// Alpha-switch share of the stage-1 propellant (paper 7.4).
    pub const ALPHA_SWITCH_FRACTION: f64 = 0.95;
    /// Ratio of specific heats (Appendix A).
    pub const GAMMA_AIR: f64 = 1.4;

    /// The target orbit's semi-major axis [m] and eccentricity.
    pub fn target_a_e() -> (f64, f64) {
        let a = RE + 0.5 * (PERIGEE_TARGET + APOGEE_TARGET);
        (a, (APOGEE_TARGET - PERIGEE_TARGET) / (2.0 * a))
    }
}

/// The paper's vehicle file with other stage data (engines, areas, lengths, exit area, drag
/// factor, thrust): a vehicle no constant of the code knows, to check that the file's numbers
/// reach every engine. Kept for the process (VehicleDef::intern).
pub fn other_vehicle() -> &'static ascentmc::model::VehicleDef {
    let mut t = ascentmc::model::definition::ALS_TOML.to_string();
    for (from, to) in [
        ("name = \"als\"", "name = \"als_variant\""),
        ("engines = 10", "engines = 9"),
        ("engines = 3", "engines = 4"),
        ("reference_area_m2 = 131.306369", "reference_area_m2 = 97.5"),
        (
            "reference_length_m = 84.205877",
            "reference_length_m = 61.25",
        ),
        (
            "nozzle_exit_area_per_engine_m2 = 3.751467368",
            "nozzle_exit_area_per_engine_m2 = 2.9",
        ),
        ("drag_factor = 0.5", "drag_factor = 0.7"),
        ("b_kgm2 = 2.62200e6", "b_kgm2 = 4.1e6"),
    ] {
        assert!(t.contains(from), "{from}");
        t = t.replace(from, to);
    }
    let d = ascentmc::model::VehicleDef::parse(&t, "other_vehicle.toml").expect("valid");
    ascentmc::model::VehicleDef::intern(d)
}

/// The vehicle files shipped in vehicles/ other than the paper's (which every test flies).
pub fn shipped_vehicles() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("vehicles");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml") && !p.ends_with("als.toml"))
        .collect();
    v.sort();
    v
}

/// An `[atmosphere]` table body sampled from `f(h_km) = (density, speed of sound)` every 2 km
/// from 0 to 200 km, as a vehicle file writes it.
pub fn atmosphere_table_toml(f: &dyn Fn(f64) -> (f64, f64)) -> String {
    let h: Vec<f64> = (0..=100).map(|i| i as f64 * 2.0).collect();
    let col = |g: &dyn Fn(f64) -> f64| {
        h.iter()
            .map(|z| format!("{:?}", g(*z)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "model = \"table\"\naltitude_km = [{}]\ndensity_kgpm3 = [{}]\nsound_speed_mps = [{}]",
        col(&|z| z),
        col(&|z| f(z).0),
        col(&|z| f(z).1)
    )
}

/// The paper's vehicle named `name`, with each stage's linear Iyy fit replaced by a table of
/// `f(k, m, fit)` at nine masses over the stage's burn (stage 1: burnout to ignition; stage 2:
/// 10 t to ignition), `fit` being the paper's Iyy there, as a vehicle file writes it.
pub fn als_with_iyy_table(name: &str, f: &dyn Fn(usize, f64, f64) -> f64) -> String {
    let als = ascentmc::model::VehicleDef::als();
    let linear = "pitch_inertia = { model = \"linear\", a_kgm2 = 5.47844e8, b_kgm2 = 2.62200e6 }";
    let mut text = ascentmc::model::definition::ALS_TOML.replacen(
        "name = \"als\"",
        &format!("name = \"{name}\""),
        1,
    );
    for k in 0..2 {
        let s = &als.stages[k];
        let lo = s.burnout_mass.unwrap_or(1.0e4);
        let mass: Vec<f64> = (0..9)
            .map(|i| lo + (s.ignition_mass - lo) * i as f64 / 8.0)
            .collect();
        let col = |g: &dyn Fn(f64) -> f64| {
            mass.iter()
                .map(|m| format!("{:?}", g(*m)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let table = format!(
            "pitch_inertia = {{ model = \"table\", mass_kg = [{}], iyy_kgm2 = [{}] }}",
            col(&|m| m),
            col(&|m| f(k, m, als.iyy(k, m)))
        );
        let at = text.find(linear).expect("als.toml's linear Iyy fit");
        text.replace_range(at..at + linear.len(), &table);
    }
    text
}

/// The paper's Iyy `fit` at mass `m` in stage `k` (0-based) times a bulge of up to 30%
/// mid-burn, flat at the table's ends: a pitch inertia no line fits.
pub fn curved_iyy(k: usize, m: f64, fit: f64) -> f64 {
    let s = &ascentmc::model::VehicleDef::als().stages[k];
    let (lo, hi) = (s.burnout_mass.unwrap_or(1.0e4), s.ignition_mass);
    fit * (1.0 + 0.3 * (std::f64::consts::PI * (m - lo) / (hi - lo)).sin().powi(2))
}
