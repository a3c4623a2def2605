//! Fixed-step integrators over small state arrays, generic over the number type.

use num_dual::DualNum;

/// One classical fourth-order Runge-Kutta step of `x' = f(t, x)` from `t` with step `h`.
pub fn rk4_step<D, const N: usize>(f: &mut impl FnMut(f64, &[D; N]) -> [D; N], t: f64, x: &[D; N], h: f64) -> [D; N]
where
    D: DualNum<f64> + Copy,
{
    let k1 = f(t, x);
    let x2 = axpy(x, &k1, 0.5 * h);
    let k2 = f(t + 0.5 * h, &x2);
    let x3 = axpy(x, &k2, 0.5 * h);
    let k3 = f(t + 0.5 * h, &x3);
    let x4 = axpy(x, &k3, h);
    let k4 = f(t + h, &x4);
    let mut out = *x;
    for i in 0..N {
        out[i] += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (h / 6.0);
    }
    out
}

/// x + a k, elementwise.
pub fn axpy<D: DualNum<f64> + Copy, const N: usize>(x: &[D; N], k: &[D; N], a: f64) -> [D; N] {
    let mut out = *x;
    for i in 0..N {
        out[i] += k[i] * a;
    }
    out
}
