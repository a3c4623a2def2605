//! Gain schedules: the paper's inner gains, an independent eigen-solve of eq. 5.6, the outer gains
//! against the re-solved optima they approximate, the schedule's Parquet round trip.

mod common;

use ascentmc::guidance::noc::{at_mass, stage_samples};
use ascentmc::guidance::schedule::Schedule;
use ascentmc::model::Stage;
use ascentmc::ocp::{Problem, Reference, SolveSettings, Start};
use common::paper::RE;

fn nominal() -> &'static (ascentmc::ocp::Reference, ascentmc::guidance::GainBuild) {
    common::nominal()
}

#[test]
fn paper_inner_gains_match_the_printed_values_gain_by_gain() {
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
    // Against the printed values (paper::INNER_GAINS), measured: K_btheta 0.009% high at t0 and
    // 0.03% low at staging (the printed 4 digits); K_bq 1.5% high at both, a gap the paper's
    // text does not explain (docs/model.md R6: an Iyy 3% lower would close it). Held at about
    // 3x those. And against the independent implementation of docs/model.md (R6: 1.1336,
    // 0.2725, 1.0503, -0.2009) to its 4 printed digits.
    let [p_bt0, p_bq0, p_bts, p_bqs] = ascentmc::paper::INNER_GAINS;
    let rel = |x: f64, p: f64| ((x - p) / p).abs();
    for (what, x, p, tol, independent) in [
        ("K_btheta(t0)", pf.k_btheta, p_bt0, 1e-3, 1.1336),
        ("K_bq(t0)", pf.k_bq, p_bq0, 0.05, 0.2725),
        ("K_btheta(ts-)", pb.k_btheta, p_bts, 1e-3, 1.0503),
        ("K_bq(ts-)", pb.k_bq, p_bqs, 0.05, -0.2009),
    ] {
        println!(
            "{what}: {x:.5} vs printed {p:.4}, relative {:.2e}",
            rel(x, p)
        );
        assert!(rel(x, p) <= tol, "{what} = {x}, printed {p}");
        assert!(
            (x - independent).abs() <= 0.5e-4,
            "{what} = {x}, independent {independent}"
        );
    }
}

/// The inner gains checked independently of how they were built: at every reference node,
/// the analytic eigenvalues of eq. 5.6 against a numerical eigen-solve of the same 4x4 matrix
/// (nalgebra's Schur decomposition), the eigenvectors against (A - mu I) v = 0, and the gains by
/// what they are for: the pitch pair closed by dbeta = K_btheta dtheta + K_bq dq has exactly
/// the layer's two eigenvalues.
#[test]
fn inner_gains_agree_with_an_independent_eigen_solve_at_every_node() {
    use ascentmc::guidance::inner::{gains_at, inner_system, Layer, Variant};
    use ascentmc::guidance::outer_point;
    use nalgebra::Complex;
    let (r, _) = nominal();
    let (mut worst_ev, mut worst_vec, mut worst_cl) = (0.0f64, 0.0f64, 0.0f64);
    for smp in &r.samples {
        let p = outer_point(smp);
        for variant in [Variant::Paper, Variant::Consistent] {
            let s = inner_system(&r.problem.vehicle, &p, variant).expect("inner system");
            let a = nalgebra::Matrix4::from_fn(|i, j| s.a[i][j]);
            let mut num: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
            let mut ana: Vec<Complex<f64>> = s.eigenvalues().to_vec();
            let key = |z: &Complex<f64>| (z.re, z.im);
            num.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
            ana.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
            let scale = a.norm();
            for (x, y) in num.iter().zip(&ana) {
                worst_ev = worst_ev.max((x - y).norm() / scale);
            }
            // The pitch rows of eq. 5.6 depend on dtheta, dq and dlambda_q only.
            assert_eq!((s.a[0][2], s.a[0][3], s.a[1][2]), (0.0, 0.0, 0.0));
            let (fwd, bwd) = gains_at(&r.problem.vehicle, &p, variant).expect("gains");
            for (layer, g) in [(Layer::Forward, fwd), (Layer::Backward, bwd)] {
                let want: Vec<Complex<f64>> = ana
                    .iter()
                    .copied()
                    .filter(|z| {
                        if layer == Layer::Forward {
                            z.re < 0.0
                        } else {
                            z.re > 0.0
                        }
                    })
                    .collect();
                for mu in &want {
                    let v = s.eigvec(*mu);
                    let res: f64 = (0..4)
                        .map(|i| {
                            (0..4)
                                .map(|j| Complex::new(s.a[i][j], 0.0) * v[j])
                                .sum::<Complex<f64>>()
                                - mu * v[i]
                        })
                        .map(|z| z.norm())
                        .fold(0.0, f64::max);
                    let vn = v.iter().map(|z| z.norm()).fold(0.0, f64::max);
                    worst_vec = worst_vec.max(res / (scale * vn));
                }
                // Closed pitch pair: dq' = A21 dtheta + A22 dq + A24 dlambda_q with
                // dlambda_q = (dbeta - dbeta_dtheta dtheta) / dbeta_dlambda_q.
                let c2 = s.a[1][3] / s.dbeta_dlambda_q;
                let c1 = s.a[1][0] - c2 * s.dbeta_dtheta;
                let m = nalgebra::Matrix2::new(
                    s.a[0][0],
                    s.a[0][1],
                    c1 + c2 * g.k_btheta,
                    s.a[1][1] + c2 * g.k_bq,
                );
                let mut cl: Vec<Complex<f64>> = m.complex_eigenvalues().iter().copied().collect();
                let mut w = want.clone();
                cl.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
                w.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
                for (x, y) in cl.iter().zip(&w) {
                    worst_cl = worst_cl.max((x - y).norm() / y.norm());
                }
            }
        }
    }
    println!(
        "{} nodes x 2 variants: eigenvalues vs Schur {worst_ev:.1e} (relative to |A|), \
        eigenvector residual {worst_vec:.1e}, closed-loop eigenvalues vs the layer's \
        {worst_cl:.1e}",
        r.samples.len()
    );
    // Measured: 6.6e-13, 2.9e-19, 3.5e-13; held at about 3x.
    assert!(
        worst_ev < 2e-12 && worst_vec < 1e-18 && worst_cl < 1e-12,
        "{worst_ev} {worst_vec} {worst_cl}"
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
        free_gamma: None,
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
        let mq = if s.stage == Stage::FIRST {
            s.m
        } else {
            q.last().m + (s.m - base.last().m)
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
                "{label} {name}: dbeta actual {:+.4e} predicted {:+.4e}; dtheta actual {:+.4e} \
                    predicted {:+.4e} (deg)",
                a[0].to_degrees(),
                p[0].to_degrees(),
                a[1].to_degrees(),
                p[1].to_degrees()
            );
            for k in 0..2 {
                // Measured worst: 5.1% (dbeta for +0.5% V, mid stage 1); held at 2x.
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
