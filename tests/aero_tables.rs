//! Tabulated aerodynamics (model::aero_table, docs/vehicle.md): the shipped `als_tabulated.toml`
//! is Appendix A sampled, and flies as `als.toml` does (the optimum within 1 kg, the closed loop
//! within 5 kg); bad tables are refused with their location; a flight that leaves a table ends
//! `out_of_table` on every engine unless the table lets it clamp below a dynamic pressure, and
//! an optimum that leaves it is refused; stages may fly different models.

mod common;

use ascentmc::commands::aero_table::{aero_table, parse_knots};
use ascentmc::guidance::{build, ScheduleOptions};
use ascentmc::model::definition::ALS_TOML;
use ascentmc::model::{Stage, Vehicle, VehicleDef};
use ascentmc::ocp::start::StartError;
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use ascentmc::sim::{fly, fly_batch, RunParams, SimSettings, Status};

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tabulated() -> &'static VehicleDef {
    VehicleDef::load(&root().join("vehicles/als_tabulated.toml")).expect("als_tabulated.toml")
}

/// The ALS file with its `[aerodynamics]` block replaced by `block`.
fn als_with_aero(block: &str) -> String {
    let from = "[aerodynamics]\nmodel = \"appendix_a\"";
    let start = ALS_TOML.find(from).expect("als.toml's [aerodynamics]");
    let end = start + ALS_TOML[start..].find('\n').unwrap() + 1;
    let end = end + ALS_TOML[end..].find('\n').unwrap() + 1;
    format!("{}{block}\n{}", &ALS_TOML[..start], &ALS_TOML[end..])
}

/// Appendix A sampled over `mach` x `alpha` knots, as an `[aerodynamics]` block.
fn sampled(mach: &str, alpha: &str) -> String {
    aero_table(
        None,
        1,
        &parse_knots(mach).unwrap().0,
        &parse_knots(alpha).unwrap().0,
        "test",
    )
    .unwrap()
}

#[test]
fn the_shipped_table_is_appendix_a_at_its_knots() {
    let t = tabulated();
    assert_eq!(t.aero.tables.len(), 1, "both stages fly one table");
    assert!(!t.aero.appendix_a);
    assert_eq!(t.stages[0].aero_table, Some(0));
    assert_eq!(t.stages[1].aero_table, Some(0));
    let tab = &t.aero.tables[0];
    let als = Vehicle::of(VehicleDef::als());
    for (i, &m) in tab.mach.iter().enumerate() {
        for (j, &a) in tab.alpha_deg.iter().enumerate() {
            let ([cl, cd, cm], _) = als.coefficients(Stage::FIRST, m, a);
            assert_eq!(
                (tab.cl[i][j], tab.cd[i][j], tab.cm[i][j]),
                (cl, cd, cm),
                "Mach {m}, alpha {a}"
            );
        }
    }
    // Everything but the aerodynamics is als.toml's.
    let mut a = VehicleDef::als().clone();
    let mut b = t.clone();
    a.aero = Default::default();
    b.aero = Default::default();
    for s in a.stages.iter_mut().chain(b.stages.iter_mut()) {
        s.aero_table = None;
    }
    (a.name, a.description) = (b.name.clone(), b.description.clone());
    (a.file, a.text) = (b.file.clone(), b.text.clone());
    assert_eq!(a, b);
    // Between the knots the table is Appendix A within what the grid resolves.
    let v = Vehicle::of(t);
    let mut worst = [0.0f64; 3];
    for i in 0..640 {
        let m = 0.05 * i as f64 + 0.0123;
        for a in [-17.3, -2.2, 0.4, 3.7, 9.1, 21.6] {
            let (x, out) = v.coefficients(Stage::FIRST, m, a);
            let (y, _) = als.coefficients(Stage::FIRST, m, a);
            assert!(!out);
            for k in 0..3 {
                worst[k] = worst[k].max((x[k] - y[k]).abs());
            }
        }
    }
    println!("largest |table - Appendix A| (C_L, C_D, C_M): {worst:?}");
    assert!(worst[0] < 1e-9, "C_L is bilinear: exact");
    assert!(worst[1] < 5e-3 && worst[2] < 5e-3, "{worst:?}");
}

#[test]
fn the_tabulated_als_flies_as_the_als() {
    let s = SolveSettings::default();
    let t = tabulated();
    let (ra, ga) = common::nominal();
    let rt = Reference::solve(&Problem::of(t), &s).expect("the tabulated optimum");
    let dm = rt.last().m - ra.last().m;
    println!(
        "optimum m_f: als {:.4} kg, als_tabulated {:.4} kg ({dm:+.4} kg); residual {:.1e}",
        ra.last().m,
        rt.last().m,
        rt.residual_norm
    );
    assert!(dm.abs() < 1.0, "the reference within 1 kg: {dm}");
    let gt = build(&rt, &ScheduleOptions::default()).expect("gains");
    let sim = SimSettings {
        gimbal_limit: t.gimbal_limit_deg.to_radians(),
        ..SimSettings::default()
    };
    let fa = fly(
        &ga.schedule,
        &Vehicle::default(),
        &RunParams::nominal(VehicleDef::als()),
        &sim,
        None,
    );
    let ft = fly(
        &gt.schedule,
        &Vehicle::of(t),
        &RunParams::nominal(t),
        &sim,
        None,
    );
    assert_eq!(ft.status, Status::Ok);
    let dm = ft.m_f - fa.m_f;
    println!(
        "closed loop m_f: als {:.4} kg, als_tabulated {:.4} kg ({dm:+.4} kg); perigee {:+.2} m",
        fa.m_f,
        ft.m_f,
        ft.perigee_alt - fa.perigee_alt
    );
    assert!(dm.abs() < 5.0, "the nominal closed loop within 5 kg: {dm}");
}

/// The block with the first value of coefficient `key`'s first row replaced by `to`.
fn first_value(block: &str, key: &str, to: &str) -> String {
    let open = format!("{key} = [\n  [");
    let at = block.find(&open).unwrap() + open.len();
    let end = at + block[at..].find(',').unwrap();
    format!("{}{to}{}", &block[..at], &block[end..])
}

#[test]
fn bad_tables_are_refused_with_their_location_and_key() {
    let good = sampled("0:0.5:2", "-10:10:10");
    assert!(VehicleDef::parse(&als_with_aero(&good), "t.toml").is_ok());
    let line = |needle: &str| {
        let text = als_with_aero(&good);
        1 + text[..text.find(needle).unwrap()].matches('\n').count()
    };
    let cases: Vec<(String, String, &[&str])> = vec![
        (
            good.replace("mach = [0e0, 5e-1,", "mach = [0e0, 0e0,"),
            format!("t.toml:{}:", line("mach = [")),
            &["aerodynamics.mach[1]", "strictly increasing"],
        ),
        (
            good.replace("alpha_deg = [-1e1, 0e0, 1e1]", "alpha_deg = [1e1]"),
            format!("t.toml:{}:", line("alpha_deg = [")),
            &["aerodynamics.alpha_deg", "at least two knots"],
        ),
        (
            good.replacen("cd = [\n  [", "cd = [\n  [1.0, ", 1),
            format!("t.toml:{}:", line("cd = [") + 1),
            &[
                "aerodynamics.cd[0]",
                "one value per alpha knot",
                "4 values for 3",
            ],
        ),
        (
            good.replacen("cl = [\n", "cl = [\n  [0.0, 0.0, 0.0],\n", 1),
            format!("t.toml:{}:", line("cl = [")),
            &["aerodynamics.cl", "one row per Mach knot", "6 rows for 5"],
        ),
        (
            first_value(&good, "cd", "-0.1"),
            format!("t.toml:{}:", line("cd = [") + 1),
            &["aerodynamics.cd[0][0]", "non-negative"],
        ),
        (
            first_value(&good, "cm", "nan"),
            format!("t.toml:{}:", line("cm = [") + 1),
            &["aerodynamics.cm[0][0]", "finite"],
        ),
        (
            good.replace("model = \"table\"", "model = \"appendix_a\""),
            format!("t.toml:{}:", line("[aerodynamics]")),
            &["belong to model = \"table\""],
        ),
        (
            good.replace("model = \"table\"", "model = \"datcom\""),
            String::new(),
            &[
                "aerodynamics.model",
                "unknown model \"datcom\"",
                "\"table\"",
            ],
        ),
        (
            {
                let at = good.find("cm = [").unwrap();
                good[..at].to_string()
            },
            String::new(),
            &["aerodynamics.cm", "missing"],
        ),
        (
            format!("{good}clamp_below_qbar_pa = -5\n"),
            String::new(),
            &["aerodynamics.clamp_below_qbar_pa", "non-negative"],
        ),
    ];
    for (block, at, words) in &cases {
        let e = VehicleDef::parse(&als_with_aero(block), "t.toml")
            .err()
            .unwrap_or_else(|| panic!("accepted: {words:?}"))
            .to_string();
        assert!(e.starts_with(at.as_str()), "{e}\n  expected at {at}");
        for w in *words {
            assert!(e.contains(w), "{e}\n  expected '{w}'");
        }
    }
    // A stage's own table is checked the same way, named by its stage.
    let stage2 = format!(
        "{ALS_TOML}\n{}",
        good.replace("[aerodynamics]", "[stage.aerodynamics]")
            .replace("mach = [0e0, 5e-1,", "mach = [1e0, 5e-1,")
    );
    let e = VehicleDef::parse(&stage2, "t.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("stage.2.aerodynamics.mach[1]") && e.contains("strictly increasing"),
        "{e}"
    );
}

#[test]
fn a_flight_that_leaves_its_table_ends_out_of_table_on_every_engine() {
    // Appendix A tabulated for alpha in [-5, 12] deg only: the paper's optimum and closed loop
    // fly to 20 deg in stage 2, where the dynamic pressure is below about 830 Pa.
    let narrow = sampled(
        "0:0.05:3,1.3713067220255,3:0.1:6,6:0.5:12,12:1:32",
        "-5,0:4:12",
    );
    let strict = VehicleDef::intern(
        VehicleDef::parse(&als_with_aero(&narrow), "narrow.toml").expect("valid"),
    );
    match Reference::solve(&Problem::of(strict), &SolveSettings::default()) {
        Err(StartError::OutOfTable {
            stage, alpha_deg, ..
        }) => {
            assert_eq!(stage, 2);
            assert!(alpha_deg > 12.0, "{alpha_deg}");
        }
        other => panic!(
            "an optimum outside its table must be refused: {:?}",
            other.map(|r| r.last().m)
        ),
    }
    // The paper's gains flown on it: dispersed runs leave the table.
    let (_, g) = common::nominal();
    let s = SimSettings {
        gimbal_limit: strict.gimbal_limit_deg.to_radians(),
        ..SimSettings::default()
    };
    let runs = |def: &'static VehicleDef| -> Vec<RunParams> {
        (0..16)
            .map(|i| {
                let mut p = RunParams::nominal(def);
                p.cm_scale = 0.7 + 0.04 * i as f64;
                p.alpha_constraint = i % 2 == 0;
                p
            })
            .collect()
    };
    let nominal = Vehicle::of(strict);
    let scalar = fly_batch(&g.schedule, &nominal, &runs(strict), &s);
    let width = ascentmc::sim::lanes::LaneWidth::detect();
    let lanes =
        ascentmc::sim::lanes::fly_batch_lanes(&g.schedule, &nominal, &runs(strict), &s, width);
    for (k, (a, b)) in scalar.iter().zip(&lanes).enumerate() {
        assert_eq!(a.status, Status::OutOfTable, "run {k}");
        assert_eq!(a.status, b.status, "run {k}: scalar vs lanes");
        assert!((a.t_f - b.t_f).abs() < 1e-6, "run {k}: where it ended");
    }
    println!(
        "runs end out_of_table at t = {:.1} to {:.1} s",
        scalar.iter().map(|r| r.t_f).fold(f64::INFINITY, f64::min),
        scalar.iter().map(|r| r.t_f).fold(0.0, f64::max)
    );
    if let Some(ctx) = common::gpu_context() {
        let eng = ascentmc::gpu::engine::GpuEngine::with_precision(ctx, None).expect("engine");
        let gpu = eng
            .run_batch(&g.schedule, &nominal, &runs(strict), &s)
            .expect("GPU");
        for (k, (a, b)) in scalar.iter().zip(&gpu).enumerate() {
            assert_eq!(a.status, b.status, "run {k}: cpu vs gpu");
            assert!(
                (a.t_f - b.t_f).abs() < 0.5,
                "run {k}: t_f {} vs {}",
                a.t_f,
                b.t_f
            );
        }
    }
    // A table whose clamp floor is above every dynamic pressure of the flight is flown clamped
    // wherever the flight leaves it, as its file asks: every run reaches orbit.
    let loose = VehicleDef::intern(
        VehicleDef::parse(
            &als_with_aero(&format!("{narrow}clamp_below_qbar_pa = 1e6\n")),
            "loose.toml",
        )
        .expect("valid"),
    );
    let flown = fly_batch(&g.schedule, &Vehicle::of(loose), &runs(loose), &s);
    for (k, f) in flown.iter().enumerate() {
        assert_eq!(f.status, Status::Ok, "run {k}");
    }
}

#[test]
fn stages_may_fly_different_aerodynamic_models() {
    // Stage 2 on a table of Appendix A (its own [stage.aerodynamics]), stage 1 on the model
    // itself: lanes in either stage side by side read each their own; the flight is the
    // paper's within the table's accuracy.
    // (Alpha to +-90 deg: runs with 20% less thrust fly their vacuum stage 2 steeper than
    // 30 deg, and a flight outside its table is not "ok".)
    let table = sampled(
        "0:0.05:3,1.3713067220255,3:0.1:6,6:0.5:12,12:1:32",
        "-90:10:90",
    );
    // (After the last [[stage]], [stage.aerodynamics] is that stage's.)
    let text = format!(
        "{ALS_TOML}\n{}",
        table.replace("[aerodynamics]", "[stage.aerodynamics]")
    );
    let def = VehicleDef::intern(VehicleDef::parse(&text, "mixed.toml").expect("valid"));
    assert!(def.aero.appendix_a);
    assert_eq!(def.stages[0].aero_table, None);
    assert_eq!(def.stages[1].aero_table, Some(0));
    assert_eq!(def.aero_model_name(), "appendix_a / table");
    let r = Reference::solve(&Problem::of(def), &SolveSettings::default()).expect("optimum");
    let (ra, ga) = common::nominal();
    assert!((r.last().m - ra.last().m).abs() < 1.0);
    let s = SimSettings {
        gimbal_limit: def.gimbal_limit_deg.to_radians(),
        ..SimSettings::default()
    };
    let runs: Vec<RunParams> = (0..24)
        .map(|i| {
            let mut p = RunParams::nominal(def);
            p.thrust_scale = 0.8 + 0.4 * ((i as f64 * 0.618).fract());
            p
        })
        .collect();
    let nominal = Vehicle::of(def);
    let scalar = fly_batch(&ga.schedule, &nominal, &runs, &s);
    let width = ascentmc::sim::lanes::LaneWidth::detect();
    let lanes = ascentmc::sim::lanes::fly_batch_lanes(&ga.schedule, &nominal, &runs, &s, width);
    let paper = fly_batch(&ga.schedule, &Vehicle::default(), &runs, &s);
    for (k, ((a, b), c)) in scalar.iter().zip(&lanes).zip(&paper).enumerate() {
        assert_eq!(a.status, b.status, "run {k}");
        assert!(
            (a.m_f - b.m_f).abs() < 1e-3,
            "run {k}: lanes as the scalar path"
        );
        assert_eq!(a.status, c.status, "run {k}: as the paper's vehicle");
        if a.status == Status::Ok {
            assert!(
                (a.m_f - c.m_f).abs() < 5.0,
                "run {k}: {} vs {}",
                a.m_f,
                c.m_f
            );
        }
    }
}
