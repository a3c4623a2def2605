//! The reference trajectory: converged, consistent, Table 4.1, and robust (aerodynamic
//! scale 0.8 and 1.2, the eight starts of Table 6.1, the starts of Table 7.2).

mod common;

use ascentmc::model::Stage;
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use common::paper::RE;
use std::sync::OnceLock;

fn nominal() -> &'static Reference {
    static R: OnceLock<Reference> = OnceLock::new();
    R.get_or_init(|| {
        Reference::solve(&Problem::default(), &SolveSettings::default()).expect("nominal reference")
    })
}

fn assert_converged(r: &Reference, what: &str) {
    let s = r.summary();
    assert!(
        s.residual_norm <= 1e-10,
        "{what}: |F| = {:e}",
        s.residual_norm
    );
    assert!(
        s.h_jump_at_staging <= 1e-9 && s.h_final <= 1e-9,
        "{what}: H jump {:e}, H(tf) {:e}",
        s.h_jump_at_staging,
        s.h_final
    );
    assert!(
        s.legendre_clebsch_min > 0.0,
        "{what}: Legendre-Clebsch violated ({:e})",
        s.legendre_clebsch_min
    );
    let t = r.problem.target();
    assert!(
        ((s.a_re * RE - t.a) / t.a).abs() < 1e-10 && (s.e - t.e).abs() < 1e-10,
        "{what}: orbit a = {} Re, e = {}",
        s.a_re,
        s.e
    );
}

#[test]
fn nominal_reference_reproduces_table_4_1() {
    let r = nominal();
    assert_converged(r, "nominal");
    let s = r.summary();
    let t_stage = s.t_stage_s.expect("the paper's vehicle stages");
    println!(
        "nominal: m_f = {:.3} kg, t_f = {:.4} s, staging {:.4} s, max gimbal {:.3} deg at {:.1} s, \
            |F| = {:.1e}, {} Newton iterations, {:.2} s",
        s.m_f_kg, s.t_f_s, t_stage, s.max_gimbal_deg, s.max_gimbal_t_s, s.residual_norm, s.newton_iterations, s.solve_seconds
    );
    let p = ascentmc::paper::TABLE_4_1.values;
    assert!(
        (s.m_f_kg - p.m_f_kg).abs() <= 10.0,
        "m_f {} vs the paper's {}",
        s.m_f_kg,
        p.m_f_kg
    );
    // The orbit and mass the solved controls really fly to, by the independent re-integration
    // (not the solver's own residuals).
    let x = r.reintegrated_final_state();
    let el =
        ascentmc::model::OrbitElements::from_state(&r.problem.vehicle.def.planet, x[0], x[2], x[3]);
    let (dhp, dha, dmf) = (
        el.perigee_alt / 1e3 - p.perigee_km,
        el.apogee_alt / 1e3 - p.apogee_km,
        x[4] - s.m_f_kg,
    );
    println!(
        "re-integrated: perigee {:+.2e} km, apogee {:+.2e} km from the target; m_f {dmf:+.2e} \
        kg from the solve",
        dhp, dha
    );
    // Measured: 5.2e-7 km, 3.7e-6 km, 9.8e-9 kg (held at 3-5x).
    assert!(
        dhp.abs() < 2e-6 && dha.abs() < 1.5e-5 && dmf.abs() < 5e-8,
        "{dhp} {dha} {dmf}"
    );
    assert!(
        (t_stage - ascentmc::paper::STAGING_TIME_S).abs() < 1e-3,
        "staging at {t_stage}"
    );
    assert!(
        (s.max_gimbal_deg - ascentmc::paper::MAX_GIMBAL_DEG).abs() < 0.1
            && s.max_gimbal_t_s < t_stage,
        "max gimbal {} deg at {} s",
        s.max_gimbal_deg,
        s.max_gimbal_t_s
    );
}

#[test]
fn independent_reintegration_of_the_controls_agrees() {
    let c = nominal().reintegration_check();
    println!(
        "re-integration: |dr| = {:.2e} m, |dV| = {:.2e} m/s, |dgamma| = {:.2e} rad, |dm| = \
        {:.2e} kg",
        c[0], c[1], c[2], c[3]
    );
    assert!(
        // Measured: 5.1e-4 m, 1.5e-6 m/s, 2.3e-10 rad, 9.8e-9 kg (held at 2.6-5x).
        c[0] < 2e-3 && c[1] < 6e-6 && c[2] < 6e-10 && c[3] < 5e-8,
        "{c:?}"
    );
}

#[test]
fn output_rows_are_at_most_half_a_second_apart_and_staging_is_on_both_sides() {
    let r = nominal();
    let s = &r.samples;
    for w in s.windows(2) {
        assert!(
            w[1].t - w[0].t <= 0.5 + 1e-9,
            "gap {} s at t = {}",
            w[1].t - w[0].t,
            w[0].t
        );
        assert!(w[1].t >= w[0].t);
    }
    let i = r.stage2_index().expect("staging");
    assert_eq!(s[i - 1].stage, Stage::FIRST);
    assert!(
        (s[i].t - s[i - 1].t).abs() < 1e-9,
        "both sides of staging at the same time"
    );
    assert!(
        (s[i - 1].m - s[i].m - 98_582.0).abs() < 1e-6,
        "mass drop {}",
        s[i - 1].m - s[i].m
    );
}

#[test]
fn robust_to_aerodynamic_scale_from_scratch() {
    for k in [0.8, 1.2] {
        let p = Problem::default().with_aero_scale(k);
        let r = Reference::solve(&p, &SolveSettings::default())
            .unwrap_or_else(|e| panic!("aero scale {k}: {e}"));
        assert_converged(&r, &format!("aero scale {k}"));
        let m = r.summary().m_f_kg;
        println!("aero scale {k}: m_f = {m:.3} kg ({:.2} s)", r.solve_seconds);
        // More drag costs mass; less saves it.
        if k < 1.0 {
            assert!(m > nominal().summary().m_f_kg);
        } else {
            assert!(m < nominal().summary().m_f_kg);
        }
    }
}

fn perturbed(dh: f64, dv: f64, dg: f64, dm: f64) -> Problem {
    let mut p = Problem::default();
    let h0 = p.start.r - RE;
    p.start.r = RE + h0 * (1.0 + dh);
    p.start.v *= 1.0 + dv;
    p.start.gamma *= 1.0 + dg;
    p.start.m *= 1.0 + dm;
    p
}

#[test]
fn the_eight_starts_of_table_6_1_resolve_warm() {
    for (a, b, c) in ascentmc::guidance::noc::TABLE_6_1 {
        let p = perturbed(0.01 * a as f64, 0.01 * b as f64, 0.01 * c as f64, 0.0);
        let r = nominal()
            .resolve(&p)
            .unwrap_or_else(|e| panic!("Table 6.1 ({a},{b},{c}): {e}"));
        assert_converged(&r, &format!("Table 6.1 ({a},{b},{c})"));
        println!(
            "Table 6.1 ({a:+},{b:+},{c:+}): m_f = {:.3} kg, warm re-solve {:.3} s",
            r.summary().m_f_kg,
            r.solve_seconds
        );
    }
}

#[test]
fn the_starts_of_table_7_2_resolve_and_move_the_optimum_the_right_way() {
    let m0 = nominal().summary().m_f_kg;
    let cases = [
        ("+5% altitude", perturbed(0.05, 0.0, 0.0, 0.0)),
        ("+5% V0", perturbed(0.0, 0.05, 0.0, 0.0)),
        ("+5% gamma0", perturbed(0.0, 0.0, 0.05, 0.0)),
        ("+2% m0", perturbed(0.0, 0.0, 0.0, 0.02)),
    ];
    for (name, p) in cases {
        let r = nominal()
            .resolve(&p)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_converged(&r, name);
        let m = r.summary().m_f_kg;
        println!(
            "{name}: m_f = {m:.3} kg (optimum moves {:+.1} kg), warm re-solve {:.3} s",
            m - m0,
            r.solve_seconds
        );
        match name {
            // A faster, higher start saves propellant; a heavier vehicle burns longer to orbit
            // with more mass left (its extra mass is propellant).
            "+5% V0" | "+5% altitude" => assert!(m > m0, "{name}"),
            "+2% m0" => assert!(m > m0 + 1000.0, "{name}"),
            _ => {}
        }
    }
}

#[test]
fn warm_and_cold_solves_find_the_same_optimum() {
    let p = perturbed(0.0, 0.05, 0.0, 0.0);
    let warm = nominal().resolve(&p).expect("warm");
    let cold = Reference::solve(&p, &SolveSettings::default()).expect("cold");
    let (a, b) = (warm.summary().m_f_kg, cold.summary().m_f_kg);
    assert!((a - b).abs() < 1e-6, "warm {a} vs cold {b}");
}

#[test]
fn an_impossible_problem_fails_with_the_stage_named_not_a_panic() {
    // A third of the thrust cannot lift the vehicle to the orbit.
    let mut p = Problem::default();
    p.vehicle.thrust_scale = 0.3;
    let err = Reference::solve(&p, &SolveSettings::default())
        .expect_err("no orbit is reachable")
        .to_string();
    println!("impossible problem: {err}");
    assert!(
        err.contains("guess") || err.contains("shooting") || err.contains("continuation"),
        "{err}"
    );
}
