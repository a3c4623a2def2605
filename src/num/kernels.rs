//! Branch-free transcendentals over lanes (exp, sin/cos, atan, atan2): range reduction and
//! polynomial or rational kernels written with lane operations only (selects instead of
//! branches), so that they vectorize. Accuracy against the platform's libm, measured by the
//! tests below over the ranges the closed loop visits and beyond: within 2 ulp (exp, sin, cos)
//! and 3 ulp (atan, atan2) in relative terms; the closed loop built on them agrees with the
//! scalar (libm) path within micrometres (tests/lanes.rs).
//!
//! - exp: x = n ln2 + r, |r| <= ln2/2 (Cody-Waite, two-part ln 2), e^r by its Taylor series to
//!   r^13 (truncation below 5e-18), times 2^n built in the exponent bits. Arguments are clamped
//!   to [-708, 709] (no overflow to infinity, no subnormals; the model never gets near).
//! - sin/cos: x = n pi/2 + r, |r| <= pi/4 (three-part pi/2), the fdlibm/musl minimax kernels
//!   __sin and __cos, quadrant swap and signs from n's low bits. Valid for |x| < 1e6.
//! - atan: Cephes' reduction to |x| <= 0.66 (x > tan(3 pi/8): pi/2 - atan(1/x); x > 0.66:
//!   pi/4 + atan((x-1)/(x+1))) and its degree 4/5 rational approximation.

// The published coefficients are kept as published (their extra digits round to the same f64).
#![allow(clippy::excessive_precision)]

use super::simd::L;
use num_dual::DualNum;

/// The transcendental functions of the model over the number R: `Libm` (the platform's: the
/// scalar path and the optimal-control solver; for lanes, lane by lane, which makes a lane
/// evaluation the scalar one bit for bit) or `Poly` (this module's kernels, the lane engine).
pub trait Kernels<R>: Copy {
    fn exp(x: R) -> R;
    fn sin_cos(x: R) -> (R, R);
    #[inline(always)]
    fn sin(x: R) -> R {
        Self::sin_cos(x).0
    }
    fn atan(x: R) -> R;
    fn atan2(y: R, x: R) -> R;
    /// exp(x), where exp(x0) = e0 is known at a nearby x0: `exp`, but for kernels that lose
    /// digits of a large argument (the shaders' f32 exp), which take e0 exp(x - x0).
    #[inline(always)]
    fn exp_from(x: R, _x0: R, _e0: R) -> R {
        Self::exp(x)
    }
}

/// This module's vectorizable kernels, for lanes.
#[derive(Clone, Copy, Debug, Default)]
pub struct Poly;

/// The platform's libm (through num-dual for one run, f64 or dual; lane by lane for lanes).
#[derive(Clone, Copy, Debug, Default)]
pub struct Libm;

impl<D: DualNum<f64> + Copy> Kernels<D> for Libm {
    #[inline(always)]
    fn exp(x: D) -> D {
        x.exp()
    }
    #[inline(always)]
    fn sin_cos(x: D) -> (D, D) {
        x.sin_cos()
    }
    #[inline(always)]
    fn sin(x: D) -> D {
        x.sin()
    }
    #[inline(always)]
    fn atan(x: D) -> D {
        x.atan()
    }
    #[inline(always)]
    fn atan2(y: D, x: D) -> D {
        y.atan2(x)
    }
}

impl<const W: usize> Kernels<L<W>> for Libm {
    #[inline(always)]
    fn exp(x: L<W>) -> L<W> {
        x.map(f64::exp)
    }
    #[inline(always)]
    fn sin_cos(x: L<W>) -> (L<W>, L<W>) {
        (x.map(f64::sin), x.map(f64::cos))
    }
    #[inline(always)]
    fn sin(x: L<W>) -> L<W> {
        x.map(f64::sin)
    }
    #[inline(always)]
    fn atan(x: L<W>) -> L<W> {
        x.map(f64::atan)
    }
    #[inline(always)]
    fn atan2(y: L<W>, x: L<W>) -> L<W> {
        let mut o = y;
        for i in 0..W {
            o.0[i] = y.0[i].atan2(x.0[i]);
        }
        o
    }
}

impl<const W: usize> Kernels<L<W>> for Poly {
    #[inline(always)]
    fn exp(x: L<W>) -> L<W> {
        exp(x)
    }
    #[inline(always)]
    fn sin_cos(x: L<W>) -> (L<W>, L<W>) {
        sin_cos(x)
    }
    #[inline(always)]
    fn atan(x: L<W>) -> L<W> {
        atan(x)
    }
    #[inline(always)]
    fn atan2(y: L<W>, x: L<W>) -> L<W> {
        atan2(y, x)
    }
}

/// 1.5 * 2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// Round to the nearest integer (|x| < 2^51): the value, and its bit pattern with the integer
/// (two's complement) in the low bits.
#[inline(always)]
fn round_magic<const W: usize>(x: L<W>) -> (L<W>, super::simd::U<W>) {
    let t = x + ROUND_MAGIC;
    (t - ROUND_MAGIC, t.to_bits())
}

/// Horner evaluation of c[0] + c[1] x + ... (coefficients in increasing degree), fused.
#[inline(always)]
fn horner<const W: usize, const N: usize>(x: L<W>, c: &[f64; N]) -> L<W> {
    let mut p = L::splat(c[N - 1]);
    for k in (0..N - 1).rev() {
        p = p.mul_add(x, L::splat(c[k]));
    }
    p
}

/// a + b z, fused.
#[inline(always)]
fn lin<const W: usize>(z: L<W>, a: f64, b: f64) -> L<W> {
    z.mul_add(L::splat(b), L::splat(a))
}

/// One Horner step p z + c, fused.
#[inline(always)]
fn step<const W: usize>(p: L<W>, z: L<W>, c: f64) -> L<W> {
    p.mul_add(z, L::splat(c))
}

/// e^x.
#[inline(always)]
pub fn exp<const W: usize>(x: L<W>) -> L<W> {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    // 1/k!, k = 0..13.
    const C: [f64; 14] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
        1.0 / 40320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    // clamp keeps NaN.
    let x = x.clamp(-708.0, 709.0);
    let (n, bits) = round_magic(x * std::f64::consts::LOG2_E);
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = horner(r, &C);
    // 2^n: (n + 1023) in the exponent field (n in [-1022, 1023] after the clamp).
    let scale = bits.wrapping_add(1023).shl::<52>().to_f64();
    p * scale
}

/// (sin x, cos x).
#[inline(always)]
pub fn sin_cos<const W: usize>(x: L<W>) -> (L<W>, L<W>) {
    const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
    const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
    const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
    const S: [f64; 6] = [
        -1.666_666_666_666_663_243_48e-1,
        8.333_333_333_322_489_461_24e-3,
        -1.984_126_982_985_794_931_34e-4,
        2.755_731_370_707_006_767_89e-6,
        -2.505_076_025_340_686_341_95e-8,
        1.589_690_995_211_550_102_21e-10,
    ];
    const C: [f64; 6] = [
        4.166_666_666_666_660_190_37e-2,
        -1.388_888_888_887_410_957_49e-3,
        2.480_158_728_947_672_941_78e-5,
        -2.755_731_435_139_066_330_35e-7,
        2.087_572_321_298_174_827_90e-9,
        -1.135_964_755_778_819_482_65e-11,
    ];
    let (n, bits) = round_magic(x * std::f64::consts::FRAC_2_PI);
    let r = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3;
    let z = r * r;
    let w = z * z;
    // musl __sin(r, 0, 0).
    let sr = (z * w).mul_add(
        lin(z, S[4], S[5]),
        z.mul_add(lin(z, S[2], S[3]), L::splat(S[1])),
    );
    let s = (z * r).mul_add(z.mul_add(sr, L::splat(S[0])), r);
    // musl __cos(r, 0).
    let cr = (w * w).mul_add(
        z.mul_add(lin(z, C[4], C[5]), L::splat(C[3])),
        z * z.mul_add(lin(z, C[1], C[2]), L::splat(C[0])),
    );
    let hz = z * 0.5;
    let one_m = 1.0 - hz;
    let c = one_m + z.mul_add(cr, (1.0 - one_m) - hz);
    // Quadrant q = n mod 4: sin = (s, c, -s, -c)[q], cos = (c, -s, -c, s)[q].
    let q = bits.and(3);
    let swap = q.and(1).ne0();
    let sin_abs = swap.select(c, s);
    let cos_abs = swap.select(s, c);
    let sin_sign = q.and(2).shl::<62>();
    let cos_sign = q.wrapping_add(1).and(2).shl::<62>();
    (
        sin_abs.to_bits().xor(sin_sign).to_f64(),
        cos_abs.to_bits().xor(cos_sign).to_f64(),
    )
}

/// atan x.
#[inline(always)]
pub fn atan<const W: usize>(x: L<W>) -> L<W> {
    const P: [f64; 5] = [
        -8.750_608_600_031_904_122_785e-1,
        -1.615_753_718_733_365_076_637e1,
        -7.500_855_792_314_704_667_340e1,
        -1.228_866_684_490_136_173_410e2,
        -6.485_021_904_942_025_371_773e1,
    ];
    const Q: [f64; 5] = [
        2.485_846_490_142_306_297_962e1,
        1.650_270_098_316_988_542_046e2,
        4.328_810_604_912_902_668_951e2,
        4.853_903_996_359_136_964_868e2,
        1.945_506_571_482_613_964_425e2,
    ];
    const MOREBITS: f64 = 6.123_233_995_736_765_886_130e-17;
    const T3P8: f64 = 2.414_213_562_373_095_048_80;
    let a = x.abs();
    let big = a.gt(L::splat(T3P8));
    let mid = a.gt(L::splat(0.66)).and(big.not());
    let num = big.select(L::splat(-1.0), mid.select(a - 1.0, a));
    let den = big.select(a, mid.select(a + 1.0, L::splat(1.0)));
    let y0 = big.select(
        L::splat(std::f64::consts::FRAC_PI_2),
        mid.select(L::splat(std::f64::consts::FRAC_PI_4), L::splat(0.0)),
    );
    let more = big.select(
        L::splat(MOREBITS),
        mid.select(L::splat(0.5 * MOREBITS), L::splat(0.0)),
    );
    let t = num / den;
    let z = t * t;
    let p = step(
        step(step(step(L::splat(P[0]), z, P[1]), z, P[2]), z, P[3]),
        z,
        P[4],
    ) * z;
    let q = step(
        step(step(step(z + Q[0], z, Q[1]), z, Q[2]), z, Q[3]),
        z,
        Q[4],
    );
    let r = y0 + (t.mul_add(p / q, t) + more);
    // The sign of x.
    let sign = x.to_bits().and(1 << 63);
    r.to_bits().xor(sign).to_f64()
}

/// atan2(y, x) for x != 0 or y != 0 (the airflow's angle; x = y = 0 is guarded there).
#[inline(always)]
pub fn atan2<const W: usize>(y: L<W>, x: L<W>) -> L<W> {
    let base = atan(y / x);
    // x < 0: add pi with the sign of y.
    let pi_signed = L::splat(std::f64::consts::PI)
        .to_bits()
        .xor(y.to_bits().and(1 << 63))
        .to_f64();
    x.lt(L::splat(0.0)).select(base + pi_signed, base)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |a - b| in units of b's last place (relative; values near zero measured against
    /// f64::MIN_POSITIVE-scaled ulps).
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let ulp = (b.abs().max(f64::MIN_POSITIVE)) * f64::EPSILON;
        (a - b).abs() / ulp
    }

    fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..=n).map(move |i| lo + (hi - lo) * i as f64 / n as f64 * (1.0 + 1e-7 * (i % 7) as f64))
    }

    fn worst(f: impl Fn(L<4>) -> L<4>, g: impl Fn(f64) -> f64, xs: &[f64]) -> (f64, f64) {
        let mut w = (0.0, 0.0);
        for c in xs.chunks(4) {
            let mut v = [c[0]; 4];
            v[..c.len()].copy_from_slice(c);
            let o = f(L(v));
            for (k, &x) in c.iter().enumerate() {
                let u = ulps(o.0[k], g(x));
                if u > w.0 {
                    w = (u, x);
                }
            }
        }
        w
    }

    #[test]
    fn exp_is_within_2_ulp_of_libm() {
        let xs: Vec<f64> = grid(-700.0, 700.0, 200_000)
            .chain(grid(-2.0, 2.0, 100_000))
            .collect();
        let (u, at) = worst(exp, f64::exp, &xs);
        assert!(u <= 2.0, "exp: {u} ulp at {at}");
        assert!(exp(L([f64::NAN; 4])).0[0].is_nan());
        assert_eq!(exp(L([0.0; 4])).0[0], 1.0);
    }

    #[test]
    fn sin_and_cos_are_within_2_ulp_of_libm() {
        // Measured against the absolute scale near the zeros of sin and cos (relative error
        // is meaningless where the true value is 1e-17).
        let xs: Vec<f64> = grid(-20.0, 20.0, 400_000).collect();
        let mut w = 0.0f64;
        for c in xs.chunks(4) {
            let mut v = [c[0]; 4];
            v[..c.len()].copy_from_slice(c);
            let (s, co) = sin_cos(L(v));
            for (k, &x) in c.iter().enumerate() {
                let es = (s.0[k] - x.sin()).abs() / (x.sin().abs().max(0.125) * f64::EPSILON);
                let ec = (co.0[k] - x.cos()).abs() / (x.cos().abs().max(0.125) * f64::EPSILON);
                w = w.max(es).max(ec);
            }
        }
        assert!(w <= 2.0, "sin/cos: {w} ulp");
        // Small arguments (gimbal angles) are relative-accurate.
        let small: Vec<f64> = grid(-0.2, 0.2, 100_000).filter(|x| *x != 0.0).collect();
        let (u, at) = worst(|x| sin_cos(x).0, f64::sin, &small);
        assert!(u <= 2.0, "sin: {u} ulp at {at}");
    }

    #[test]
    fn atan_and_atan2_are_within_3_ulp_of_libm() {
        let xs: Vec<f64> = grid(-50.0, 50.0, 400_000)
            .chain(grid(-1e6, 1e6, 10_000))
            .filter(|x| *x != 0.0)
            .collect();
        let (u, at) = worst(atan, f64::atan, &xs);
        assert!(u <= 3.0, "atan: {u} ulp at {at}");
        for (y, x) in [
            (1.0, 2.0),
            (-1.0, 2.0),
            (1.0, -2.0),
            (-1.0, -2.0),
            (3.0, 0.0),
            (-3.0, 0.0),
        ] {
            let a = atan2(L([y; 4]), L([x; 4])).0[0];
            assert!(ulps(a, f64::atan2(y, x)) <= 3.0, "atan2({y}, {x}) = {a}");
        }
        assert!(atan(L([f64::NAN; 4])).0[0].is_nan());
        assert_eq!(
            atan(L([f64::INFINITY; 4])).0[0],
            std::f64::consts::FRAC_PI_2
        );
    }
}
