//! `initial.flight_path_deg = "optimal"` (src/ocp/hand_over.rs): the optimum chooses the
//! hand-over flight-path angle. Its optimality is checked from outside the choice (fixed-angle
//! optima on either side have less final mass), with lambda_gamma(t0) = 0 and alpha(t0) = 0
//! at the chosen angle; the chosen vehicle flies its closed loop; bad values are refused.

use ascentmc::guidance::{build, ScheduleOptions};
use ascentmc::model::definition::{FlightPath, ALS_TOML};
use ascentmc::model::{Vehicle, VehicleDef};
use ascentmc::ocp::{hand_over, Problem, Reference, SolveSettings};
use ascentmc::sim::{fly, RunParams, SimSettings};

const GIVEN: &str = "flight_path_deg = 78.0";

fn optimal(text: &str, from: &str) -> &'static VehicleDef {
    assert!(text.contains(from), "{from}");
    let t = text.replacen(from, "flight_path_deg = \"optimal\"", 1);
    VehicleDef::intern(VehicleDef::parse(&t, "optimal.toml").expect("an optimal hand-over parses"))
}

/// m_f of the optimum of `def` handed over at `deg`.
fn m_f_at(def: &'static VehicleDef, deg: f64) -> f64 {
    let mut p = Problem::of(def);
    p.start.gamma = deg.to_radians();
    Reference::solve(&p, &SolveSettings::default())
        .expect("a fixed-angle optimum")
        .last()
        .m
}

#[test]
fn the_chosen_angle_is_the_best_hand_over_and_starts_at_zero_alpha() {
    let def = optimal(ALS_TOML, GIVEN);
    assert_eq!(def.initial.flight_path, FlightPath::Optimal);
    assert!(def.initial.flight_path_deg.is_nan(), "not chosen yet");
    let chosen = hand_over::choose(def).expect("the paper's vehicle has an optimal angle");
    assert_eq!(chosen.initial.flight_path, FlightPath::Chosen);
    assert_ne!(chosen.hash(), def.hash());
    assert!(
        std::ptr::eq(hand_over::choose(def).unwrap(), chosen),
        "one choice per vehicle"
    );
    let g = chosen.initial.flight_path_deg;
    assert!((60.0..90.0).contains(&g), "{g} deg");
    let r = Reference::solve(&Problem::of(chosen), &SolveSettings::default()).unwrap();
    let s0 = r.samples[0];
    assert!(
        s0.lambda[2].abs() < 1e-8,
        "lambda_gamma(t0) {}",
        s0.lambda[2]
    );
    // Appendix A's drag is even in alpha up to its trim coupling: alpha(t0) within 0.1 deg.
    assert!(
        s0.alpha.to_degrees().abs() < 0.1,
        "alpha(t0) {} deg",
        s0.alpha.to_degrees()
    );
    // Checked outside the choice: 1 deg either side, and the paper's given 78 deg, all carry
    // less to orbit than the chosen angle.
    let best = r.last().m;
    for other in [g - 1.0, g + 1.0, 78.0] {
        let m = m_f_at(def, other);
        assert!(m < best, "m_f {m} at {other} deg against {best} at {g} deg");
    }
}

#[test]
fn an_optimal_hand_over_flies_its_closed_loop_from_zero_alpha() {
    let def = optimal(ALS_TOML, GIVEN);
    let chosen = hand_over::choose(def).unwrap();
    let r = Reference::solve(&Problem::of(chosen), &SolveSettings::default()).unwrap();
    let b = build(&r, &ScheduleOptions::default()).expect("gains");
    let p = RunParams::nominal(chosen);
    assert_eq!(p.gamma0, chosen.initial.flight_path_deg.to_radians());
    assert_eq!(p.theta0, p.gamma0, "theta0 = gamma0: alpha(t0) = 0");
    let res = fly(
        &b.schedule,
        &Vehicle::of(chosen),
        &p,
        &SimSettings::default(),
        None,
    );
    assert_eq!(res.status.name(), "ok");
    assert!(
        (res.m_f - r.last().m).abs() < 500.0,
        "closed loop m_f {} against the optimum's {}",
        res.m_f,
        r.last().m
    );
}

#[test]
fn a_flight_path_angle_that_is_neither_a_number_nor_optimal_is_refused() {
    for (to, says) in [
        ("flight_path_deg = \"vertical\"", "got \"vertical\""),
        ("flight_path_deg = true", "got boolean"),
        ("flight_path_deg = 91.0", "within [-90, 90]"),
    ] {
        let t = ALS_TOML.replacen(GIVEN, to, 1);
        let e = VehicleDef::parse(&t, "v.toml").expect_err(to).to_string();
        assert!(e.contains("initial.flight_path_deg"), "{e}");
        assert!(e.contains(says), "{to}: {e}");
    }
}

#[test]
fn an_optimal_hand_over_that_no_angle_can_fly_names_the_physical_cause() {
    // The three-stage example with almost no propellant in its last stage: no angle of the
    // grid flies its first guess to the orbit, and the refusal says why in delta-v.
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("vehicles/three_stage.toml")).unwrap();
    let heavy = text.replace("burnout_mass_kg = 2300.0", "burnout_mass_kg = 13000.0");
    let def = optimal(&heavy, "flight_path_deg = 84.0");
    let e = hand_over::choose(def)
        .expect_err("no propellant")
        .to_string();
    assert!(
        e.contains("delta-v") || e.contains("has not the propellant"),
        "a physical reason: {e}"
    );
    assert!(!e.contains("NaN"), "{e}");
}
