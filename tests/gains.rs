//! Gain schedules: the paper's inner gains, their forward/backward symmetry, the outer gains
//! against the re-solved optima they approximate, the schedule's Parquet round trip.

use ascentmc::guidance::noc::{at_mass, stage_samples};
use ascentmc::guidance::schedule::Schedule;
use ascentmc::guidance::{build, GainBuild, ScheduleOptions};
use ascentmc::model::constants::RE;
use ascentmc::model::Stage;
use ascentmc::ocp::{Problem, Reference, SolveSettings, Start};
use std::sync::OnceLock;

fn nominal() -> &'static (Reference, GainBuild) {
    static R: OnceLock<(Reference, GainBuild)> = OnceLock::new();
    R.get_or_init(|| {
        let r =
            Reference::solve(&Problem::default(), &SolveSettings::default()).expect("reference");
        let b = build(&r, &ScheduleOptions::default()).expect("schedule");
        (r, b)
    })
}

#[test]
fn paper_inner_gains_match_the_printed_values_within_3_percent() {
    let (_, b) = nominal();
    let [pf, pb, cf, cb] = b.inner.headline();
    println!(
        "paper:      t0 K_btheta {:.4} K_bq {:.4}; staging (backward) K_btheta {:.4} K_bq {:.4}",
        pf.k_btheta, pf.k_bq, pb.k_btheta, pb.k_bq
    );
    println!(
        "consistent: t0 K_btheta {:.4} K_bq {:.4}; staging (backward) K_btheta {:.4} K_bq {:.4}",
        cf.k_btheta, cf.k_bq, cb.k_btheta, cb.k_bq
    );
    let near = |x: f64, p: f64| ((x - p) / p).abs() <= 0.03;
    assert!(near(pf.k_btheta, 1.1335), "K_btheta(t0) = {}", pf.k_btheta);
    assert!(near(pf.k_bq, 0.2684), "K_bq(t0) = {}", pf.k_bq);
    assert!(near(pb.k_btheta, 1.0506), "K_btheta(ts-) = {}", pb.k_btheta);
    assert!(near(pb.k_bq, -0.1980), "K_bq(ts-) = {}", pb.k_bq);
}

#[test]
fn forward_and_backward_gains_are_symmetric_at_every_node() {
    let (_, b) = nominal();
    let h = &b.inner;
    let mut worst = 0.0f64;
    for (f, k) in [
        (&h.paper_fwd, &h.paper_bwd),
        (&h.consistent_fwd, &h.consistent_bwd),
    ] {
        for (a, c) in f.iter().zip(k.iter()) {
            let e = (a.k_btheta - c.k_btheta).abs().max((a.k_bq + c.k_bq).abs());
            worst = worst.max(e);
            assert!(e <= 1e-9, "forward {a:?} vs backward {c:?}");
        }
    }
    println!(
        "symmetry: worst |K_btheta_f - K_btheta_b|, |K_bq_f + K_bq_b| = {worst:.1e} over {} nodes",
        h.t.len()
    );
}

#[test]
fn schedule_parquet_round_trips_bit_exactly() {
    let (_, b) = nominal();
    let dir = std::env::temp_dir().join(format!("ascentmc-sched-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("schedule.parquet");
    b.schedule.write_parquet(&path).unwrap();
    let back = Schedule::read_parquet(&path).unwrap();
    assert_eq!(back, b.schedule);
    for st in &back.stages {
        for (c, o) in st
            .columns
            .iter()
            .zip(&b.schedule.stage(st.stage).unwrap().columns)
        {
            assert!(c.iter().zip(o).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn schedule_interpolates_the_reference_at_its_nodes_and_between() {
    let (r, b) = nominal();
    // At every reference sample the schedule's r, V, gamma are within interpolation error.
    let mut worst = [0.0f64; 3];
    for s in &r.samples {
        let v = b.schedule.at(s.stage, s.m);
        let d = [
            (v.r - s.r).abs(),
            (v.v - s.v).abs(),
            (v.gamma - s.gamma).abs(),
        ];
        for k in 0..3 {
            worst[k] = worst[k].max(d[k]);
        }
    }
    println!(
        "schedule vs reference samples: |dr| {:.2} m, |dV| {:.3} m/s, |dgamma| {:.2e} rad",
        worst[0], worst[1], worst[2]
    );
    assert!(
        worst[0] < 50.0 && worst[1] < 0.5 && worst[2] < 1e-3,
        "{worst:?}"
    );
}

/// Re-solve from a reference state at time `t` with the state perturbed, and compare the
/// change of beta and theta with the gains' prediction, in the comparison that defines the
/// gains (paper ch. 6): at equal mass in stage 1 (mass-to-staging), at equal mass-to-go in
/// stage 2.
fn outer_check(t: f64) -> Vec<(String, [f64; 2], [f64; 2])> {
    let (r, b) = nominal();
    let i = r.samples.iter().position(|s| s.t >= t).unwrap();
    let s = r.samples[i];
    let start = Start {
        r: s.r,
        v: s.v,
        gamma: s.gamma,
        m: s.m,
        stage: s.stage,
    };
    let base_p = Problem { start, ..r.problem };
    let base = Reference::solve(&base_p, &SolveSettings::default())
        .expect("re-solve from the reference state");
    // Principle of optimality: the re-solve continues the reference.
    assert!(
        (base.last().m - r.last().m).abs() < 0.05,
        "re-solve m_f {} vs reference {}",
        base.last().m,
        r.last().m
    );
    let g = b.schedule.at(s.stage, s.m);
    let h = s.r - RE;
    let mut out = Vec::new();
    for (name, dh, dv, dg) in [
        ("+0.5% h", 0.005, 0.0, 0.0),
        ("+0.5% V", 0.0, 0.005, 0.0),
        ("+0.5% gamma", 0.0, 0.0, 0.005),
        ("+0.5% all", 0.005, 0.005, 0.005),
    ] {
        let mut p = base_p;
        p.start.r = RE + h * (1.0 + dh);
        p.start.v *= 1.0 + dv;
        p.start.gamma *= 1.0 + dg;
        let q = base.resolve(&p).expect("perturbed re-solve");
        let mq = match s.stage {
            Stage::One => s.m,
            Stage::Two => q.last().m + (s.m - base.last().m),
        };
        let x0 = at_mass(stage_samples(&base, s.stage), s.m);
        let x1 = at_mass(stage_samples(&q, s.stage), mq);
        let (dr, dvv, dgg) = (x1[0] - x0[0], x1[1] - x0[1], x1[2] - x0[2]);
        let actual = [x1[4] - x0[4], x1[3] - x0[3]];
        let predicted = [
            g.k_br * dr + g.k_bv * dvv + g.k_bgamma * dgg,
            g.k_thetar * dr + g.k_thetav * dvv + g.k_thetagamma * dgg,
        ];
        out.push((name.to_string(), actual, predicted));
    }
    out
}

#[test]
fn outer_gains_predict_the_re_solved_optimum_to_first_order() {
    let (r, _) = nominal();
    let ts = r.samples[r.stage2_index().unwrap()].t;
    for (label, t) in [
        ("mid stage 1", 0.5 * ts),
        ("mid stage 2", 0.5 * (ts + r.last().t)),
    ] {
        for (name, a, p) in outer_check(t) {
            println!(
                "{label} {name}: dbeta actual {:+.4e} predicted {:+.4e}; dtheta actual {:+.4e} predicted {:+.4e} (deg)",
                a[0].to_degrees(), p[0].to_degrees(), a[1].to_degrees(), p[1].to_degrees()
            );
            for k in 0..2 {
                let tol = 0.10 * a[k].abs() + 1e-6f64.to_radians();
                assert!(
                    (a[k] - p[k]).abs() <= tol,
                    "{label} {name} {}: actual {:e} predicted {:e}",
                    ["beta", "theta"][k],
                    a[k],
                    p[k]
                );
            }
        }
    }
}
