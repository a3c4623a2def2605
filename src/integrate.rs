//! Fixed-step integrators over small state arrays, generic over the number type.

use num_dual::DualNum;
use std::ops::{Add, Div, Mul};

/// A right-hand side x' = f(t, x) for the integrators: any closure, or a type whose evaluation
/// is always inlined (the lane engine's: a closure compiled apart from its target-feature
/// caller would call every vector instruction out of line).
pub trait Rhs<H, D, const N: usize> {
    fn at(&mut self, t: H, x: &[D; N]) -> [D; N];
}

impl<H, D, const N: usize, F: FnMut(H, &[D; N]) -> [D; N]> Rhs<H, D, N> for F {
    #[inline(always)]
    fn at(&mut self, t: H, x: &[D; N]) -> [D; N] {
        self(t, x)
    }
}

/// One classical fourth-order Runge-Kutta step of `x' = f(t, x)` from `t` with step `h`.
pub fn rk4_step<D, const N: usize>(
    f: &mut impl FnMut(f64, &[D; N]) -> [D; N],
    t: f64,
    x: &[D; N],
    h: f64,
) -> [D; N]
where
    D: DualNum<f64> + Copy,
{
    let k1 = f(t, x);
    rk4_step_from(f, t, x, &k1, h).0
}

/// An RK4 step whose first stage `k1 = f(t, x)` the caller already has (the closed loop's
/// bookkeeping computed it). Returns the new state and the last stage k4 (the closed loop's
/// error estimate, sim/step.rs, reads it). The state's numbers D and the step's H may differ:
/// dual states with an f64 step (the optimal-control solver), or one step per lane (the
/// closed loop, D = H).
#[inline(always)]
pub(crate) fn rk4_step_from<D, H, const N: usize>(
    f: &mut impl Rhs<H, D, N>,
    t: H,
    x: &[D; N],
    k1: &[D; N],
    h: H,
) -> ([D; N], [D; N])
where
    D: Copy + Add<Output = D> + Mul<H, Output = D> + Mul<f64, Output = D>,
    H: Copy + Add<Output = H> + Mul<f64, Output = H> + Div<f64, Output = H>,
{
    let hh = h * 0.5;
    let x2 = axpy(x, k1, hh);
    let k2 = f.at(t + hh, &x2);
    let x3 = axpy(x, &k2, hh);
    let k3 = f.at(t + hh, &x3);
    let x4 = axpy(x, &k3, h);
    let k4 = f.at(t + h, &x4);
    let h6 = h / 6.0;
    let mut out = *x;
    for i in 0..N {
        out[i] = x[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * h6;
    }
    (out, k4)
}

/// The cubic Hermite basis (h00, h10, h01, h11) at u in [0, 1]: the interpolant on an
/// interval of length h is h00 v0 + h10 h d0 + h01 v1 + h11 h d1.
#[inline]
pub(crate) fn hermite_basis(u: f64) -> [f64; 4] {
    let (u2, u3) = (u * u, u * u * u);
    [
        2.0 * u3 - 3.0 * u2 + 1.0,
        u3 - 2.0 * u2 + u,
        -2.0 * u3 + 3.0 * u2,
        u3 - u2,
    ]
}

/// Cubic Hermite interpolation between (v0, slope d0) and (v1, slope d1) over an interval of
/// length h, at the fraction u.
#[inline]
pub(crate) fn hermite(v0: f64, d0: f64, v1: f64, d1: f64, h: f64, u: f64) -> f64 {
    let [h00, h10, h01, h11] = hermite_basis(u);
    h00 * v0 + h10 * h * d0 + h01 * v1 + h11 * h * d1
}

/// x + a k, elementwise.
#[inline(always)]
pub(crate) fn axpy<D, H, const N: usize>(x: &[D; N], k: &[D; N], a: H) -> [D; N]
where
    D: Copy + Add<Output = D> + Mul<H, Output = D>,
    H: Copy,
{
    let mut out = *x;
    for i in 0..N {
        out[i] = x[i] + k[i] * a;
    }
    out
}

/// Most steps (accepted and rejected) one `dopri5` call may take.
pub(crate) const DOPRI5_MAX_STEPS: u64 = 10_000_000;

/// Dormand-Prince 5(4): the nodes c, the stages' a, the 5th-order weights b and b - b* (the
/// error estimate's weights).
const DP5_C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const DP5_A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const DP5_B: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
const DP5_E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// One Dormand-Prince step of `h` from (`t`, `x`) whose derivative `k1` is known: the seven
/// stages (the last is f(t + h, xn), the next step's first: first same as last), the
/// 5th-order solution xn and its error estimate h sum (b - b*) k. Six right-hand sides.
pub(crate) fn dp5_step<const N: usize>(
    f: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    t: f64,
    x: &[f64; N],
    k1: &[f64; N],
    h: f64,
) -> ([[f64; N]; 7], [f64; N], [f64; N]) {
    let mut k = [[0.0; N]; 7];
    k[0] = *k1;
    for s in 1..7 {
        let mut xs = *x;
        for (j, a) in DP5_A[s].iter().enumerate().take(s) {
            for i in 0..N {
                xs[i] += h * a * k[j][i];
            }
        }
        k[s] = f(t + DP5_C[s] * h, &xs);
    }
    let mut xn = *x;
    let mut e = [0.0; N];
    for i in 0..N {
        for s in 0..7 {
            xn[i] += h * DP5_B[s] * k[s][i];
            e[i] += h * DP5_E[s] * k[s][i];
        }
    }
    (k, xn, e)
}

/// Adaptive Dormand-Prince 5(4) integration of `x' = f(t, x)` from `t0` to `t1` with mixed
/// tolerance `atol + rtol |x|` per component; returns x(t1). For checking fixed-step results.
pub(crate) fn dopri5<const N: usize>(
    f: &mut impl FnMut(f64, &[f64; N]) -> [f64; N],
    t0: f64,
    t1: f64,
    x0: &[f64; N],
    rtol: f64,
    atol: &[f64; N],
) -> [f64; N] {
    let mut t = t0;
    let mut x = *x0;
    let mut h = (t1 - t0) / 100.0;
    let mut steps = 0u64;
    while t < t1 {
        // A non-finite state or error estimate, or a step budget spent, ends the integration
        // with a NaN state (the caller sees it) instead of looping for ever.
        steps += 1;
        if steps > DOPRI5_MAX_STEPS || !h.is_finite() || h <= 0.0 {
            return [f64::NAN; N];
        }
        if t + h > t1 {
            h = t1 - t;
        }
        let k1 = f(t, &x);
        let (_, xn, e) = dp5_step(f, t, &x, &k1, h);
        let mut err = 0.0f64;
        for i in 0..N {
            let sc = atol[i] + rtol * x[i].abs().max(xn[i].abs());
            let r = (e[i] / sc).abs();
            err = if r.is_nan() {
                f64::INFINITY
            } else {
                err.max(r)
            };
        }
        if !err.is_finite() && h.abs() < 1e-12 {
            return [f64::NAN; N];
        }
        if err <= 1.0 || h.abs() < 1e-12 {
            t += h;
            x = xn;
        }
        let fac = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        h *= fac;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dopri5_ends_with_nan_instead_of_looping_on_a_nan_derivative() {
        let mut f = |t: f64, x: &[f64; 1]| if t > 0.5 { [f64::NAN] } else { [-x[0]] };
        let t = std::time::Instant::now();
        let x = dopri5(&mut f, 0.0, 1.0, &[1.0], 1e-10, &[1e-12]);
        assert!(x[0].is_nan());
        assert!(t.elapsed().as_secs_f64() < 5.0);
    }

    #[test]
    fn dopri5_integrates_a_harmonic_oscillator() {
        let mut f = |_t: f64, x: &[f64; 2]| [x[1], -x[0]];
        let x = dopri5(&mut f, 0.0, 10.0, &[1.0, 0.0], 1e-12, &[1e-14, 1e-14]);
        assert!(
            (x[0] - 10f64.cos()).abs() < 1e-9 && (x[1] + 10f64.sin()).abs() < 1e-9,
            "{x:?}"
        );
    }
}
