//! Fixed-step integrators over small state arrays, generic over the number type.

use num_dual::DualNum;

/// The most steps one flight takes (the closed loop's default budget, StepControl::max_steps,
/// and the cap of the solver's flown guesses): an end however its steps read.
pub const MAX_STEPS: u32 = 400_000;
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

/// An embedded explicit Runge-Kutta pair of orders 5(4) with seven stages whose last is taken
/// at the new point (first same as last: the last row of `a` is `b`): the nodes c, the
/// stages' a, the 5th-order weights b and e = b - b* (the error estimate's weights).
pub(crate) struct Pair {
    pub c: [f64; 7],
    pub a: [[f64; 6]; 7],
    pub b: [f64; 7],
    pub e: [f64; 7],
}

/// The weights of Dormand-Prince 5(4), the 5th-order solution's (the last row of its `a`).
const DORMAND_PRINCE_B: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];

/// Dormand-Prince 5(4) (Dormand and Prince 1980; Hairer, Norsett and Wanner, Solving ODEs I,
/// table II.5.2).
pub(crate) const DORMAND_PRINCE: Pair = Pair {
    c: [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0],
    a: [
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
            DORMAND_PRINCE_B[0],
            DORMAND_PRINCE_B[1],
            DORMAND_PRINCE_B[2],
            DORMAND_PRINCE_B[3],
            DORMAND_PRINCE_B[4],
            DORMAND_PRINCE_B[5],
        ],
    ],
    b: DORMAND_PRINCE_B,
    e: [
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ],
};

#[cfg(test)]
/// The weights of Tsitouras' 5(4) pair, the 5th-order solution's (the last row of its `a`).
const TSITOURAS_B: [f64; 7] = [
    0.09646076681806523,
    0.01,
    0.4798896504144996,
    1.379008574103742,
    -3.290069515436081,
    2.324710524099774,
    0.0,
];

/// Tsitouras 5(4) (Ch. Tsitouras, "Runge-Kutta pairs of order 5(4) satisfying only the first
/// column simplifying assumption", Computers & Mathematics with Applications 62 (2011)
/// 770-775, table 1): smaller principal error coefficients than Dormand-Prince at the same
/// six right-hand sides a step. The coefficients are the paper's to 16 digits; the tests
/// below hold their row sums and their orders. Measured in the closed loop, not flown by the
/// product (sim::check, docs/performance.md).
#[cfg(test)]
pub(crate) const TSITOURAS: Pair = Pair {
    c: [0.0, 0.161, 0.327, 0.9, 0.9800255409045097, 1.0, 1.0],
    a: [
        [0.0; 6],
        [0.161, 0.0, 0.0, 0.0, 0.0, 0.0],
        [-0.008480655492356989, 0.335480655492357, 0.0, 0.0, 0.0, 0.0],
        [
            2.8971530571054935,
            -6.359448489975075,
            4.3622954328695815,
            0.0,
            0.0,
            0.0,
        ],
        [
            5.325864828439257,
            -11.748883564062828,
            7.4955393428898365,
            -0.09249506636175525,
            0.0,
            0.0,
        ],
        [
            5.86145544294642,
            -12.92096931784711,
            8.159367898576159,
            -0.071584973281401,
            -0.028269050394068383,
            0.0,
        ],
        [
            TSITOURAS_B[0],
            TSITOURAS_B[1],
            TSITOURAS_B[2],
            TSITOURAS_B[3],
            TSITOURAS_B[4],
            TSITOURAS_B[5],
        ],
    ],
    b: TSITOURAS_B,
    e: [
        -0.001780011052225777,
        -0.0008164344596567469,
        0.007880878010261995,
        -0.1447110071732629,
        0.5823571654525552,
        -0.45808210592918697,
        1.0 / 66.0,
    ],
};

/// One step of the pair `p` of `h` from (`t`, `x`) whose derivative `k1` is known: the seven
/// stages (the last is f(t + h, xn), the next step's first: first same as last), the
/// 5th-order solution xn and its error estimate h sum e k. Six right-hand sides.
pub(crate) fn pair_step<const N: usize>(
    p: &Pair,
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
        for (j, a) in p.a[s].iter().enumerate().take(s) {
            for i in 0..N {
                xs[i] += h * a * k[j][i];
            }
        }
        k[s] = f(t + p.c[s] * h, &xs);
    }
    let mut xn = *x;
    let mut e = [0.0; N];
    for i in 0..N {
        for (ks, (b, w)) in k.iter().zip(p.b.iter().zip(&p.e)) {
            xn[i] += h * b * ks[i];
            e[i] += h * w * ks[i];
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
        let (_, xn, e) = pair_step(&DORMAND_PRINCE, f, t, &x, &k1, h);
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

    /// The pairs' tableaux: every stage's row sums to its node, the weights to 1 and the
    /// error weights to 0, and the last stage is the new point (first same as last).
    #[test]
    fn the_pairs_rows_sum_to_their_nodes() {
        for (name, p) in [("DP5", &DORMAND_PRINCE), ("Tsit5", &TSITOURAS)] {
            for s in 0..7 {
                let sum: f64 = p.a[s].iter().take(s).sum();
                assert!((sum - p.c[s]).abs() < 1e-14, "{name} row {s}: {sum}");
            }
            assert!((p.b.iter().sum::<f64>() - 1.0).abs() < 1e-14, "{name}");
            assert!(p.e.iter().sum::<f64>().abs() < 1e-14, "{name}");
            for j in 0..6 {
                assert!((p.a[6][j] - p.b[j]).abs() < 1e-15, "{name}");
            }
            assert_eq!(p.b[6], 0.0, "{name}");
        }
    }

    /// Global errors in fixed steps on a forced pendulum over 4 s, from the differences of
    /// successive halvings (80, 160, 320 steps): the 5th-order solution's fall 32-fold per
    /// halving (measured 2^5.1 and 2^5.4), the embedded 4th-order one's (xn - e, flown on its
    /// own) 16-fold (2^4.0, 2^4.1). A coefficient wrong by 1e-6 makes it first order.
    #[test]
    fn the_pairs_have_their_orders() {
        let mut f = |t: f64, x: &[f64; 2]| [x[1], -x[0].sin() + 0.3 * (1.3 * t).cos()];
        for (name, p) in [("DP5", &DORMAND_PRINCE), ("Tsit5", &TSITOURAS)] {
            let mut fly = |n: u32, embedded: bool| {
                let h = 4.0 / f64::from(n);
                let mut x = [1.0, 0.0];
                for i in 0..n {
                    let t = f64::from(i) * h;
                    let k1 = f(t, &x);
                    let (_, xn, e) = pair_step(p, &mut f, t, &x, &k1, h);
                    x = if embedded {
                        [xn[0] - e[0], xn[1] - e[1]]
                    } else {
                        xn
                    };
                }
                x
            };
            for (embedded, order) in [(false, 5.0), (true, 4.0)] {
                let y: Vec<[f64; 2]> = [80, 160, 320].iter().map(|&n| fly(n, embedded)).collect();
                let d = |a: &[f64; 2], b: &[f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
                let o = (d(&y[0], &y[1]) / d(&y[1], &y[2])).log2();
                assert!(
                    (order - 0.5..order + 0.5).contains(&o),
                    "{name}: order {o} where {order} (embedded: {embedded})"
                );
            }
        }
    }
}
