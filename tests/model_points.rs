//! The Rust model against tests/data/model_points.csv, values from an independent
//! implementation of docs/model.md: every column, relative error <= 1e-14 (measured 1.1e-15:
//! the two implementations differ by the rounding of a few operations, nothing more).

mod common;

use ascentmc::model::{Stage, Vehicle};
use common::paper::RE;

fn rel_err(got: f64, want: f64) -> f64 {
    if want == 0.0 {
        got.abs()
    } else {
        ((got - want) / want).abs()
    }
}

#[test]
fn every_column_matches_the_independent_vectors() {
    let rows = common::model_points();
    assert_eq!(
        rows.len(),
        44,
        "expected the 44 flight conditions of vectors/README.md"
    );
    let veh = Vehicle::default();
    let mut worst = (0.0f64, String::new());
    for (i, row) in rows.iter().enumerate() {
        let stage = if row["stage"] == 1.0 {
            Stage::FIRST
        } else {
            Stage::at(1)
        };
        let r = RE + row["h_km"] * 1000.0;
        let f = veh.forces(stage, r, row["V_mps"], row["alpha_deg"].to_radians());
        let ours = [
            ("mach", f.mach),
            ("sound_speed", f.sound_speed),
            ("rho", f.density),
            ("pressure", f.pressure),
            ("qbar", f.qbar),
            ("CL", f.cl),
            ("CD", f.cd),
            ("CM", f.cm),
            ("thrust_total_N", f.thrust),
            ("lift_N", f.lift),
            ("drag_N", f.drag),
            ("moment_Nm", f.moment),
        ];
        for (name, got) in ours {
            let want = row[name];
            let e = rel_err(got, want);
            assert!(
                e <= 1e-14,
                "row {i} (h={} km, V={}, alpha={} deg, stage {}): {name} = {got:.17e}, vectors say \
                    {want:.17e} (rel {e:.2e})",
                row["h_km"], row["V_mps"], row["alpha_deg"], row["stage"]
            );
            if e > worst.0 {
                worst = (e, format!("{name} row {i}"));
            }
        }
    }
    println!(
        "model vs vectors: worst relative error {:.2e} ({})",
        worst.0, worst.1
    );
}

#[test]
fn printed_atmosphere_checks_of_model_md() {
    use ascentmc::model::atmosphere::*;
    let near = |x: f64, want: f64, rel: f64| ((x - want) / want).abs() < rel;
    assert!(near(sound_speed(0.0), 340.30, 1e-5));
    assert!(near(density(0.0), 1.2250, 1e-6));
    assert!(near(
        pressure(density(0.0), sound_speed(0.0)),
        1.0133e5,
        1e-4
    ));
    assert!(near(sound_speed(10.0), 291.28, 2e-5));
    assert!(near(density(10.0), 0.39227, 2e-5));
    assert!(near(density(50.0), 1.0502e-3, 1e-4));
    assert!(near(density(100.0), 2.394e-6, 1e-3));
    // R4: held constant above 160 km.
    assert_eq!(sound_speed(170.0), sound_speed(160.0));
    assert!(sound_speed(159.0) != sound_speed(160.0));
}

#[test]
fn scales_match_model_md() {
    let sc = ascentmc::model::Vehicle::default().scales();
    assert!((sc.velocity() - 7908.76).abs() < 0.01);
    assert!((sc.time() - 806.440).abs() < 0.001);
    let tau = sc.tau_p(sc.iyy_ref, 34.2);
    assert!((tau - 5.972).abs() < 0.001, "tau_p = {tau}");
    let eps = sc.epsilon(sc.iyy_ref, 34.2);
    assert!((eps - 0.00741).abs() < 0.00001, "eps = {eps}");
}

#[test]
fn target_orbit_matches_model_md() {
    let als = ascentmc::model::VehicleDef::als();
    let t = als.target_orbit();
    assert!((t.a / RE - 1.03339456).abs() < 1e-8, "a_f = {}", t.a / RE);
    assert!((t.e - 9.835412e-3).abs() < 1e-9, "e_f = {}", t.e);
    let back = ascentmc::model::OrbitElements::from_state(
        &als.planet,
        t.a * (1.0 - t.e),
        (common::paper::MU * (1.0 + t.e) / (t.a * (1.0 - t.e))).sqrt(),
        0.0,
    );
    assert!(
        (back.perigee_alt - 148_164.0).abs() < 1e-6 && (back.apogee_alt - 277_813.0).abs() < 1e-6,
        "{back:?}"
    );
}
