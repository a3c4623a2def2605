//! Epsilon studies (`[study]`): the spec's axis, the study's table and fits against points
//! flown alone with `simulate`, Table 7.4 at its three points against `ascentmc paper`, and a
//! study of every shipped vehicle.

mod common;
use ascentmc::campaign::Spec;
use ascentmc::report::order_fit::{fit, OrderFit};
use common::ascentmc;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A study spec of the paper's vehicle and the paper's law as printed (or `vehicle` and the
/// default law), `runs` runs of one small dispersion, with the `[study]` body `study`.
fn spec_text(name: &str, vehicle: Option<&Path>, runs: usize, study: &str) -> String {
    let v = vehicle.map_or("unlimited_attitude = true\n".into(), |v| {
        format!("vehicle = \"{}\"\n", v.display())
    });
    format!(
        "name = \"{name}\"\n{v}runs = {runs}\nchunk = {runs}\nseed = 3\nbackend = \"cpu\"\n\
        alpha_constraint = true\n[study]\n{study}\n\
        [dispersions]\nv0_mps = {{ dist = \"normal\", sigma = 1.0 }}\n\
        m0_kg = {{ dist = \"normal\", sigma = 500.0 }}\n"
    )
}

/// Run the study of `text` in a fresh folder `name`; the campaign folder.
fn study(name: &str, text: &str) -> PathBuf {
    let dir = common::tmp_dir("study", name);
    let spec = common::write_spec(&dir, text);
    let out = dir.join("out");
    let (code, _, err) = ascentmc(&[
        "campaign",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    out
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn order_fit(v: &Value) -> OrderFit {
    let pair = |k: &str| {
        v[k].as_array()
            .map(|a| (a[0].as_f64().unwrap(), a[1].as_f64().unwrap()))
    };
    OrderFit {
        limit: v["limit"].as_f64().unwrap(),
        limit_ci95: pair("limit_ci95"),
        coefficient: v["coefficient"].as_f64().unwrap(),
        coefficient_half_width: v["coefficient_half_width"].as_f64(),
        next_coefficient: v["next_coefficient"].as_f64().unwrap(),
        order: v["order"].as_f64().unwrap(),
        order_ci95: pair("order_ci95"),
        points: v["points"].as_u64().unwrap() as usize,
        eps_range: pair("eps_range").unwrap(),
        rms_residual: v["rms_residual"].as_f64().unwrap(),
        at_bound: v["at_bound"].as_bool().unwrap(),
    }
}

#[test]
fn the_study_axis_is_checked_and_gives_its_iyy_scales() {
    let parse = |study: &str| Spec::parse(&spec_text("s", None, 10, study), "s.toml");
    let s = parse("epsilon = { from = 0.1, to = 3.16227766, points = 13 }").unwrap();
    let k = s.sweep.as_ref().unwrap().iyy_scale.clone();
    assert_eq!(k.len(), 13);
    assert_eq!((k[0], k[4], k[8], k[12]), (0.01, 0.1, 1.0, 10.0), "{k:?}");
    assert_eq!(k[1], 0.0177828, "six significant digits: {k:?}");
    let lin =
        parse("epsilon = { from = 0.5, to = 1.5, points = 5, spacing = \"linear\" }").unwrap();
    assert_eq!(
        lin.sweep.unwrap().iyy_scale,
        vec![0.25, 0.5625, 1.0, 1.5625, 2.25]
    );
    for (bad, says) in [
        (
            "epsilon = { from = 1.0, to = 0.5, points = 5 }",
            "from < to",
        ),
        (
            "epsilon = { from = 0.001, to = 1.0, points = 5 }",
            "0.01 <= from",
        ),
        (
            "epsilon = { from = 0.1, to = 40.0, points = 5 }",
            "to <= 31.6",
        ),
        ("epsilon = { from = 0.1, to = 1.0, points = 4 }", "5 to 64"),
        (
            "epsilon = { from = 0.1, to = 0.1000001, points = 9 }",
            "same epsilon",
        ),
        (
            "epsilon = { from = 0.1, to = 1.0, points = 5 }\nfit_below = 0",
            "positive",
        ),
        (
            "epsilon = { from = 0.1, to = 1.0, points = 5, spacing = \"cubic\" }",
            "cubic",
        ),
        (
            "epsilon = { from = 0.1, to = 1.0, points = 5 }\nroute = \"arm\"",
            "route",
        ),
        (
            "epsilon = { from = 0.1, to = 1.0, points = 5 }\ncollapse_runs = 200000",
            "at most 100000",
        ),
    ] {
        let e = parse(bad).expect_err(bad).to_string();
        assert!(e.contains(says) && e.contains("s.toml:"), "{bad}: {e}");
    }
    let both = format!(
        "{}[sweep]\niyy_scale = [1.0]\n",
        spec_text(
            "s",
            None,
            10,
            "epsilon = { from = 0.1, to = 1.0, points = 5 }"
        )
    );
    let e = Spec::parse(&both, "s.toml").unwrap_err().to_string();
    assert!(e.contains("no [sweep]"), "{e}");
}

#[test]
fn an_epsilon_study_fits_the_orders_that_points_flown_alone_give() {
    let out = study(
        "fits",
        &spec_text(
            "fits",
            None,
            16,
            "epsilon = { from = 0.1, to = 1.0, points = 9 }",
        ),
    );
    let summary = json(&out.join("summary.json"));
    let table = ascentmc::output::Table::read_parquet(&out.join("study.parquet")).unwrap();
    assert_eq!(table.rows(), 9);
    assert_eq!(table.f64("eps").unwrap()[8], 1.0);
    assert_eq!(summary["fit_points"], 9);
    // The nominal closed loop flown alone at eight other epsilons between the study's.
    let target = ascentmc::model::VehicleDef::als()
        .target_orbit()
        .perigee_alt
        / 1e3;
    let mut alone: Vec<[f64; 4]> = Vec::new();
    for eps in [0.115f64, 0.15, 0.2, 0.27, 0.36, 0.48, 0.65, 0.88] {
        let k = format!("{}", eps * eps);
        let (code, o, err) = ascentmc(&[
            "simulate",
            "--iyy-scale",
            &k,
            "--gains-iyy-scale",
            &k,
            "--alpha-constraint",
            "--unlimited-attitude",
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        let r: Value = serde_json::from_str(&o).unwrap();
        let f = |k: &str| r[k].as_f64().unwrap();
        alone.push([
            eps,
            f("point_mass_m_f_kg") - f("m_f_kg"),
            f("alpha_at_staging_deg"),
            f("perigee_km") - target,
        ]);
    }
    for (j, column) in [
        "nominal_penalty_kg",
        "nominal_alpha_at_staging_deg",
        "nominal_perigee_miss_km",
    ]
    .iter()
    .enumerate()
    {
        let ours = order_fit(&summary["fits"][column]);
        let theirs = fit(&alone.iter().map(|p| (p[0], p[j + 1])).collect::<Vec<_>>()).unwrap();
        println!(
            "{column}: study {}; alone {}",
            ours.describe("y", ""),
            theirs.describe("y", "")
        );
        // The same limit and order within the interval of their difference.
        assert!(
            ours.agrees(&theirs),
            "{column}: {ours:?} against {theirs:?}"
        );
        assert!(
            ours.order > 0.8 && ours.order < 1.2,
            "first order: {ours:?}"
        );
    }
    // The page says it, and draws every point's nominal loop.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("nominal penalty = "), "{md}");
    assert!(out.join("study_nominal_theta_deg.svg").is_file());
    assert!(out.join("reduced_optimum.parquet").is_file());
}

#[test]
fn the_study_reproduces_table_7_4_at_its_three_points() {
    let out = study(
        "table74",
        &spec_text(
            "table74",
            None,
            8,
            "epsilon = { from = 0.316227766, to = 3.16227766, points = 5 }",
        ),
    );
    let (code, o, err) = ascentmc(&["paper", "--json"]);
    assert_eq!(code, 0, "{err}");
    let paper: Value = serde_json::from_str(&o).unwrap();
    let rows = paper["rows"].as_array().unwrap();
    for (k, case) in [
        (0.1, "eps_b / sqrt(10) (Iyy / 10)"),
        (1.0, "eps_b"),
        (10.0, "eps_b x sqrt(10) (Iyy x 10)"),
    ] {
        let row = rows
            .iter()
            .find(|r| r["table"] == "7.4" && r["case"] == case)
            .unwrap();
        let nominal =
            &json(&out.join(format!("iyy_{k}")).join("campaign.json"))["nominal_closed_loop"];
        let d = |a: &str, b: &str| {
            (nominal[a].as_f64().unwrap() - row["ours"][b].as_f64().unwrap()).abs()
        };
        assert!(d("m_f_kg", "m_f_kg") < 1e-3, "{case}: m_f {nominal} {row}");
        assert!(d("perigee_km", "perigee_km") < 1e-6, "{case}: perigee");
        assert!(d("apogee_km", "apogee_km") < 1e-6, "{case}: apogee");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Table 7.4 at its three points"), "{md}");
    // The collapse check: at eps_b the moment-arm route is the Iyy route's vehicle, so every
    // paired run is the same up to the engines' kernels (the check flies the scalar path with
    // the platform's libm, the campaign the lane engine's polynomials: 1e-9 kg, 1e-12 km).
    let t = ascentmc::output::Table::read_parquet(&out.join("study.parquet")).unwrap();
    let col = |c: &str| t.f64(c).unwrap();
    let at = col("eps").iter().position(|e| *e == 1.0).unwrap();
    assert_eq!(col("collapse_runs"), vec![8.0; 5]);
    assert_eq!(col("collapse_paired")[at], 8.0);
    for c in [
        "collapse_dm_f_kg",
        "collapse_dalpha_at_staging_deg",
        "collapse_dperigee_km",
    ] {
        let (m, h) = (col(&format!("{c}_mean"))[at], col(&format!("{c}_ci95"))[at]);
        assert!(m.abs() < 1e-7 && h < 1e-7, "{c}: {m} +- {h}");
    }
    assert_eq!(col("collapse_arm_scale")[0], 10.0);
    let arm = ascentmc::output::Table::read_parquet(&out.join("iyy_0.1").join("collapse.parquet"))
        .unwrap();
    assert_eq!(arm.rows(), 8);
    assert!(
        md.contains("## Collapse: epsilon through the moment arm"),
        "{md}"
    );
}

#[test]
fn a_study_runs_for_every_shipped_vehicle() {
    let mut vehicles = common::shipped_vehicles();
    vehicles.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("vehicles/als.toml"));
    for v in vehicles {
        let name = v.file_stem().unwrap().to_string_lossy().to_string();
        let out = study(
            &name,
            &spec_text(
                &name,
                Some(&v),
                4,
                "epsilon = { from = 0.3, to = 3.0, points = 5 }",
            ),
        );
        let s = json(&out.join("summary.json"));
        assert_eq!(s["points"].as_array().unwrap().len(), 5, "{name}");
        for p in s["points"].as_array().unwrap() {
            assert_eq!(p["successes"], p["runs"], "{name}: every run flies: {p}");
        }
        let pen = &s["fits"]["nominal_penalty_kg"];
        assert!(pen["order"].as_f64().is_some(), "{name}: {pen}");
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        assert!(!md.contains("NaN"), "{name}: {md}");
        println!(
            "{name}: {}",
            order_fit(pen).describe("nominal penalty", "kg")
        );
    }
}
