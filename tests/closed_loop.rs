//! Closed-loop flight on the CPU: step convergence, the adaptive check, events, statuses,
//! the paper's Tables 7.1-7.4 and the pitch-rate reference.

mod common;

use ascentmc::guidance::{build, GainBuild, ScheduleOptions};
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use ascentmc::sim::check::fly_adaptive;
use ascentmc::sim::{fly, RunParams, SimSettings, Status};
use common::paper::RE;
use std::sync::OnceLock;

fn setup() -> &'static (Reference, GainBuild, GainBuild) {
    static S: OnceLock<(Reference, GainBuild, GainBuild)> = OnceLock::new();
    S.get_or_init(|| {
        let r =
            Reference::solve(&Problem::default(), &SolveSettings::default()).expect("reference");
        let g = build(&r, &ScheduleOptions::default()).expect("schedule");
        let g10 = build(
            &r,
            &ScheduleOptions {
                iyy_scale: 0.1,
                ..ScheduleOptions::default()
            },
        )
        .expect("schedule Iyy/10");
        (r, g, g10)
    })
}

fn cases() -> Vec<(&'static str, RunParams, bool)> {
    let b = RunParams::default();
    let mut m = b;
    m.m0 *= 1.02;
    vec![
        ("nominal", b, false),
        (
            "alpha constraint",
            RunParams {
                alpha_constraint: true,
                ..b
            },
            false,
        ),
        (
            "Iyy / 10, alpha constraint",
            RunParams {
                alpha_constraint: true,
                iyy_scale: 0.1,
                ..b
            },
            true,
        ),
        ("+2% m0", m, false),
    ]
}

#[test]
fn halving_the_step_changes_the_orbit_by_less_than_10_m_and_the_mass_by_less_than_half_a_kg() {
    let (r, g, g10) = setup();
    let s = SimSettings::default();
    let half = SimSettings {
        dt: s.dt / 2.0,
        ..s
    };
    for (name, p, small_iyy) in cases() {
        let sc = if small_iyy {
            &g10.schedule
        } else {
            &g.schedule
        };
        let a = fly(sc, &r.problem.vehicle, &p, &s, None);
        let b = fly(sc, &r.problem.vehicle, &p, &half, None);
        let (dp, da, dm) = (
            (a.perigee_alt - b.perigee_alt).abs(),
            (a.apogee_alt - b.apogee_alt).abs(),
            (a.m_f - b.m_f).abs(),
        );
        println!(
            "{name}: dt {} vs {}: |d perigee| {dp:.2e} m, |d apogee| {da:.2e} m, |d m_f| {dm:.2e} \
                kg",
            s.dt, half.dt
        );
        assert!(
            a.status == Status::Ok && b.status == Status::Ok,
            "{name}: {:?} {:?}",
            a.status,
            b.status
        );
        // Held to a tenth of issue 23's accuracy bounds (perigee and apogee 1 m, m_f 0.01 kg):
        // the default steps are chosen to be within those (docs/performance.md, "Step
        // economy"); measured worst 6.1e-4 m and 2.2e-4 kg (nominal, dt 2 vs 1 s).
        assert!(
            dp < 0.1 && da < 0.1 && dm < 1e-3,
            "{name}: {dp} m, {da} m, {dm} kg"
        );
    }
}

#[test]
fn fixed_step_agrees_with_the_tight_adaptive_integrator() {
    let (r, g, g10) = setup();
    let s = SimSettings::default();
    for (name, p, small_iyy) in cases() {
        let sc = if small_iyy {
            &g10.schedule
        } else {
            &g.schedule
        };
        let a = fly(sc, &r.problem.vehicle, &p, &s, None);
        let (tf, mf, hp, ha) = fly_adaptive(sc, &r.problem.vehicle, &p, &s);
        println!(
            "{name}: RK4 vs DOPRI5: d t_f {:.2e} s, d m_f {:.2e} kg, d perigee {:.2e} m, d \
            apogee {:.2e} m",
            a.t_f - tf,
            a.m_f - mf,
            a.perigee_alt - hp,
            a.apogee_alt - ha
        );
        // Within issue 23's accuracy bounds (t_f 1 ms, m_f 0.01 kg, perigee and apogee 1 m),
        // which the default steps are chosen to meet: measured worst 1.4e-6 s, 2.6e-3 kg
        // (alpha constraint) and 4.0e-3 m (+2% m0), held at 2-70x.
        assert!(
            (a.t_f - tf).abs() < 1e-4
                && (a.m_f - mf).abs() < 6e-3
                && (a.perigee_alt - hp).abs() < 0.1
                && (a.apogee_alt - ha).abs() < 0.1,
            "{name}"
        );
    }
}

#[test]
fn the_run_ends_where_a_reaches_a_f_and_stages_at_the_staging_mass() {
    let (r, g, _) = setup();
    let mut hist = Vec::new();
    let res = fly(
        &g.schedule,
        &r.problem.vehicle,
        &RunParams::default(),
        &SimSettings::default(),
        Some(&mut hist),
    );
    let a_f = common::paper::target_a_e().0;
    // da/dt near insertion is ~5e4 m/s: 1 ms of time is ~50 m of a.
    assert!((res.a - a_f).abs() < 1.0, "a - a_f = {} m", res.a - a_f);
    let i = hist.iter().position(|h| h.stage == 2).expect("staging");
    assert!(
        (hist[i - 1].t - hist[i].t).abs() < 1e-12 && (hist[i - 1].x[4] - 936_518.0).abs() < 1e-6,
        "staging at m = {}",
        hist[i - 1].x[4]
    );
    assert!((hist[i].x[4] - (936_518.0 - 98_582.0)).abs() < 1e-6);
    assert!((res.t_stage - 103.1994).abs() < 1e-4);
}

#[test]
fn failing_runs_report_why_and_do_not_panic() {
    let (r, g, _) = setup();
    let s = SimSettings::default();
    // Far too little thrust: the vehicle falls back.
    let weak = RunParams {
        thrust_scale: 0.5,
        ..RunParams::default()
    };
    let a = fly(&g.schedule, &r.problem.vehicle, &weak, &s, None);
    assert!(
        matches!(a.status, Status::Crashed | Status::TimeLimit),
        "{:?}",
        a.status
    );
    // A pitch inertia so small and a moment so large that the gimbal sits at its limit.
    let wild = RunParams {
        cm_scale: 8.0,
        ..RunParams::default()
    };
    let b = fly(&g.schedule, &r.problem.vehicle, &wild, &s, None);
    assert_ne!(
        b.status,
        Status::Ok,
        "an 8x pitching moment must not fly clean ({:?}, saturated {} s)",
        b.status,
        b.saturated_time
    );
    println!(
        "thrust x0.5: {:?}; C_M x8: {:?} (saturated {:.1} s)",
        a.status, b.status, b.saturated_time
    );
}

/// A command step beyond the gimbal's travel (the vehicle handed over 25 deg off the reference
/// attitude: K_btheta x 25 deg against a 10 deg gimbal) is flown as a slew: the gimbal leaves
/// its limit at once, where the paper's law rests on it for most of a second. Within the
/// travel the two laws are one (the nominal run, bit for bit).
#[test]
fn a_command_step_beyond_the_gimbal_is_flown_as_a_slew() {
    let (r, g, _) = setup();
    let s = SimSettings::default();
    let mut paper = SimSettings::default();
    paper.law.unlimited_attitude = true;
    let mut p = RunParams::default();
    p.theta0 = p.gamma0 + 25f64.to_radians();
    let slew = fly(&g.schedule, &r.problem.vehicle, &p, &s, None);
    let step = fly(&g.schedule, &r.problem.vehicle, &p, &paper, None);
    println!(
        "25 deg off at t0: saturated {:.3} s as a slew, {:.3} s as the paper's step",
        slew.saturated_time, step.saturated_time
    );
    assert_eq!(slew.status, Status::Ok);
    assert!(step.saturated_time > 0.5, "{}", step.saturated_time);
    assert!(slew.saturated_time < 0.05, "{}", slew.saturated_time);
    let b = RunParams::default();
    let a = fly(&g.schedule, &r.problem.vehicle, &b, &s, None);
    let c = fly(&g.schedule, &r.problem.vehicle, &b, &paper, None);
    assert_eq!(a.m_f.to_bits(), c.m_f.to_bits());
    assert_eq!(a.t_f.to_bits(), c.t_f.to_bits());
}

#[test]
fn paper_tables_7_1_to_7_4() {
    let rep = ascentmc::studies::paper_tables(
        &SimSettings::default(),
        ascentmc::guidance::inner::Variant::Paper,
        ascentmc::model::VehicleDef::als(),
    )
    .expect("paper cases");
    for row in &rep.rows {
        println!(
            "{} {:<32} m_f {:+7.1} kg, perigee {:+.3} km, apogee {:+.3} km, direction {}",
            row.table,
            row.case,
            row.diff.m_f_kg,
            row.diff.perigee_km,
            row.diff.apogee_km,
            if row.direction_matches { "ok" } else { "WRONG" }
        );
        assert_eq!(row.status, "ok", "{} {}", row.table, row.case);
        assert!(
            row.direction_matches,
            "{} {}: mass change {} vs the paper's {}",
            row.table, row.case, row.mass_change_vs_optimum_kg, row.paper_mass_change_vs_optimum_kg
        );
        // The tolerances each row is held to (docs/validation.md gives the causes of the gaps):
        // 7.1 and 7.2 meet the 60 kg; the alpha-constraint rows (7.3, 7.4) sit ~75 kg
        // above the paper. Perigee/apogee: 7.1 and +2% m0 meet 0.3 km; the three +5% rows of
        // 7.2 and the constraint rows miss (our outer loop holds the orbit within 75 m).
        let (tol_m, tol_km) = match (row.table.as_str(), row.case.as_str()) {
            ("4.1", _) => (10.0, 0.01),
            ("7.1", _) | ("7.2", "+2% m0") => (60.0, 0.3),
            ("7.2", _) => (60.0, 0.9),
            _ => (80.0, 0.7),
        };
        assert!(
            row.diff.m_f_kg.abs() <= tol_m,
            "{} {}: m_f off by {} kg (held to {tol_m})",
            row.table,
            row.case,
            row.diff.m_f_kg
        );
        assert!(
            row.diff.perigee_km.abs() <= tol_km && row.diff.apogee_km.abs() <= tol_km,
            "{} {}: orbit off by {} / {} km (held to {tol_km})",
            row.table,
            row.case,
            row.diff.perigee_km,
            row.diff.apogee_km
        );
    }
    // Paper Fig. 7.32: the smallest Iyy meets alpha = 0 at staging best.
    let alpha = |case: &str| {
        rep.rows
            .iter()
            .find(|r| r.table == "7.4" && r.case == case)
            .unwrap()
            .alpha_at_staging_deg
            .unwrap()
            .abs()
    };
    let (small, mid, big) = (
        alpha("eps_b / sqrt(10) (Iyy / 10)"),
        alpha("eps_b"),
        alpha("eps_b x sqrt(10) (Iyy x 10)"),
    );
    println!("|alpha(ts)|: Iyy/10 {small:.3} deg, nominal {mid:.3} deg, Iyy x10 {big:.3} deg");
    assert!(small < mid && mid < big);
}

#[test]
fn pitch_rate_reference_recovers_the_feedback_mass_loss() {
    let (r, g, _) = setup();
    let s = SimSettings::default();
    let mut sq = s;
    sq.law.pitch_rate_reference = true;
    let opt = r.last().m;
    let plain = fly(
        &g.schedule,
        &r.problem.vehicle,
        &RunParams::default(),
        &s,
        None,
    );
    let with_q = fly(
        &g.schedule,
        &r.problem.vehicle,
        &RunParams::default(),
        &sq,
        None,
    );
    let recovered = (with_q.m_f - plain.m_f) / (opt - plain.m_f);
    println!(
        "feedback loses {:.1} kg against the point mass; the pitch-rate reference recovers \
        {:.1} kg ({:.0}%)",
        opt - plain.m_f,
        with_q.m_f - plain.m_f,
        100.0 * recovered
    );
    assert!(recovered > 0.5, "recovered {recovered}");
    let h = with_q.perigee_alt - (RE * 0.0 + common::paper::PERIGEE_TARGET);
    assert!(h.abs() < 100.0);
}

#[test]
fn the_alpha_rows_mass_gap_is_the_switch_point() {
    // The cause of the alpha-constraint rows' m_f gap, shown: switching when the mass is
    // within 5% of the staging mass (m = 1.05 m_s, 92.6% of the stage-1 propellant) instead of
    // at 95% of the propellant (docs/model.md, our default) brings all four rows within 60 kg.
    use common::paper::{M0, M_STAGE_MINUS};
    let f = (M0 - 1.05 * M_STAGE_MINUS) / (M0 - M_STAGE_MINUS);
    let s = SimSettings {
        alpha_switch_fraction: f,
        ..SimSettings::default()
    };
    let rep = ascentmc::studies::paper_tables(
        &s,
        ascentmc::guidance::inner::Variant::Paper,
        ascentmc::model::VehicleDef::als(),
    )
    .expect("paper cases");
    for row in rep
        .rows
        .iter()
        .filter(|r| r.table == "7.3" || r.table == "7.4")
    {
        println!(
            "switch at {:.2}%: {} {}: m_f {:+.1} kg against the paper",
            100.0 * f,
            row.table,
            row.case,
            row.diff.m_f_kg
        );
        assert!(
            row.diff.m_f_kg.abs() <= 60.0,
            "{} {}: {}",
            row.table,
            row.case,
            row.diff.m_f_kg
        );
    }
}
