//! The automatic start: from nothing but the problem to a converged multiple-shooting
//! solution, with no one's answer as a seed.
//!
//! 1. Vacuum (aerodynamic scale k = 0). The steering depends only on the direction of
//!    (lambda_r, lambda_V, lambda_gamma): lambda_m enters neither the controls nor their
//!    costate equations, and the common scale cancels. With lambda_V(0) = -1, two shape
//!    unknowns (lambda_r(0), u = -lambda_gamma(0) / V(0), roughly the initial thrust angle) and
//!    t_f are found by Newton from psi_12 = psi_13 = 0 and the transversality direction
//!    condition det[lambda(t_f), grad psi_12, grad psi_13] = 0 (lambda(t_f) in the span of the
//!    constraint gradients). The remaining unknowns (the scale, lambda_m(0), nu_10, nu_12,
//!    nu_13) then follow in closed form from lambda_m(t_f) = -1, H(t_f) = 0, H continuous at
//!    staging and the transversality conditions. The Newton starts are a fixed grid, t_f
//!    from the rocket equation with a generic 9 km/s ascent budget.
//! 2. Multiple shooting at k = 0 from that single-shooting solution.
//! 3. Continuation in k from 0 to 1, each step warm-started from the last (step halved on
//!    failure).

use super::hamiltonian::Phase;
use super::newton::{self, NewtonSettings};
use super::problem::Problem;
use super::shooting::{integrate_arc, psi, Layout, Shooting};
use crate::model::{scales, Stage};
use nalgebra::{DVector, Matrix3, Vector3, U1};
use num_dual::{DualNum, DualSVec64};

/// Record of the automatic start, for the summary and for errors.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct StartLog {
    pub vacuum_newton_starts_tried: usize,
    pub vacuum_residual_history: Vec<f64>,
    pub continuation_steps: Vec<(f64, usize)>,
}

/// Single-shooting run with shape costates lambda(0) = (lr0, -1, -u V0, 0), generic so that
/// the Newton Jacobian comes by AD. Returns (end of stage 1, end of stage 2).
pub fn shape_run<T: DualNum<f64> + Copy>(p: &Problem, lr0: T, u: T, tf: T, dt: f64) -> ([T; 8], [T; 8]) {
    let z0 = p.start.normalised();
    let t1 = p.stage1_duration();
    let ts = scales::time();
    let y0 = [T::from(z0[0]), T::from(z0[1]), T::from(z0[2]), T::from(z0[3]), lr0, T::from(-1.0), -u * z0[1], T::from(0.0)];
    let mut y = y0;
    let mut e1 = y0;
    if p.has_staging() {
        let n = ((t1 * ts) / dt).ceil().max(4.0) as usize;
        y = integrate_arc(&p.phase(Stage::One), y, T::from(t1), n);
        e1 = y;
        y[3] -= p.dropped_normalised();
    }
    let d2 = tf - t1;
    let n = ((d2.re() * ts) / dt).ceil().max(4.0) as usize;
    let yf = integrate_arc(&p.phase(Stage::Two), y, d2, n);
    (e1, yf)
}

pub fn shape_residual<T: DualNum<f64> + Copy>(p: &Problem, yf: &[T; 8]) -> [T; 3] {
    let (ia, e2) = p.target_normalised();
    let zs: [num_dual::DualVec<T, f64, nalgebra::Const<3>>; 3] =
        std::array::from_fn(|i| num_dual::DualSVec::<T, f64, 3>::from_re(yf[i]).derivative(i));
    let (p12, p13) = psi(&zs, ia, e2);
    let g12 = p12.eps.unwrap_generic(nalgebra::Const::<3>, U1);
    let g13 = p13.eps.unwrap_generic(nalgebra::Const::<3>, U1);
    let l = [yf[4], yf[5], yf[6]];
    let unit = |v: [T; 3]| {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / n, v[1] / n, v[2] / n]
    };
    let (a, b, c) = (unit(l), unit([g12[0], g12[1], g12[2]]), unit([g13[0], g13[1], g13[2]]));
    let det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
    [p12.re, p13.re, det]
}

/// Newton on the three shape unknowns from one start. Returns (lr0, u, tf) and the history.
fn shape_newton(p: &Problem, start: [f64; 3], dt: f64) -> (Option<[f64; 3]>, Vec<f64>) {
    let mut x = start;
    let mut hist = Vec::new();
    let eval = |x: &[f64; 3]| -> Option<[f64; 3]> {
        let (_, yf) = shape_run(p, x[0], x[1], x[2], dt);
        let r = shape_residual(p, &yf);
        let ok = r.iter().all(|v| v.is_finite()) && sane(&yf);
        ok.then_some(r)
    };
    for _ in 0..40 {
        let d: [DualSVec64<3>; 3] = std::array::from_fn(|i| DualSVec64::from_re(x[i]).derivative(i));
        let (_, yf) = shape_run(p, d[0], d[1], d[2], dt);
        let yr = yf.map(|v| v.re);
        if !sane(&yr) {
            return (None, hist);
        }
        let r = shape_residual(p, &yf);
        let f = Vector3::new(r[0].re, r[1].re, r[2].re);
        let norm = f.norm();
        hist.push(norm);
        if !norm.is_finite() {
            return (None, hist);
        }
        if norm < 1e-12 {
            return (Some(x), hist);
        }
        let mut j = Matrix3::zeros();
        for i in 0..3 {
            let g = r[i].eps.unwrap_generic(nalgebra::Const::<3>, U1);
            for k in 0..3 {
                j[(i, k)] = g[k];
            }
        }
        let Some(dx) = j.lu().solve(&(-f)) else { return (None, hist) };
        // Keep steps physical: t_f changes by at most 10%, the shape unknowns by at most 1.
        let scale = (dx[2].abs() / (0.1 * x[2])).max(dx[0].abs()).max(dx[1].abs()).max(1.0);
        let dx = dx / scale;
        let mut lambda = 1.0;
        let mut ok = false;
        while lambda > 1e-4 {
            let xn = [x[0] + lambda * dx[0], x[1] + lambda * dx[1], x[2] + lambda * dx[2]];
            if let Some(rn) = eval(&xn) {
                if Vector3::from(rn).norm() < (1.0 - 1e-4 * lambda) * norm {
                    x = xn;
                    ok = true;
                    break;
                }
            }
            lambda *= 0.5;
        }
        if !ok {
            return (if norm < 1e-9 { Some(x) } else { None }, hist);
        }
    }
    (None, hist)
}

/// A trajectory end that is still a launch: above ground, finite, moving forward.
fn sane(y: &[f64; 8]) -> bool {
    y.iter().all(|v| v.is_finite()) && y[0] > 1.0 && y[1] > 0.0 && y[2].abs() < 1.5
}

/// A rocket-equation estimate of the normalised t_f for a generic 9 km/s ascent budget.
pub fn tf_estimate(p: &Problem) -> f64 {
    let veh = &p.vehicle;
    let c = veh.exhaust_velocity();
    let mut dv = 9000.0 - p.start.v;
    let mut t = 0.0;
    let mut m = p.start.m;
    if p.has_staging() {
        dv -= c * (p.start.m / p.stage_mass).ln();
        t += (p.start.m - p.stage_mass) / veh.mass_flow(Stage::One);
        m = p.stage_mass - p.dropped_mass;
    }
    let m_f = m * (-dv.max(500.0) / c).exp();
    (t + (m - m_f) / veh.mass_flow(Stage::Two)) / scales::time()
}

/// Closed-form completion of a shape solution into the full unknown vector of `sys`.
pub fn complete(p: &Problem, shape: [f64; 3], sys: &Shooting, dt: f64) -> DVector<f64> {
    let (lr0, u, tf) = (shape[0], shape[1], shape[2]);
    let (e1, yf) = shape_run(p, lr0, u, tf, dt);
    let ph2 = p.phase(Stage::Two);
    let md1 = -p.vehicle.mass_flow(Stage::One) * scales::time() / scales::MASS;
    let md2 = -p.vehicle.mass_flow(Stage::Two) * scales::time() / scales::MASS;
    // Shape Hamiltonian without the lambda_m term: H = c Hs + lambda_m m'.
    let hs = |ph: &Phase, y: &[f64; 8], md: f64| super::hamiltonian::hamiltonian_at(ph, y) - y[7] * md;
    let hs_f = hs(&ph2, &yf, md2);
    // H(t_f) = 0 with lambda_m(t_f) = -1: c Hs(t_f) - m'_2 = 0.
    let c = md2 / hs_f;
    // lambda_m(t) = lambda_m(0) + c Lm(t) (+ nu_10 after staging); Lm from the shape run.
    let lm_f_shape = yf[7];
    let (lm0, nu10) = if p.has_staging() {
        let lm_s_shape = e1[7];
        let lm_plus = -1.0 - c * (lm_f_shape - lm_s_shape);
        // H continuous at staging: lambda_m(ts-) m'_1 = lambda_m(ts+) m'_2
        // (the shape part of H is continuous: same state, same lambda_r,V,gamma).
        let lm_minus = lm_plus * md2 / md1;
        (lm_minus - c * lm_s_shape, lm_plus - lm_minus)
    } else {
        (-1.0 - c * lm_f_shape, 0.0)
    };
    // nu_12, nu_13 by least squares on c lambda(t_f) = nu_12 grad psi_12 + nu_13 grad psi_13.
    let (ia, e2) = p.target_normalised();
    let zs: [num_dual::DualVec<f64, f64, nalgebra::Const<3>>; 3] =
        std::array::from_fn(|i| num_dual::DualSVec::<f64, f64, 3>::from_re(yf[i]).derivative(i));
    let (p12, p13) = psi(&zs, ia, e2);
    let g12 = p12.eps.unwrap_generic(nalgebra::Const::<3>, U1);
    let g13 = p13.eps.unwrap_generic(nalgebra::Const::<3>, U1);
    let a = nalgebra::Matrix3x2::new(g12[0], g13[0], g12[1], g13[1], g12[2], g13[2]);
    let b = Vector3::new(c * yf[4], c * yf[5], c * yf[6]);
    let nu = (a.transpose() * a).lu().solve(&(a.transpose() * b)).unwrap_or_default();
    // Nodes: integrate the scaled costates from t0 through the arcs of `sys`.
    let z0 = p.start.normalised();
    let mut x = DVector::zeros(sys.len());
    let l0 = [c * lr0, -c, -c * u * z0[1], lm0];
    for i in 0..4 {
        x[i] = l0[i];
    }
    if let Some(col) = sys.cols.nu10() {
        x[col] = nu10;
    }
    x[sys.cols.nu12()] = nu[0];
    x[sys.cols.nu13()] = nu[1];
    x[sys.cols.t_f()] = tf;
    fill_nodes(sys, &mut x);
    x
}

/// Set every node of `x` to the integrated value from its predecessor (with the staging jump).
pub fn fill_nodes(sys: &Shooting, x: &mut DVector<f64>) {
    for k in 0..sys.layout.arcs() - 1 {
        let starts = sys.arc_starts(x);
        let (y0, ph, dur, steps) = starts[k];
        let mut e = integrate_arc(&ph, y0, dur, steps);
        if sys.cols.staging && k + 1 == sys.layout.n1 {
            e[3] -= sys.problem.dropped_normalised();
            e[7] += x[sys.cols.nu10().unwrap()];
        }
        for i in 0..8 {
            x[sys.cols.node(k + 1) + i] = e[i];
        }
    }
}

/// Build a shooting system with `n1` and `n2` arcs at step `dt` for problem `p` and a
/// normalised final time guess.
pub fn system(p: &Problem, tf: f64, n1: usize, n2: usize, dt: f64) -> Shooting {
    let t1 = p.stage1_duration() * scales::time();
    let t2 = tf * scales::time() - t1;
    let n1 = if p.has_staging() { n1 } else { 0 };
    Shooting::new(*p, Layout::new(n1, n2, t1, t2, dt))
}

/// Errors of the automatic start, naming the stage that failed.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("vacuum shape search: no Newton start of the {tried}-point grid converged (best residual history: {best:?})")]
    Vacuum { tried: usize, best: Vec<f64> },
    #[error("multiple shooting at {stage}: did not converge ({why}); residual history {history:?}")]
    Shooting { stage: String, why: String, history: Vec<f64> },
}

/// Find the vacuum (k = 0) solution of `p` from the grid of shape starts.
pub fn vacuum_solution(p: &Problem, n1: usize, n2: usize, dt: f64, log: &mut StartLog) -> Result<(Shooting, DVector<f64>), StartError> {
    let pv = p.with_aero_scale(0.0);
    let tf0 = tf_estimate(&pv);
    let mut best: Vec<f64> = Vec::new();
    let mut tried = 0;
    // The grid: initial thrust angle u from 0 outwards, lambda_r(0) over a wide range.
    let us = [0.0, 0.1, -0.1, 0.2, 0.3];
    let lrs = [0.0, 1.0, -1.0, 2.0, -2.0, 4.0, -4.0, 8.0];
    let tfs = [1.0, 0.9, 1.1];
    let coarse = 2.0_f64.max(dt);
    for &tfm in &tfs {
        for &u in &us {
            for &lr in &lrs {
                tried += 1;
                let (sol, hist) = shape_newton(&pv, [lr, u, tf0 * tfm], coarse);
                if sol.is_none() {
                    if best.is_empty() || hist.last().copied().unwrap_or(f64::INFINITY) < best.last().copied().unwrap_or(f64::INFINITY) {
                        best = hist;
                    }
                    continue;
                }
                // Refine at the solve's own step.
                let (sol, hist) = shape_newton(&pv, sol.unwrap(), dt);
                let Some(shape) = sol else { continue };
                log.vacuum_newton_starts_tried = tried;
                log.vacuum_residual_history = hist;
                let sys = system(&pv, shape[2], n1, n2, dt);
                let x = complete(&pv, shape, &sys, dt);
                return Ok((sys, x));
            }
        }
    }
    Err(StartError::Vacuum { tried, best })
}

/// Settings of a solve.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct SolveSettings {
    /// Shooting arcs before staging (the paper used 2).
    pub n1: usize,
    /// Shooting arcs after staging (the paper used 3).
    pub n2: usize,
    /// Target RK4 step \[s\].
    pub dt: f64,
    pub newton: NewtonSettings,
}

impl Default for SolveSettings {
    fn default() -> Self {
        SolveSettings { n1: 2, n2: 3, dt: 0.25, newton: NewtonSettings::default() }
    }
}

/// Solve `p` from nothing: vacuum shape search, multiple shooting, continuation in the
/// aerodynamic scale to `p` itself.
pub fn solve_from_scratch(p: &Problem, s: &SolveSettings) -> Result<(Shooting, DVector<f64>, StartLog), StartError> {
    let mut log = StartLog::default();
    let (sys0, x0) = vacuum_solution(p, s.n1, s.n2, s.dt, &mut log)?;
    let out = newton::solve(&sys0, x0, &s.newton);
    if !out.converged {
        return Err(StartError::Shooting { stage: "vacuum (k = 0)".into(), why: out.why, history: out.history });
    }
    log.continuation_steps.push((0.0, out.history.len()));
    let mut x = out.x;
    let layout = sys0.layout.clone();
    let (mut k, mut step) = (0.0f64, 0.25f64);
    while k < 1.0 {
        let kn = (k + step).min(1.0);
        let sys = Shooting::new(p.with_aero_scale(kn), layout.clone());
        let out = newton::solve(&sys, x.clone(), &NewtonSettings { max_iter: 15, ..s.newton });
        if out.converged {
            log.continuation_steps.push((kn, out.history.len()));
            x = out.x;
            k = kn;
            step = (step * 1.5).min(0.5);
        } else {
            step *= 0.5;
            if step < 1e-3 {
                return Err(StartError::Shooting {
                    stage: format!("continuation in the aerodynamic scale, from k = {k:.4}"),
                    why: out.why,
                    history: out.history,
                });
            }
        }
    }
    let sys = Shooting::new(*p, layout);
    Ok((sys, x, log))
}

/// Re-solve a nearby problem warm-started from a solution `(sys, x)` of another one: the
/// same unknowns, Newton from the old values (nodes kept at the same fractions of each
/// stage). Continuation in a blend of the two starts when the direct step fails.
pub fn resolve(p: &Problem, sys: &Shooting, x: &DVector<f64>, newton_settings: &NewtonSettings) -> Result<(Shooting, DVector<f64>), StartError> {
    let layout = if p.has_staging() == sys.problem.has_staging() {
        sys.layout.clone()
    } else {
        return Err(StartError::Shooting { stage: "warm start".into(), why: "the start changed stage; solve from scratch".into(), history: vec![] });
    };
    let target = Shooting::new(*p, layout.clone());
    let out = newton::solve(&target, x.clone(), newton_settings);
    if out.converged {
        return Ok((target, out.x));
    }
    // Homotopy from the old problem to the new one.
    let (mut s, mut step) = (0.0f64, 0.5f64);
    let mut xs = x.clone();
    let mut last = out;
    while s < 1.0 {
        let sn = (s + step).min(1.0);
        let pb = blend(&sys.problem, p, sn);
        let sb = Shooting::new(pb, layout.clone());
        let out = newton::solve(&sb, xs.clone(), newton_settings);
        if out.converged {
            xs = out.x.clone();
            s = sn;
            step = (step * 1.5).min(0.5);
        } else {
            step *= 0.5;
            if step < 1e-3 {
                return Err(StartError::Shooting { stage: format!("warm re-solve (homotopy at {s:.4})"), why: out.why, history: out.history });
            }
        }
        last = out;
    }
    let _ = last;
    Ok((target, xs))
}

/// The problem a fraction `s` of the way from `a` to `b` (starts, vehicle scales and target).
fn blend(a: &Problem, b: &Problem, s: f64) -> Problem {
    let l = |x: f64, y: f64| x + s * (y - x);
    let mut p = *b;
    p.start.r = l(a.start.r, b.start.r);
    p.start.v = l(a.start.v, b.start.v);
    p.start.gamma = l(a.start.gamma, b.start.gamma);
    p.start.m = l(a.start.m, b.start.m);
    let (va, vb) = (&a.vehicle, &b.vehicle);
    p.vehicle.cl_scale = l(va.cl_scale, vb.cl_scale);
    p.vehicle.cd_scale = l(va.cd_scale, vb.cd_scale);
    p.vehicle.cm_scale = l(va.cm_scale, vb.cm_scale);
    p.vehicle.density_scale = l(va.density_scale, vb.density_scale);
    p.vehicle.thrust_scale = l(va.thrust_scale, vb.thrust_scale);
    p.vehicle.exhaust_velocity_scale = l(va.exhaust_velocity_scale, vb.exhaust_velocity_scale);
    p.vehicle.moment_arm = l(va.moment_arm, vb.moment_arm);
    p.target_a = l(a.target_a, b.target_a);
    p.target_e = l(a.target_e, b.target_e);
    p
}
