//! The reference's samples: a converged shooting solution at every integration step of every
//! arc, both sides of staging, with phi integrated alongside.

use super::hamiltonian::{controls, hamiltonian_at, rates};
use super::shooting::Shooting;
use crate::model::orbit::OrbitElements;
use crate::model::Stage;
use nalgebra::DVector;
use serde::Serialize;

/// One output point of the reference (SI units and radians; costates normalised).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Sample {
    pub t: f64,
    pub stage: Stage,
    pub r: f64,
    pub phi: f64,
    pub v: f64,
    pub gamma: f64,
    pub m: f64,
    /// Costates (lambda_r, lambda_V, lambda_gamma, lambda_m), normalised units.
    pub lambda: [f64; 4],
    pub theta: f64,
    pub alpha: f64,
    pub beta: f64,
    pub lambda_q: f64,
    pub hamiltonian: f64,
    /// d^2 H / d theta^2 along the moment balance (Legendre-Clebsch: >= 0).
    pub h_theta_theta: f64,
    pub qbar: f64,
    pub mach: f64,
    pub thrust: f64,
    pub a: f64,
    pub e: f64,
    /// Time derivatives \[per s\] of (r, V, gamma, theta, beta) along the solution, for
    /// cubic Hermite interpolation (states from the equations of motion, controls by the
    /// chain rule through the optimality condition).
    pub rates: [f64; 5],
}

/// Sample a converged shooting solution at every integration step of every arc (both sides
/// of staging), integrating phi alongside.
pub fn sample(sys: &Shooting, x: &DVector<f64>) -> Vec<Sample> {
    let sc = sys.problem.scales();
    let (ls, vs, ts, ms) = (sc.length, sc.velocity(), sc.time(), sc.mass);
    let mut out = Vec::new();
    let mut t = 0.0;
    let mut phi = 0.0;
    let mut k_arc = 0;
    for (y0, ph, dur, steps) in sys.arc_starts(x) {
        let h = 1.0 / steps as f64;
        let mut y = y0;
        let f = |y: &[f64; 8]| rates(&ph, y).map(|v| v * dur);
        let phidot = |y: &[f64; 8]| dur * y[1] * y[2].cos() / y[0];
        let record = |y: &[f64; 8], t: f64, phi: f64, out: &mut Vec<Sample>| {
            let c = controls(&ph, y);
            let (r, v, m) = (y[0] * ls, y[1] * vs, y[3] * ms);
            let fo = ph.vehicle.forces(ph.stage, r, v, c.alpha);
            let el = OrbitElements::from_state(&sys.problem.vehicle.def.planet, r, v, y[2]);
            // Directional derivative along the flow: y + eps y'.
            let yd0 = rates(&ph, y);
            let yd: [num_dual::Dual64; 8] =
                std::array::from_fn(|i| num_dual::Dual64::new(y[i], yd0[i]));
            let ad = super::hamiltonian::alpha_of(&ph, &yd);
            let zd = [yd[0], yd[1], yd[2], yd[3]];
            let (_, bd) = super::hamiltonian::normalised_rates(&ph, &zd, ad);
            let rates_si = [
                yd0[0] * ls / ts,
                yd0[1] * vs / ts,
                yd0[2] / ts,
                (yd0[2] + ad.eps) / ts,
                bd.eps / ts,
            ];
            out.push(Sample {
                rates: rates_si,
                t: t * ts,
                stage: ph.stage,
                r,
                phi,
                v,
                gamma: y[2],
                m,
                lambda: [y[4], y[5], y[6], y[7]],
                theta: y[2] + c.alpha,
                alpha: c.alpha,
                beta: c.beta,
                lambda_q: c.lambda_q,
                hamiltonian: hamiltonian_at(&ph, y),
                h_theta_theta: c.h_alpha_alpha,
                qbar: fo.qbar,
                mach: fo.mach,
                thrust: fo.thrust,
                a: el.a,
                e: el.e,
            });
        };
        record(&y, t, phi, &mut out);
        // The arc's state and costates with phi alongside (phi feeds nothing back).
        let mut g = |_t: f64, w: &[f64; 9]| {
            let y: [f64; 8] = std::array::from_fn(|i| w[i]);
            let d = f(&y);
            std::array::from_fn::<f64, 9, _>(|i| if i < 8 { d[i] } else { phidot(&y) })
        };
        for k in 0..steps {
            let w: [f64; 9] = std::array::from_fn(|i| if i < 8 { y[i] } else { phi });
            let wn = crate::integrate::rk4_step(&mut g, 0.0, &w, h);
            y = std::array::from_fn(|i| wn[i]);
            phi = wn[8];
            if k + 1 < steps {
                record(&y, t + dur * (k + 1) as f64 * h, phi, &mut out);
            }
        }
        t += dur;
        // An interior arc end is recorded by the next arc's start (its shooting node), except
        // at staging (the state before the jump) and at the final time.
        k_arc += 1;
        let lay = &sys.layout;
        if k_arc == lay.arcs() || lay.stage_of_arc(k_arc) != lay.stage_of_arc(k_arc - 1) {
            record(&y, t, phi, &mut out);
        }
    }
    out
}
