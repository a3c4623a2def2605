//! A flown first guess for the automatic start (no one's answer is used).
//!
//! 1. A steering law of the kind a guidance engineer would fly first: constant angle of
//!    attack alpha_1 in the first stage, a linear-tangent pitch law through the stages after
//!    it, tan(chi) = tan(chi_2) - k (t - t_s), alpha = chi - gamma. For each alpha_1 of a fixed
//!    grid, (chi_2, k) are found by Newton so that the flight reaches a = a_f with e = e_f and
//!    gamma = 0 (insertion at perigee); the alpha_1 with the most final mass is kept. (A
//!    one-stage vehicle, or a start in the last stage, flies the linear-tangent law alone.)
//! 2. Costates along that flight: with the steering fixed, the costate equations are linear,
//!    and (lambda_r, lambda_V, lambda_gamma) do not depend on lambda_m. Integrating backward
//!    from the transversality conditions gives lambda = nu_12 L12(t) + nu_13 L13(t); the
//!    direction of (nu_12, nu_13) is the least-squares solution of H_alpha = 0 along the flight
//!    (H_alpha is linear in lambda), the scale comes from H(t_f) = 0 with lambda_m(t_f) = -1,
//!    and each separation's nu (the paper's nu_10) from H continuous there, from the last back.
//!
//! The result seeds multiple shooting: node states from the flight, node costates from 2.

use super::hamiltonian::{normalised_rates, rates_at_control, Phase};
use super::problem::Problem;
use super::shooting::psi;
use crate::model::Stage;
use nalgebra::{DMatrix, U1};
use num_dual::Dual64;

/// The steering law of the guess.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct GuessLaw {
    pub alpha1: f64,
    pub chi2: f64,
    pub k: f64,
}

impl GuessLaw {
    /// Angle of attack at normalised time `t` (stage-1 duration `t1`) and flight-path angle `gamma`.
    pub fn alpha(&self, t: f64, t1: f64, gamma: f64) -> f64 {
        if t < t1 {
            self.alpha1
        } else {
            (self.chi2.tan() - self.k * (t - t1)).atan() - gamma
        }
    }
}

/// A flown guess: samples at every step (normalised time, state, alpha, stage).
#[derive(Clone, Debug)]
pub struct Flight {
    pub t: Vec<f64>,
    pub z: Vec<[f64; 4]>,
    pub zdot: Vec<[f64; 4]>,
    pub stage: Vec<Stage>,
    pub law: GuessLaw,
    /// Normalised time of the end (a = a_f).
    pub t_f: f64,
    /// Normalised time at which the law turns linear-tangent: the end of the first stage flown
    /// when it separates, else 0.
    pub t1: f64,
    /// Normalised ignition time of each flown stage (0 for the start's).
    pub stage_t: Vec<f64>,
    /// Index of each flown stage's first sample (staging is recorded on both sides).
    pub stage_first: Vec<usize>,
}

impl Flight {
    /// Normalised time at which flown stage `j` ends.
    pub fn stage_end(&self, j: usize) -> f64 {
        self.stage_t.get(j + 1).copied().unwrap_or(self.t_f)
    }
    /// The sample range `lo..hi` of flown stage `j`.
    pub fn stage_samples(&self, j: usize) -> (usize, usize) {
        let hi = self.stage_first.get(j + 1).copied().unwrap_or(self.t.len());
        (self.stage_first[j], hi)
    }
}

fn rk4(ph: &Phase, z: [f64; 4], t: f64, h: f64, law: &GuessLaw, t1: f64) -> [f64; 4] {
    let mut f = |t: f64, z: &[f64; 4]| normalised_rates(ph, z, law.alpha(t, t1, z[2])).0;
    crate::integrate::rk4_step(&mut f, t, &z, h)
}

/// Fly the guess law until a = a_f (or failure). Returns the flight with its last sample
/// moved onto the event by linear interpolation.
pub fn fly(p: &Problem, law: &GuessLaw, dt: f64) -> Option<Flight> {
    let ts = p.scales().time();
    let h = dt / ts;
    let durations = p.stage_durations();
    let t1 = durations.first().copied().unwrap_or(0.0);
    let stages = p.flown_stages();
    let (ia, _) = p.target_normalised();
    let mut fl = Flight {
        t: vec![],
        z: vec![],
        zdot: vec![],
        stage: vec![],
        law: *law,
        t_f: 0.0,
        t1,
        stage_t: vec![],
        stage_first: vec![],
    };
    let push = |fl: &mut Flight, t: f64, z: [f64; 4], st: Stage| {
        let zd = normalised_rates(&p.phase(st), &z, law.alpha(t, t1, z[2])).0;
        fl.t.push(t);
        fl.z.push(z);
        fl.zdot.push(zd);
        fl.stage.push(st);
    };
    let mut z = p.start.normalised(&p.scales());
    let mut t = 0.0;
    // The stages that separate: each for its known duration.
    for (j, d) in durations.iter().enumerate() {
        let n = (d / h).ceil().max(4.0) as usize;
        let hs = d / n as f64;
        let ph = p.phase(stages[j]);
        let t_start = t;
        fl.stage_t.push(t_start);
        fl.stage_first.push(fl.t.len());
        push(&mut fl, t, z, stages[j]);
        for _ in 0..n {
            z = rk4(&ph, z, t, hs, law, t1);
            t += hs;
            if !(z.iter().all(|v| v.is_finite()) && z[0] > 1.0) {
                return None;
            }
            push(&mut fl, t, z, stages[j]);
        }
        t = t_start + d;
        z[3] -= p.dropped_normalised(stages[j]);
    }
    let last = *stages.last().unwrap();
    fl.stage_t.push(t);
    fl.stage_first.push(fl.t.len());
    let ph = p.phase(last);
    push(&mut fl, t, z, last);
    let psi12 = |z: &[f64; 4]| psi(&[z[0], z[1], z[2]], ia, 0.0).0;
    // A flight that burns below 3% of its start mass has failed, or below half the last
    // stage's burnout mass where that is lower (a three-stage vehicle ends near 2.5%).
    let burnout = p.vehicle.def.empty_mass();
    let m_min = (0.03 * p.start.m).min(if burnout.is_finite() {
        0.5 * burnout
    } else {
        f64::INFINITY
    }) / p.scales().mass;
    loop {
        let zn = rk4(&ph, z, t, h, law, t1);
        if !(zn.iter().all(|v| v.is_finite()) && zn[0] > 1.0 && zn[3] > m_min) {
            return None;
        }
        // psi_12 = 2/r - V^2 - 1/a_f falls through zero when a reaches a_f.
        let (p0, p1) = (psi12(&z), psi12(&zn));
        if p0 > 0.0 && p1 <= 0.0 {
            let s = p0 / (p0 - p1);
            let ze: [f64; 4] = std::array::from_fn(|i| z[i] + s * (zn[i] - z[i]));
            let t_end = t + s * h;
            fl.t_f = t_end;
            push(&mut fl, t_end, ze, last);
            return Some(fl);
        }
        z = zn;
        t += h;
        push(&mut fl, t, z, last);
    }
}

/// e - e_f and gamma at the end of a flight.
fn end_residual(p: &Problem, fl: &Flight) -> [f64; 2] {
    let z = fl.z.last().unwrap();
    let (_, e2) = p.target_normalised();
    let nu = z[0] * z[1] * z[1];
    let e = (1.0 + nu * z[2].cos().powi(2) * (nu - 2.0)).max(0.0).sqrt();
    [e - e2.sqrt(), z[2]]
}

/// Solve (chi_2, k) for one alpha_1 by damped Newton with a finite-difference Jacobian.
pub(crate) fn fit_stage2(p: &Problem, alpha1: f64, dt: f64) -> Option<Flight> {
    let t1 = first_duration(p);
    // Start: thrust along the velocity at staging, turning to horizontal at a rocket-equation t_f.
    let law0 = GuessLaw {
        alpha1,
        chi2: 0.0,
        k: 0.0,
    };
    let coast = fly_stage1_end(p, &law0, dt)?;
    let tf_est = tf_estimate(p);
    let chi2 = coast.max(0.05);
    let mut x = [chi2, chi2.tan() / (tf_est - t1).max(0.05)];
    let eval = |x: &[f64; 2]| -> Option<([f64; 2], Flight)> {
        let fl = fly(
            p,
            &GuessLaw {
                alpha1,
                chi2: x[0],
                k: x[1],
            },
            dt,
        )?;
        Some((end_residual(p, &fl), fl))
    };
    let (mut f, mut fl) = eval(&x)?;
    for _ in 0..60 {
        let norm = (f[0] * f[0] + f[1] * f[1]).sqrt();
        if norm < 1e-10 {
            return Some(fl);
        }
        let mut j = [[0.0; 2]; 2];
        for c in 0..2 {
            let hh = 1e-7 * x[c].abs().max(1e-3);
            let mut xp = x;
            xp[c] += hh;
            let (fp, _) = eval(&xp)?;
            for r in 0..2 {
                j[r][c] = (fp[r] - f[r]) / hh;
            }
        }
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det.abs() < 1e-300 {
            return None;
        }
        let dx = [
            -(j[1][1] * f[0] - j[0][1] * f[1]) / det,
            -(-j[1][0] * f[0] + j[0][0] * f[1]) / det,
        ];
        let mut lam = 1.0;
        let mut ok = false;
        while lam > 1e-4 {
            let xn = [x[0] + lam * dx[0], x[1] + lam * dx[1]];
            if let Some((fnew, fln)) = eval(&xn) {
                if (fnew[0] * fnew[0] + fnew[1] * fnew[1]).sqrt() < (1.0 - 1e-4 * lam) * norm {
                    x = xn;
                    f = fnew;
                    fl = fln;
                    ok = true;
                    break;
                }
            }
            lam *= 0.5;
        }
        if !ok {
            return None;
        }
    }
    None
}

/// Normalised duration of the first stage flown when it separates, else 0: where the guess
/// law turns linear-tangent.
fn first_duration(p: &Problem) -> f64 {
    p.stage_durations().first().copied().unwrap_or(0.0)
}

/// Flight-path angle at the end of the first stage flown under the guess law (the start's
/// when that stage is the last).
fn fly_stage1_end(p: &Problem, law: &GuessLaw, dt: f64) -> Option<f64> {
    if !p.has_staging() {
        return Some(p.start.gamma);
    }
    let t1 = first_duration(p);
    let h = dt / p.scales().time();
    let n = (t1 / h).ceil().max(4.0) as usize;
    let hs = t1 / n as f64;
    let ph = p.phase(p.start.stage);
    let mut z = p.start.normalised(&p.scales());
    for i in 0..n {
        z = rk4(&ph, z, i as f64 * hs, hs, law, t1);
        if !z.iter().all(|v| v.is_finite()) {
            return None;
        }
    }
    Some(z[2])
}

/// The best flown guess over a grid of first-stage angles of attack (0..10 deg).
pub(crate) fn best_flight(p: &Problem, dt: f64) -> Option<Flight> {
    let mut best: Option<Flight> = None;
    for i in 0..=10 {
        let alpha1 = (i as f64).to_radians();
        if let Some(fl) = fit_stage2(p, alpha1, dt) {
            let m = fl.z.last().unwrap()[3];
            if best
                .as_ref()
                .map(|b| m > b.z.last().unwrap()[3])
                .unwrap_or(true)
            {
                best = Some(fl);
            }
        }
    }
    best
}

/// Costates along a flight (see the module doc): lambda at every sample, each separation's nu
/// (the paper's nu_10), nu_12 and nu_13.
pub struct FlightCostates {
    pub lambda: Vec<[f64; 4]>,
    pub nu_staging: Vec<f64>,
    pub nu12: f64,
    pub nu13: f64,
}

/// Hermite interpolation of the flown state inside step i at fraction s.
fn interp(fl: &Flight, i: usize, s: f64) -> [f64; 4] {
    let h = fl.t[i + 1] - fl.t[i];
    std::array::from_fn(|k| {
        crate::integrate::hermite(
            fl.z[i][k],
            fl.zdot[i][k],
            fl.z[i + 1][k],
            fl.zdot[i + 1][k],
            h,
            s,
        )
    })
}

pub fn costates(p: &Problem, fl: &Flight) -> FlightCostates {
    let n = fl.t.len();
    let (ia, e2) = p.target_normalised();
    let zf = fl.z[n - 1];
    // Gradients of psi_12, psi_13 at the end.
    let zs: [num_dual::DualVec<f64, f64, nalgebra::Const<3>>; 3] =
        std::array::from_fn(|i| num_dual::DualSVec::<f64, f64, 3>::from_re(zf[i]).derivative(i));
    let (p12, p13) = psi(&zs, ia, e2);
    let g12 = p12.eps.unwrap_generic(nalgebra::Const::<3>, U1);
    let g13 = p13.eps.unwrap_generic(nalgebra::Const::<3>, U1);
    // Backward integration of the two fundamental costate solutions (lambda_m part from 0).
    let mut l12 = vec![[0.0; 4]; n];
    let mut l13 = vec![[0.0; 4]; n];
    l12[n - 1] = [g12[0], g12[1], g12[2], 0.0];
    l13[n - 1] = [g13[0], g13[1], g13[2], 0.0];
    let lam_rate = |i: usize, s: f64, l: &[f64; 4]| -> [f64; 4] {
        let z = if s <= 0.0 {
            fl.z[i]
        } else if s >= 1.0 {
            fl.z[i + 1]
        } else {
            interp(fl, i, s)
        };
        let t = fl.t[i] + s * (fl.t[i + 1] - fl.t[i]);
        let st = fl.stage[i + 1];
        let a = fl.law.alpha(t, fl.t1, z[2]);
        let y = [z[0], z[1], z[2], z[3], l[0], l[1], l[2], l[3]];
        let r = rates_at_control(&p.phase(st), &y, a);
        [r[4], r[5], r[6], r[7]]
    };
    for i in (0..n - 1).rev() {
        let h = fl.t[i + 1] - fl.t[i];
        for l in [&mut l12, &mut l13] {
            let x = l[i + 1];
            if h == 0.0 {
                l[i] = x; // the staging point (same time, two samples)
                continue;
            }
            // Backward over the step: in s, the fraction of the step (1 at t_{i+1}, 0 at t_i),
            // dlambda/ds = h lambda'; one RK4 step of -1 in s.
            let mut g = |s: f64, x: &[f64; 4]| lam_rate(i, s, x).map(|v| h * v);
            l[i] = crate::integrate::rk4_step(&mut g, 1.0, &x, -1.0);
        }
    }
    // Least squares for the direction of (nu_12, nu_13) from H_alpha = 0 along the flight.
    let mut a = DMatrix::<f64>::zeros(n, 2);
    for i in 0..n {
        let z = fl.z[i];
        let al = fl.law.alpha(fl.t[i], fl.t1, z[2]);
        let ph = p.phase(fl.stage[i]);
        for (c, l) in [&l12, &l13].iter().enumerate() {
            let zd = z.map(Dual64::from_re);
            let (f, _) = normalised_rates(&ph, &zd, Dual64::from_re(al).derivative());
            let h_a = l[i][0] * f[0].eps + l[i][1] * f[1].eps + l[i][2] * f[2].eps;
            a[(i, c)] = h_a;
        }
    }
    let svd = a.svd(false, true);
    let vt = svd.v_t.unwrap();
    let (imin, _) =
        svd.singular_values
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |acc, (i, v)| if *v < acc.1 { (i, *v) } else { acc },
            );
    let mut d = [vt[(imin, 0)], vt[(imin, 1)]];
    // Sign: lambda_V(t_f) must be negative (more speed, more final mass).
    if d[0] * l12[n - 1][1] + d[1] * l13[n - 1][1] > 0.0 {
        d = [-d[0], -d[1]];
    }
    // Scale from H(t_f) = 0 with lambda_m(t_f) = -1.
    let md = |st: Stage| -p.vehicle.mass_flow(st) * p.scales().time() / p.scales().mass;
    let hs = |i: usize, lam: [f64; 3]| {
        let z = fl.z[i];
        let al = fl.law.alpha(fl.t[i], fl.t1, z[2]);
        let (f, _) = normalised_rates(&p.phase(fl.stage[i]), &z, al);
        lam[0] * f[0] + lam[1] * f[1] + lam[2] * f[2]
    };
    let dir = |i: usize| {
        [
            d[0] * l12[i][0] + d[1] * l13[i][0],
            d[0] * l12[i][1] + d[1] * l13[i][1],
            d[0] * l12[i][2] + d[1] * l13[i][2],
        ]
    };
    let stages = p.flown_stages();
    let last = stages.len() - 1;
    let c = md(stages[last]) / hs(n - 1, dir(n - 1));
    let (nu12, nu13) = (c * d[0], c * d[1]);
    let lm_part = |i: usize| c * (d[0] * l12[i][3] + d[1] * l13[i][3]);
    // lambda_m(t) = -1 + lm_part(t) - (the nu of every separation after t): across each
    // separation (from the last back) H is continuous, which gives lambda_m just before it,
    // and its nu = lambda_m+ - lambda_m-.
    let mut after = vec![0.0; stages.len()];
    let mut nu_staging = vec![0.0; last];
    for j in (0..last).rev() {
        let is = fl.stage_first[j + 1];
        let lm_plus = -1.0 + lm_part(is) - after[j + 1];
        // H continuous: shape part the same on both sides up to the guess's control jump.
        let h1s = hs(is - 1, dir(is - 1));
        let h2s = hs(is, dir(is));
        let lm_minus = (h2s * c + lm_plus * md(stages[j + 1]) - h1s * c) / md(stages[j]);
        nu_staging[j] = lm_plus - lm_minus;
        after[j] = after[j + 1] + nu_staging[j];
    }
    let mut j = 0;
    let lambda = (0..n)
        .map(|i| {
            while j < last && i >= fl.stage_first[j + 1] {
                j += 1;
            }
            let dv = dir(i);
            let mut lm = -1.0 + lm_part(i);
            if j < last {
                lm -= after[j];
            }
            [c * dv[0], c * dv[1], c * dv[2], lm]
        })
        .collect();
    FlightCostates {
        lambda,
        nu_staging,
        nu12,
        nu13,
    }
}

/// A rocket-equation estimate of the normalised t_f for a generic 9 km/s ascent budget.
pub(crate) fn tf_estimate(p: &Problem) -> f64 {
    let veh = &p.vehicle;
    let stages = p.flown_stages();
    let last = *stages.last().unwrap();
    let sep = veh.def.separations();
    let mut dv = 9000.0 - p.start.v;
    let mut t = 0.0;
    let mut m = p.start.m;
    for st in &stages[..stages.len() - 1] {
        let [burnout, dropped] = sep[st.index()];
        dv -= veh.exhaust_velocity(*st) * (m / burnout).ln();
        t += (m - burnout) / veh.mass_flow(*st);
        m = burnout - dropped;
    }
    let m_f = m * (-dv.max(500.0) / veh.exhaust_velocity(last)).exp();
    (t + (m - m_f) / veh.mass_flow(last)) / p.scales().time()
}
