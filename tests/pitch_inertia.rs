//! Pitch inertia as a table over mass (model::pitch_inertia, docs/vehicle.md): the paper's
//! linear fit given as a table flies as the fit; a curved table is what the right-hand side
//! reads (its knots bit for bit, no overshoot between them), changes the flight, and flies alike on the scalar path and the lane engine (the GPU:
//! tests/gpu_parity.rs); bad tables are refused with their location.

mod common;

use ascentmc::guidance::{build, ScheduleOptions};
use ascentmc::model::definition::ALS_TOML;
use ascentmc::model::{Stage, Vehicle, VehicleDef};
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use ascentmc::sim::lanes::{fly_batch_lanes, LaneWidth};
use ascentmc::sim::{fly, RunParams, RunResult, SimSettings, Status};

fn def(text: &str, name: &str) -> &'static VehicleDef {
    VehicleDef::intern(VehicleDef::parse(text, name).expect("valid"))
}

/// The optimum, its gains and the nominal closed loop of `def`.
fn flown(def: &'static VehicleDef) -> (Reference, RunResult) {
    let r = Reference::solve(&Problem::of(def), &SolveSettings::default()).expect("optimum");
    let g = build(&r, &ScheduleOptions::default()).expect("gains");
    let s = SimSettings {
        gimbal_limit: def.gimbal_limit_deg.to_radians(),
        ..SimSettings::default()
    };
    let f = fly(
        &g.schedule,
        &Vehicle::of(def),
        &RunParams::nominal(def),
        &s,
        None,
    );
    (r, f)
}

#[test]
fn the_linear_fit_as_a_table_flies_as_the_fit() {
    let t = def(
        &common::als_with_iyy_table("als_iyy_line", &|_, _, fit| fit),
        "line.toml",
    );
    assert_eq!(t.inertia.tables.len(), 2);
    assert!(!t.inertia.linear);
    let (als, tab) = (Vehicle::default(), Vehicle::of(t));
    for (stage, k) in [(Stage::FIRST, 0), (Stage::at(1), 1)] {
        for m in [5.0e4, 3.0e5, 8.0e5, 1.2e6, 1.6e6] {
            let (a, b) = (als.iyy(stage, m), tab.iyy(stage, m));
            assert!((a - b).abs() <= 1e-12 * a, "stage {k}, m = {m}: {a} vs {b}");
        }
    }
    let (ra, ga) = common::nominal();
    let (rt, ft) = flown(t);
    let s = SimSettings {
        gimbal_limit: VehicleDef::als().gimbal_limit_deg.to_radians(),
        ..SimSettings::default()
    };
    let fa = fly(
        &ga.schedule,
        &als,
        &RunParams::nominal(VehicleDef::als()),
        &s,
        None,
    );
    let (dr, dm, dp) = (
        rt.last().m - ra.last().m,
        ft.m_f - fa.m_f,
        ft.perigee_alt - fa.perigee_alt,
    );
    println!("table of the fit - fit: optimum m_f {dr:+.2e} kg, closed loop m_f {dm:+.2e} kg, perigee {dp:+.2e} m");
    assert_eq!(ft.status, Status::Ok);
    assert!(dr.abs() < 1e-3, "optimum m_f: {dr}");
    assert!(
        dm.abs() < 1e-3 && dp.abs() < 1e-3,
        "closed loop: {dm} kg, {dp} m"
    );
}

#[test]
fn a_curved_table_is_what_the_vehicle_flies_on_every_cpu_engine() {
    let text = common::als_with_iyy_table("als_iyy_curved", &common::curved_iyy);
    let t = def(&text, "curved.toml");
    let v = Vehicle::of(t);
    // At the knots the file's values, bit for bit; between them within the curve's resolution.
    for (k, stage) in [Stage::FIRST, Stage::at(1)].into_iter().enumerate() {
        let tab = &t.inertia.tables[k];
        for (m, y) in tab.mass_kg.iter().zip(&tab.iyy_kgm2) {
            assert_eq!(v.iyy(stage, *m), *y, "stage {}, knot {m}", k + 1);
        }
        // Between them no overshoot: each cell stays within its knots' values.
        for w in 0..8 {
            let (m0, m1) = (tab.mass_kg[w], tab.mass_kg[w + 1]);
            let (y0, y1) = (tab.iyy_kgm2[w], tab.iyy_kgm2[w + 1]);
            for i in 1..100 {
                let y = v.iyy(stage, m0 + (m1 - m0) * i as f64 / 100.0);
                assert!(
                    y >= y0.min(y1) && y <= y0.max(y1),
                    "stage {}, cell {w}: {y}",
                    k + 1
                );
            }
        }
    }
    // The flight feels it: the pitch mode is slower mid-burn, the gains and the run differ.
    let (_, f) = flown(t);
    let (_, fa) = flown(VehicleDef::als());
    let (_, ga) = common::nominal();
    assert_eq!(f.status, Status::Ok);
    println!(
        "curved Iyy - fit, nominal closed loop: m_f {:+.3} kg, max |alpha| {:+.4} deg, max |q| {:+.4} deg/s",
        f.m_f - fa.m_f,
        (f.peaks.max_abs_alpha - fa.peaks.max_abs_alpha).to_degrees(),
        (f.peaks.max_abs_q - fa.peaks.max_abs_q).to_degrees()
    );
    let r = Reference::solve(&Problem::of(t), &SolveSettings::default()).unwrap();
    let g = build(&r, &ScheduleOptions::default()).unwrap();
    let (a, b) = (&ga.schedule, &g.schedule);
    assert_ne!(
        a.stage(Stage::FIRST).unwrap().columns,
        b.stage(Stage::FIRST).unwrap().columns,
        "the inner gains follow Iyy"
    );
    // Dispersed runs: the scalar path and the lane engine agree.
    let s = SimSettings {
        gimbal_limit: t.gimbal_limit_deg.to_radians(),
        ..SimSettings::default()
    };
    let base = RunParams::nominal(t);
    let runs: Vec<RunParams> = (0..24)
        .map(|i| {
            let mut p = base;
            p.iyy_scale = 0.6 + 0.05 * i as f64;
            p.m0 *= 1.0 + 0.002 * ((i % 5) as f64 - 2.0);
            p.alpha_constraint = i % 2 == 0;
            p
        })
        .collect();
    let lanes = fly_batch_lanes(&g.schedule, &v, &runs, &s, LaneWidth::detect());
    for (i, (p, l)) in runs.iter().zip(&lanes).enumerate() {
        let one = fly(&g.schedule, &v, p, &s, None);
        assert_eq!(one.status, l.status, "run {i}");
        assert!(
            (one.m_f - l.m_f).abs() < 1e-6 && (one.perigee_alt - l.perigee_alt).abs() < 1e-6,
            "run {i}: scalar {} kg {} m, lanes {} kg {} m",
            one.m_f,
            one.perigee_alt,
            l.m_f,
            l.perigee_alt
        );
    }
}

#[test]
fn bad_inertia_tables_are_refused_with_their_location_and_key() {
    let good = common::als_with_iyy_table("als_iyy_line", &|_, _, fit| fit);
    assert!(VehicleDef::parse(&good, "t.toml").is_ok());
    let line = 1 + good[..good.find("model = \"table\", mass_kg").unwrap()]
        .matches('\n')
        .count();
    let first_masses = |to: &str| {
        let at = good.find("mass_kg = [").unwrap() + "mass_kg = [".len();
        let end = at + good[at..].find(']').unwrap();
        format!("{}{to}{}", &good[..at], &good[end..])
    };
    let first_iyy = |to: &str| {
        let at = good.find("iyy_kgm2 = [").unwrap() + "iyy_kgm2 = [".len();
        let end = at + good[at..].find(']').unwrap();
        format!("{}{to}{}", &good[..at], &good[end..])
    };
    let cases: Vec<(String, &[&str])> = vec![
        (
            first_masses(&{
                let at = good.find("mass_kg = [").unwrap() + "mass_kg = [".len();
                let end = at + good[at..].find(']').unwrap();
                let mut m: Vec<&str> = good[at..end].split(", ").collect();
                m[1] = m[0];
                m.join(", ")
            }),
            &["stage.1.pitch_inertia.mass_kg[1]", "strictly increasing"],
        ),
        (
            first_masses("936518.0"),
            &["stage.1.pitch_inertia.mass_kg", "at least two masses"],
        ),
        (
            first_iyy("1.0e6, -2.0e6"),
            &["stage.1.pitch_inertia.iyy_kgm2[1]", "positive"],
        ),
        (
            first_iyy("1.0e6, inf"),
            &["stage.1.pitch_inertia.iyy_kgm2[1]", "finite"],
        ),
        (
            // Falling steeply towards burnout: the end slope crosses zero above the lowest mass.
            first_masses("1500000.0, 1569340.69").replacen(
                &first_iyy_values(&good),
                "1.0e6, 9.0e8",
                1,
            ),
            &["stage.1.pitch_inertia.mass_kg", "lowest mass", "end slope"],
        ),
        (
            good.replacen(
                "model = \"table\", mass_kg",
                "model = \"linear\", mass_kg",
                1,
            ),
            &["stage.1.pitch_inertia", "belong to model = \"table\""],
        ),
        (
            good.replacen("model = \"table\", mass_kg", "model = \"cad\", mass_kg", 1),
            &["stage.1.pitch_inertia.model", "unknown model \"cad\""],
        ),
        (
            good.replacen(", iyy_kgm2 = [", ", iyy_kgm = [", 1),
            &["iyy_kgm"],
        ),
        (
            ALS_TOML.replacen(", b_kgm2 = 2.62200e6", "", 1),
            &["stage.1.pitch_inertia.b_kgm2", "missing"],
        ),
    ];
    for (text, want) in cases {
        let e = VehicleDef::parse(&text, "t.toml")
            .expect_err(want[0])
            .to_string();
        assert!(e.starts_with("t.toml:"), "{e}");
        if want[0].starts_with("stage.1") && !want[0].ends_with("b_kgm2") {
            assert!(e.starts_with(&format!("t.toml:{line}:")), "{e}");
        }
        for w in want {
            assert!(e.contains(w), "{e}\nwants {w}");
        }
    }
}

/// The first stage's Iyy values as the file writes them.
fn first_iyy_values(text: &str) -> String {
    let at = text.find("iyy_kgm2 = [").unwrap() + "iyy_kgm2 = [".len();
    let end = at + text[at..].find(']').unwrap();
    text[at..end].to_string()
}
