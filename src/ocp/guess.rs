//! A flown first guess for the automatic start (no one's answer is used).
//!
//! 1. A steering law of the kind a guidance engineer would fly first: constant angle of
//!    attack alpha_1 in the first stage, a linear-tangent pitch law through the stages after
//!    it, tan(chi) = tan(chi_2) - k (t - t_s), alpha = chi - gamma. For each alpha_1 of a fixed
//!    grid, (chi_2, k) are found by Newton so that the flight reaches a = a_f with e = e_f and
//!    gamma = 0 (insertion at perigee; at the insertion altitude's point where the vehicle file
//!    fixes one); the alpha_1 with the most final mass is kept. (A
//!    one-stage vehicle, or a start in the last stage, flies the linear-tangent law alone.)
//! 2. Costates along that flight: with the steering fixed, the costate equations are linear,
//!    and (lambda_r, lambda_V, lambda_gamma) do not depend on lambda_m. At t_f they lie in the
//!    space the terminal conditions leave free (`terminal_basis`: normal to the orbit where
//!    the optimum chooses the insertion point, any direction where it is fixed); integrating
//!    backward from each basis vector b_i gives lambda = sum c_i L_i(t); the direction of c is
//!    the least-squares solution of H_alpha = 0 along the flight (H_alpha is linear in
//!    lambda), the scale comes from H(t_f) = 0 with lambda_m(t_f) = -1, and each separation's
//!    nu (the paper's nu_10) from H continuous there, from the last back.
//!
//! The result seeds multiple shooting: node states from the flight, node costates from 2.

use super::hamiltonian::{normalised_rates, rates_at_control, Phase};
use super::problem::{Problem, TargetOrbit};
use crate::model::Stage;
use nalgebra::DMatrix;
use num_dual::Dual64;

/// The steering law of the guess.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct GuessLaw {
    pub alpha1: f64,
    pub chi2: f64,
    pub k: f64,
    /// Where set, stage 1 flies this flight-path profile instead of the constant alpha1.
    pub path: Option<FlightPath>,
}

/// A first-stage law that flies the flight-path angle from its hand-over value down to a
/// chosen value at the stage's end, linear in time: alpha from the normal acceleration the
/// profile needs, V (gamma_des' + (gamma_des - gamma) / tau) + (g - V^2 / r) cos gamma, over
/// the thrust acceleration (lift left to the feedback), within +-30 deg. It cannot fall over or
/// loop as a constant alpha can where the thrust-to-weight grows several-fold over a long first
/// stage. Normalised units (mu = 1).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct FlightPath {
    pub gamma0: f64,
    pub gamma1: f64,
    /// Stage 1's vacuum thrust over (m_t g0).
    pub thrust: f64,
    /// The feedback's time constant.
    pub tau: f64,
}

/// The profile law's largest angle of attack \[rad\] (30 deg).
const PATH_ALPHA_MAX: f64 = 0.5235987755982988;

impl GuessLaw {
    /// Angle of attack at normalised time `t` (stage-1 duration `t1`) and state `z`.
    pub fn alpha(&self, t: f64, t1: f64, z: &[f64; 4]) -> f64 {
        let gamma = z[2];
        if t < t1 {
            match self.path {
                None => self.alpha1,
                Some(fp) => {
                    let rate = (fp.gamma1 - fp.gamma0) / t1;
                    let want = fp.gamma0 + rate * t;
                    let (r, v) = (z[0], z[1]);
                    let normal = v * (rate + (want - gamma) / fp.tau)
                        + (1.0 / (r * r) - v * v / r) * gamma.cos();
                    let s = (normal * z[3] / fp.thrust).clamp(-1.0, 1.0);
                    s.asin().clamp(-PATH_ALPHA_MAX, PATH_ALPHA_MAX)
                }
            }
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
    let mut f = |t: f64, z: &[f64; 4]| normalised_rates(ph, z, law.alpha(t, t1, z)).0;
    crate::integrate::rk4_step(&mut f, t, &z, h)
}

/// The guess flight's time limit, in rocket-equation estimates of t_f (`tf_estimate`).
const GUESS_TIME_FACTOR: f64 = 3.0;

/// Fly the guess law until a = a_f (or failure). Returns the flight with its last sample
/// moved onto the event by linear interpolation.
pub fn fly(p: &Problem, law: &GuessLaw, dt: f64) -> Option<Flight> {
    let ts = p.scales().time();
    let h = dt / ts;
    let durations = p.stage_durations();
    let t1 = durations.first().copied().unwrap_or(0.0);
    let stages = p.flown_stages();
    let ia = 1.0 / p.terminal().a;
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
        let zd = normalised_rates(&p.phase(st), &z, law.alpha(t, t1, &z)).0;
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
    // 2/r - V^2 - 1/a_f (normalised, mu = 1): positive below the target's energy.
    let psi12 = |z: &[f64; 4]| 2.0 / z[0] - z[1] * z[1] - ia;
    // A flight that burns below 3% of its start mass has failed, or below half the last
    // stage's burnout mass where that is lower (a three-stage vehicle ends near 2.5%).
    let burnout = p.vehicle.def.empty_mass();
    let m_min = (0.03 * p.start.m).min(if burnout.is_finite() {
        0.5 * burnout
    } else {
        f64::INFINITY
    }) / p.scales().mass;
    // A flight still short of the orbit at three times the rocket-equation estimate of t_f
    // has failed (and one whose mass flow is next to nothing would otherwise never end).
    let t_cap = GUESS_TIME_FACTOR * tf_estimate(p);
    // However the estimate reads (a burn of ages at an absurd Isp), no more steps than the
    // closed loop's own budget: a guess flight always ends.
    let max_steps = crate::integrate::MAX_STEPS;
    let mut steps = 0u32;
    loop {
        let zn = rk4(&ph, z, t, h, law, t1);
        steps += 1;
        if !(zn.iter().all(|v| v.is_finite()) && zn[0] > 1.0 && zn[3] > m_min)
            || t > t_cap
            || steps > max_steps
        {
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

/// The true anomaly the guess inserts at: the fixed one, else perigee.
pub(crate) fn guess_anomaly(orbit: &TargetOrbit) -> f64 {
    orbit.fixed_anomaly.unwrap_or(0.0)
}

/// The end of a flight (on a = a_f) against the orbit's point at the guess's anomaly: radius
/// (relative) and flight-path angle. Both are regular for a circular target, where e - e_f
/// is not (e has a corner at 0).
fn end_residual(p: &Problem, fl: &Flight) -> [f64; 2] {
    let z = fl.z.last().unwrap();
    let orbit = p.terminal();
    let [r, _, g] = orbit.state(guess_anomaly(&orbit));
    [z[0] / r - 1.0, z[2] - g]
}

/// Directions of (lambda_r, lambda_V, lambda_gamma)(t_f) that the terminal conditions leave
/// free: all three where the insertion point is fixed; the two normal to the orbit's tangent
/// at the guess's anomaly where the optimum chooses it (lambda . tangent = 0).
fn terminal_basis(orbit: &TargetOrbit) -> Vec<[f64; 3]> {
    let unit = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    if orbit.fixed_anomaly.is_some() {
        return unit.to_vec();
    }
    let t = orbit.tangent(guess_anomaly(orbit));
    let n = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    let t = t.map(|v| v / n);
    // Gram-Schmidt of the unit vectors against t, keeping the two least parallel to it.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| t[i].abs().total_cmp(&t[j].abs()));
    let mut basis: Vec<[f64; 3]> = Vec::new();
    for &i in &order[..2] {
        let mut b = unit[i];
        for d in std::iter::once(t).chain(basis.iter().copied()) {
            let dot = b[0] * d[0] + b[1] * d[1] + b[2] * d[2];
            b = std::array::from_fn(|k| b[k] - dot * d[k]);
        }
        let nb = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        basis.push(b.map(|v| v / nb));
    }
    basis
}

/// Solve (chi_2, k) for one alpha_1 by damped Newton with a finite-difference Jacobian,
/// from the pitch `chi_start` at the linear-tangent law's start (None: along the velocity
/// there), turning to horizontal at a rocket-equation t_f.
pub(crate) fn fit_stage2(
    p: &Problem,
    alpha1: f64,
    path: Option<FlightPath>,
    chi_start: Option<f64>,
    dt: f64,
) -> Option<Flight> {
    let t1 = first_duration(p);
    let law0 = GuessLaw {
        alpha1,
        chi2: 0.0,
        k: 0.0,
        path,
    };
    let chi2 = match chi_start {
        Some(c) => c,
        None => fly_stage1_end(p, &law0, dt)?.max(0.05),
    };
    let tf_est = tf_estimate(p);
    let mut x = [chi2, chi2.tan() / (tf_est - t1).max(0.05)];
    let eval = |x: &[f64; 2]| -> Option<([f64; 2], Flight)> {
        let fl = fly(
            p,
            &GuessLaw {
                alpha1,
                chi2: x[0],
                k: x[1],
                path,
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

/// The flight-path angles at stage 1's end that the profile law tries \[deg\].
const PATH_END_DEG: [f64; 6] = [5.0, 10.0, 20.0, 30.0, 45.0, 60.0];
/// The profile law's feedback time constant \[s\].
const PATH_TAU_S: f64 = 5.0;

/// How far beyond 0..10 deg the guess's first-stage angle of attack goes, either way, where
/// that grid found nothing \[deg\]: -15..-1 and 11..25.
const WIDE_ALPHA1_DEG: i32 = 15;

/// Pitch angles at the linear-tangent law's start tried when a start in the last stage (no
/// first-stage grid) does not converge from along the velocity: a weak upper stage handed over
/// flat must pitch up to hold its height while it gains speed.
const LAST_STAGE_PITCH_STARTS_DEG: [f64; 5] = [10.0, 20.0, 30.0, 45.0, 60.0];

/// The best flown guess over a grid of first-stage angles of attack (0..10 deg, then
/// `WIDE_ALPHA1_DEG` further either way where none reached the orbit); a start in
/// the last stage has no first-stage angle to try, so it tries pitch angles at its start
/// instead (`LAST_STAGE_PITCH_STARTS_DEG`, after the one along the velocity).
pub(crate) fn best_flight(p: &Problem, dt: f64) -> Option<Flight> {
    flown(p, dt, true)
}

/// `best_flight` from the first grid alone (alpha_1 of 0..10 deg; the law along the velocity
/// alone for one stage): the cheap look at a start that `hand_over` ranks its stand-ins by.
pub(crate) fn first_grid_flight(p: &Problem, dt: f64) -> Option<Flight> {
    flown(p, dt, false)
}

/// The best flight of the first grid, and (`wide`) where none reached the orbit, of the
/// wider ones.
fn flown(p: &Problem, dt: f64, wide: bool) -> Option<Flight> {
    let fits = |alphas: &mut dyn Iterator<Item = i32>| -> Vec<Flight> {
        alphas
            .filter_map(|i| fit_stage2(p, (i as f64).to_radians(), None, None, dt))
            .collect()
    };
    let flights = if p.has_staging() {
        let mut f = fits(&mut (0..=10));
        // Where none of the first grid reached the orbit: wider constant angles either way,
        // then flight-path profiles ending stage 1 at 5..60 deg (`FlightPath`).
        if f.is_empty() && wide {
            f = fits(&mut (1..=WIDE_ALPHA1_DEG).flat_map(|i| [-i, 10 + i]));
        }
        if f.is_empty() && wide {
            let st = p.start.stage;
            let thrust = p.vehicle.def.stage(st.index()).engines * p.vehicle.tvac(st)
                / (p.scales().mass * p.vehicle.def.planet.g0);
            let tau = PATH_TAU_S / p.scales().time();
            f = PATH_END_DEG
                .iter()
                .filter_map(|g1| {
                    let path = FlightPath {
                        gamma0: p.start.gamma,
                        gamma1: g1.to_radians(),
                        thrust,
                        tau,
                    };
                    fit_stage2(p, 0.0, Some(path), None, dt)
                })
                .collect();
        }
        f
    } else {
        match fit_stage2(p, 0.0, None, None, dt) {
            Some(fl) => vec![fl],
            None if !wide => vec![],
            None => LAST_STAGE_PITCH_STARTS_DEG
                .iter()
                .filter_map(|c| fit_stage2(p, 0.0, None, Some(c.to_radians()), dt))
                .collect(),
        }
    };
    // The most final mass; the first of equals (the grid's order).
    flights
        .into_iter()
        .fold(None, |best: Option<Flight>, fl| match best {
            Some(b) if b.z.last().unwrap()[3] >= fl.z.last().unwrap()[3] => Some(b),
            _ => Some(fl),
        })
}

/// Costates along a flight (see the module doc): lambda at every sample and each
/// separation's nu (the paper's nu_10).
pub struct FlightCostates {
    pub lambda: Vec<[f64; 4]>,
    pub nu_staging: Vec<f64>,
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
    let basis = terminal_basis(&p.terminal());
    let k = basis.len();
    // Backward integration of one fundamental costate solution per basis vector (lambda_m
    // part from 0).
    let mut fund: Vec<Vec<[f64; 4]>> = basis
        .iter()
        .map(|b| {
            let mut l = vec![[0.0; 4]; n];
            l[n - 1] = [b[0], b[1], b[2], 0.0];
            l
        })
        .collect();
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
        let a = fl.law.alpha(t, fl.t1, &z);
        let y = [z[0], z[1], z[2], z[3], l[0], l[1], l[2], l[3]];
        let r = rates_at_control(&p.phase(st), &y, a);
        [r[4], r[5], r[6], r[7]]
    };
    for i in (0..n - 1).rev() {
        let h = fl.t[i + 1] - fl.t[i];
        for l in fund.iter_mut() {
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
    // Least squares for the direction of the coefficients from H_alpha = 0 along the flight.
    let mut a = DMatrix::<f64>::zeros(n, k);
    for i in 0..n {
        let z = fl.z[i];
        let al = fl.law.alpha(fl.t[i], fl.t1, &z);
        let ph = p.phase(fl.stage[i]);
        let zd = z.map(Dual64::from_re);
        let (f, _) = normalised_rates(&ph, &zd, Dual64::from_re(al).derivative());
        for (c, l) in fund.iter().enumerate() {
            a[(i, c)] = l[i][0] * f[0].eps + l[i][1] * f[1].eps + l[i][2] * f[2].eps;
        }
    }
    // A non-finite entry would send the SVD into an endless iteration; a sample whose
    // sensitivity overflowed says nothing about the direction (a zero row).
    a.iter_mut()
        .filter(|v| !v.is_finite())
        .for_each(|v| *v = 0.0);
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
    let mut d: Vec<f64> = (0..k).map(|c| vt[(imin, c)]).collect();
    let combine = |d: &[f64], i: usize, q: usize| -> f64 {
        d.iter().zip(&fund).map(|(dc, l)| dc * l[i][q]).sum()
    };
    // Sign: lambda_V(t_f) must be negative (more speed, more final mass).
    if combine(&d, n - 1, 1) > 0.0 {
        d.iter_mut().for_each(|v| *v = -*v);
    }
    // Scale from H(t_f) = 0 with lambda_m(t_f) = -1.
    let md = |st: Stage| -p.vehicle.mass_flow(st) * p.scales().time() / p.scales().mass;
    let hs = |i: usize, lam: [f64; 3]| {
        let z = fl.z[i];
        let al = fl.law.alpha(fl.t[i], fl.t1, &z);
        let (f, _) = normalised_rates(&p.phase(fl.stage[i]), &z, al);
        lam[0] * f[0] + lam[1] * f[1] + lam[2] * f[2]
    };
    let dir = |i: usize| -> [f64; 3] { std::array::from_fn(|q| combine(&d, i, q)) };
    let stages = p.flown_stages();
    let last = stages.len() - 1;
    let c = md(stages[last]) / hs(n - 1, dir(n - 1));
    let lm_part = |i: usize| c * combine(&d, i, 3);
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
    FlightCostates { lambda, nu_staging }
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
