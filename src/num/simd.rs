//! `L<W>`: W f64 lanes, one run per lane, the lane engine's number (crate::num::Real and
//! Lanes). At W = 8 every operation is one AVX-512 instruction and at W = 4 one AVX2 (and FMA)
//! instruction (core::arch intrinsics, inlined into the engine's `#[target_feature]` entry
//! points, so the compiler cannot choose another packing); other widths loop over the lanes.
//! No fused multiply-add (but in the kernels' polynomials) and no reassociation: lane i of any
//! result is the same IEEE operation sequence as the scalar expression, so results do not
//! depend on W (nor on the lane a run flies in).
//!
//! The W = 8 and W = 4 paths are taken only when W is 8 or 4 (W is a constant: the tests are
//! resolved at compile time) and are executed only on CPUs that have the instructions (the
//! engine's dispatch, sim::lanes::LaneWidth::detect).

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// W f64 lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct L<const W: usize>(pub [f64; W]);

/// W lane masks: all ones (true) or all zeros (false) per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct M<const W: usize>(pub [u64; W]);

/// W u64 lanes (bit patterns).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct U<const W: usize>(pub [u64; W]);

macro_rules! lanewise {
    ($w:ident, |$i:ident| $e:expr) => {{
        let mut o = [Default::default(); $w];
        for $i in 0..$w {
            o[$i] = $e;
        }
        o
    }};
}

/// Reinterpret a W-lane array as a register (only where its size is the register's: the
/// callers test W first).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn reg<T: Copy, R: Copy>(a: &T) -> R {
    debug_assert_eq!(std::mem::size_of::<T>(), std::mem::size_of::<R>());
    std::ptr::read_unaligned(a as *const T as *const R)
}

#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn unreg<R: Copy, T: Copy>(r: R) -> T {
    debug_assert_eq!(std::mem::size_of::<T>(), std::mem::size_of::<R>());
    std::ptr::read_unaligned(&r as *const R as *const T)
}

/// One expression per width: `$x8` on __m512d/__m512i values, `$x4` on __m256d/__m256i, else
/// `$any` lane by lane.
macro_rules! by_width {
    ($w:ident, $x8:expr, $x4:expr, $any:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if $w == 8 {
                // SAFETY: W == 8 (sizes match); run only on AVX-512 CPUs (module docs).
                #[allow(unused_unsafe)]
                return unsafe { $x8 };
            }
            if $w == 4 {
                // SAFETY: W == 4; run only on AVX2 CPUs.
                #[allow(unused_unsafe)]
                return unsafe { $x4 };
            }
        }
        $any
    }};
}

macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt, $i8:ident, $i4:ident) => {
        impl<const W: usize> $tr for L<W> {
            type Output = L<W>;
            #[inline(always)]
            fn $f(self, o: L<W>) -> L<W> {
                by_width!(
                    W,
                    unreg($i8(reg::<_, __m512d>(&self), reg::<_, __m512d>(&o))),
                    unreg($i4(reg::<_, __m256d>(&self), reg::<_, __m256d>(&o))),
                    L(lanewise!(W, |i| self.0[i] $op o.0[i]))
                )
            }
        }
        impl<const W: usize> $tr<f64> for L<W> {
            type Output = L<W>;
            #[inline(always)]
            fn $f(self, o: f64) -> L<W> {
                self.$f(L::splat(o))
            }
        }
        impl<const W: usize> $tr<L<W>> for f64 {
            type Output = L<W>;
            #[inline(always)]
            fn $f(self, o: L<W>) -> L<W> {
                L::splat(self).$f(o)
            }
        }
    };
}
binop!(Add, add, +, _mm512_add_pd, _mm256_add_pd);
binop!(Sub, sub, -, _mm512_sub_pd, _mm256_sub_pd);
binop!(Mul, mul, *, _mm512_mul_pd, _mm256_mul_pd);
binop!(Div, div, /, _mm512_div_pd, _mm256_div_pd);

const SIGN: u64 = 1 << 63;

impl<const W: usize> Neg for L<W> {
    type Output = L<W>;
    #[inline(always)]
    fn neg(self) -> L<W> {
        self.to_bits().xor(U([SIGN; W])).to_f64()
    }
}

/// A comparison as a mask, per width.
macro_rules! cmp {
    ($name:ident, $op:tt, $imm:ident) => {
        #[inline(always)]
        pub fn $name(self, o: Self) -> M<W> {
            by_width!(
                W,
                unreg(_mm512_movm_epi64(_mm512_cmp_pd_mask::<$imm>(
                    reg::<_, __m512d>(&self),
                    reg::<_, __m512d>(&o)
                ))),
                unreg(_mm256_cmp_pd::<$imm>(reg::<_, __m256d>(&self), reg::<_, __m256d>(&o))),
                M(lanewise!(W, |i| if self.0[i] $op o.0[i] { u64::MAX } else { 0 }))
            )
        }
    };
}

impl<const W: usize> L<W> {
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        by_width!(
            W,
            unreg(_mm512_set1_pd(v)),
            unreg(_mm256_set1_pd(v)),
            L([v; W])
        )
    }
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.to_bits().and(!SIGN).to_f64()
    }
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        by_width!(
            W,
            unreg(_mm512_sqrt_pd(reg::<_, __m512d>(&self))),
            unreg(_mm256_sqrt_pd(reg::<_, __m256d>(&self))),
            L(lanewise!(W, |i| self.0[i].sqrt()))
        )
    }
    /// Round toward minus infinity (f64::floor).
    #[inline(always)]
    pub fn floor(self) -> Self {
        by_width!(
            W,
            unreg(_mm512_roundscale_pd::<
                { _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC },
            >(reg::<_, __m512d>(&self))),
            unreg(_mm256_round_pd::<
                { _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC },
            >(reg::<_, __m256d>(&self))),
            L(lanewise!(W, |i| self.0[i].floor()))
        )
    }
    /// self * a + b with one rounding (f64::mul_add): the kernels' polynomials only, never the
    /// model's own arithmetic (which mirrors the scalar path operation for operation).
    #[inline(always)]
    pub fn mul_add(self, a: Self, b: Self) -> Self {
        by_width!(
            W,
            unreg(_mm512_fmadd_pd(
                reg::<_, __m512d>(&self),
                reg::<_, __m512d>(&a),
                reg::<_, __m512d>(&b)
            )),
            unreg(_mm256_fmadd_pd(
                reg::<_, __m256d>(&self),
                reg::<_, __m256d>(&a),
                reg::<_, __m256d>(&b)
            )),
            L(lanewise!(W, |i| self.0[i].mul_add(a.0[i], b.0[i])))
        )
    }
    /// 1 / x (f64::recip is exactly this division).
    #[inline(always)]
    pub fn recip(self) -> Self {
        L::splat(1.0) / self
    }
    /// Lane-wise `f64::max`: the larger, and the other operand where one is NaN.
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        let bigger = self.gt(o).select(self, o);
        // o NaN: self; self NaN (and o not): o, which `bigger` already is.
        o.is_nan().select(self, bigger)
    }
    /// Lane-wise `f64::min`: the smaller, and the other operand where one is NaN.
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        let smaller = self.lt(o).select(self, o);
        o.is_nan().select(self, smaller)
    }
    /// Lanes holding a finite value.
    #[inline(always)]
    pub fn is_finite(self) -> M<W> {
        self.abs().lt(L::splat(f64::INFINITY))
    }
    /// Lane-wise `f64::clamp` (NaN stays NaN).
    #[inline(always)]
    pub fn clamp(self, lo: f64, hi: f64) -> Self {
        let (lo, hi) = (L::splat(lo), L::splat(hi));
        let x = self.lt(lo).select(lo, self);
        x.gt(hi).select(hi, x)
    }
    cmp!(gt, >, _CMP_GT_OQ);
    cmp!(ge, >=, _CMP_GE_OQ);
    cmp!(lt, <, _CMP_LT_OQ);
    cmp!(le, <=, _CMP_LE_OQ);
    cmp!(eq, ==, _CMP_EQ_OQ);
    #[inline(always)]
    pub fn is_nan(self) -> M<W> {
        by_width!(
            W,
            unreg(_mm512_movm_epi64(_mm512_cmp_pd_mask::<_CMP_UNORD_Q>(
                reg::<_, __m512d>(&self),
                reg::<_, __m512d>(&self)
            ))),
            unreg(_mm256_cmp_pd::<_CMP_UNORD_Q>(
                reg::<_, __m256d>(&self),
                reg::<_, __m256d>(&self)
            )),
            M(lanewise!(W, |i| if self.0[i].is_nan() {
                u64::MAX
            } else {
                0
            }))
        )
    }
    #[inline(always)]
    pub fn to_bits(self) -> U<W> {
        // SAFETY: [f64; W] and [u64; W] have one size, and every bit pattern is valid in both.
        U(unsafe { std::mem::transmute_copy(&self.0) })
    }
    /// Apply a scalar function lane by lane (the Libm kernels).
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        L(lanewise!(W, |i| f(self.0[i])))
    }
}

impl<const W: usize> M<W> {
    #[inline(always)]
    pub fn splat(v: bool) -> Self {
        M(U::splat(if v { u64::MAX } else { 0 }).0)
    }
    /// Lane-wise `if self { a } else { b }`.
    #[inline(always)]
    pub fn select(self, a: L<W>, b: L<W>) -> L<W> {
        by_width!(
            W,
            unreg(_mm512_mask_blend_pd(
                _mm512_movepi64_mask(reg::<_, __m512i>(&self)),
                reg::<_, __m512d>(&b),
                reg::<_, __m512d>(&a)
            )),
            unreg(_mm256_blendv_pd(
                reg::<_, __m256d>(&b),
                reg::<_, __m256d>(&a),
                reg::<_, __m256d>(&self)
            )),
            L(lanewise!(W, |i| if self.0[i] != 0 {
                a.0[i]
            } else {
                b.0[i]
            }))
        )
    }
    #[inline(always)]
    pub fn and(self, o: Self) -> Self {
        M(U(self.0).and_u(U(o.0)).0)
    }
    #[inline(always)]
    pub fn or(self, o: Self) -> Self {
        M(U(self.0).or_u(U(o.0)).0)
    }
    #[inline(always)]
    pub fn not(self) -> Self {
        M(U(self.0).xor(U::splat(u64::MAX)).0)
    }
    /// Any lane set.
    #[inline(always)]
    pub fn any(&self) -> bool {
        self.0.iter().any(|m| *m != 0)
    }
    /// Lane `j` is set.
    #[inline(always)]
    pub fn get(&self, j: usize) -> bool {
        self.0[j] != 0
    }
    #[inline(always)]
    pub fn set(&mut self, j: usize, v: bool) {
        self.0[j] = if v { u64::MAX } else { 0 };
    }
}

impl<const W: usize> U<W> {
    #[inline(always)]
    pub fn splat(v: u64) -> Self {
        by_width!(
            W,
            unreg(_mm512_set1_epi64(v as i64)),
            unreg(_mm256_set1_epi64x(v as i64)),
            U([v; W])
        )
    }
    #[inline(always)]
    pub fn to_f64(self) -> L<W> {
        // SAFETY: as L::to_bits.
        L(unsafe { std::mem::transmute_copy(&self.0) })
    }
    #[inline(always)]
    pub fn wrapping_add(self, v: u64) -> Self {
        let o = U::<W>::splat(v);
        by_width!(
            W,
            unreg(_mm512_add_epi64(
                reg::<_, __m512i>(&self),
                reg::<_, __m512i>(&o)
            )),
            unreg(_mm256_add_epi64(
                reg::<_, __m256i>(&self),
                reg::<_, __m256i>(&o)
            )),
            U(lanewise!(W, |i| self.0[i].wrapping_add(v)))
        )
    }
    #[inline(always)]
    pub fn shl<const S: u32>(self) -> Self {
        by_width!(
            W,
            unreg(_mm512_sll_epi64(
                reg::<_, __m512i>(&self),
                _mm_cvtsi64_si128(S as i64)
            )),
            unreg(_mm256_sll_epi64(
                reg::<_, __m256i>(&self),
                _mm_cvtsi64_si128(S as i64)
            )),
            U(lanewise!(W, |i| self.0[i] << S))
        )
    }
    #[inline(always)]
    pub fn and(self, v: u64) -> Self {
        self.and_u(U::splat(v))
    }
    #[inline(always)]
    fn and_u(self, o: Self) -> Self {
        by_width!(
            W,
            unreg(_mm512_and_si512(
                reg::<_, __m512i>(&self),
                reg::<_, __m512i>(&o)
            )),
            unreg(_mm256_and_si256(
                reg::<_, __m256i>(&self),
                reg::<_, __m256i>(&o)
            )),
            U(lanewise!(W, |i| self.0[i] & o.0[i]))
        )
    }
    #[inline(always)]
    fn or_u(self, o: Self) -> Self {
        by_width!(
            W,
            unreg(_mm512_or_si512(
                reg::<_, __m512i>(&self),
                reg::<_, __m512i>(&o)
            )),
            unreg(_mm256_or_si256(
                reg::<_, __m256i>(&self),
                reg::<_, __m256i>(&o)
            )),
            U(lanewise!(W, |i| self.0[i] | o.0[i]))
        )
    }
    #[inline(always)]
    pub fn xor(self, o: Self) -> Self {
        by_width!(
            W,
            unreg(_mm512_xor_si512(
                reg::<_, __m512i>(&self),
                reg::<_, __m512i>(&o)
            )),
            unreg(_mm256_xor_si256(
                reg::<_, __m256i>(&self),
                reg::<_, __m256i>(&o)
            )),
            U(lanewise!(W, |i| self.0[i] ^ o.0[i]))
        )
    }
    /// Lanes that are not zero.
    #[inline(always)]
    pub fn ne0(self) -> M<W> {
        by_width!(
            W,
            unreg(_mm512_movm_epi64(_mm512_test_epi64_mask(
                reg::<_, __m512i>(&self),
                reg::<_, __m512i>(&self)
            ))),
            {
                let z = _mm256_cmpeq_epi64(reg::<_, __m256i>(&self), _mm256_setzero_si256());
                unreg(_mm256_xor_si256(z, _mm256_set1_epi64x(-1)))
            },
            M(lanewise!(W, |i| if self.0[i] != 0 { u64::MAX } else { 0 }))
        )
    }
}

impl<const W: usize> super::Mask for M<W> {
    #[inline(always)]
    fn splat(v: bool) -> Self {
        M::splat(v)
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        M::and(self, o)
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        M::or(self, o)
    }
    #[inline(always)]
    fn not(self) -> Self {
        M::not(self)
    }
    #[inline(always)]
    fn any(self) -> bool {
        M::any(&self)
    }
}

impl<const W: usize> super::Real for L<W> {
    type Mask = M<W>;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        L::splat(v)
    }
    #[inline(always)]
    fn select(m: M<W>, a: Self, b: Self) -> Self {
        m.select(a, b)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        L::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        L::sqrt(self)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        L::recip(self)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        L::floor(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M<W> {
        L::gt(self, o)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> M<W> {
        L::ge(self, o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M<W> {
        L::lt(self, o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> M<W> {
        L::le(self, o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M<W> {
        L::eq(self, o)
    }
    #[inline(always)]
    fn is_nan(self) -> M<W> {
        L::is_nan(self)
    }
    #[inline(always)]
    fn is_finite(self) -> M<W> {
        L::is_finite(self)
    }
    #[inline(always)]
    fn gather<const N: usize>(self, f: impl Fn(f64) -> [f64; N]) -> [Self; N] {
        let per_lane: [[f64; N]; W] = std::array::from_fn(|j| f(self.0[j]));
        std::array::from_fn(|k| L(std::array::from_fn(|j| per_lane[j][k])))
    }
    type Value = Self;
    #[inline(always)]
    fn value(self) -> Self {
        self
    }
    #[inline(always)]
    fn mul_value(self, v: Self) -> Self {
        self * v
    }
    #[inline(always)]
    fn add_value(self, v: Self) -> Self {
        self + v
    }
    #[inline(always)]
    fn gather_values<const M: usize, const N: usize>(
        xs: [Self; M],
        f: impl Fn([f64; M]) -> [f64; N],
    ) -> [Self; N] {
        let per_lane: [[f64; N]; W] = std::array::from_fn(|j| f(xs.map(|x| x.0[j])));
        std::array::from_fn(|k| L(std::array::from_fn(|j| per_lane[j][k])))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        L::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        L::min(self, o)
    }
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> Self {
        L::clamp(self, lo, hi)
    }
}

impl<const W: usize> super::Lanes for L<W> {
    const N: usize = W;
    #[inline(always)]
    fn lane(self, j: usize) -> f64 {
        self.0[j]
    }
    #[inline(always)]
    fn set_lane(&mut self, j: usize, v: f64) {
        self.0[j] = v;
    }
    #[inline(always)]
    fn mask_lane(m: M<W>, j: usize) -> bool {
        m.get(j)
    }
    #[inline(always)]
    fn set_mask_lane(m: &mut M<W>, j: usize, v: bool) {
        m.set(j, v)
    }
    type Array<T: Copy> = [T; W];
    #[inline(always)]
    fn array<T: Copy>(v: T) -> [T; W] {
        [v; W]
    }
    #[inline(always)]
    fn array_ref<T: Copy>(a: &[T; W]) -> &[T] {
        a
    }
    #[inline(always)]
    fn array_mut<T: Copy>(a: &mut [T; W]) -> &mut [T] {
        a
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        L(lanewise!(W, |i| f(i)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation at W = 8 and 4 (where this CPU has them) against the lane-by-lane
    /// loop at W = 1, NaN and signed zero included.
    #[test]
    fn the_register_paths_equal_the_lane_loops() {
        let vals = [1.5, -2.25, 0.0, -0.0, f64::NAN, 1e300, -7.0, 3.0];
        let wide = |k: usize| {
            let mut v = vals;
            v.rotate_left(k % 8);
            v
        };
        fn check<const W: usize>(a: [f64; 8], b: [f64; 8]) {
            let la = L::<W>(a[..W].try_into().unwrap());
            let lb = L::<W>(b[..W].try_into().unwrap());
            let same = |x: L<W>, f: &dyn Fn(L<1>, L<1>) -> L<1>| {
                for j in 0..W {
                    let one = f(L([la.0[j]]), L([lb.0[j]])).0[0];
                    assert_eq!(x.0[j].to_bits(), one.to_bits(), "lane {j} of W={W}");
                }
            };
            same(la + lb, &|x, y| x + y);
            same(la - lb, &|x, y| x - y);
            same(la * lb, &|x, y| x * y);
            same(la / lb, &|x, y| x / y);
            same(-la, &|x, _| -x);
            same(la.abs(), &|x, _| x.abs());
            same(la.sqrt(), &|x, _| x.sqrt());
            same(la.mul_add(lb, la), &|x, y| x.mul_add(y, x));
            same(la.floor(), &|x, _| x.floor());
            same(la.max(lb), &|x, y| x.max(y));
            same(la.min(lb), &|x, y| x.min(y));
            same(la.le(lb).select(la, lb), &|x, y| x.le(y).select(x, y));
            same(la.is_finite().select(la, lb), &|x, y| {
                x.is_finite().select(x, y)
            });
            same(la.clamp(-2.0, 2.0), &|x, _| x.clamp(-2.0, 2.0));
            same(la.gt(lb).select(la, lb), &|x, y| x.gt(y).select(x, y));
            same(la.ge(lb).select(la, lb), &|x, y| x.ge(y).select(x, y));
            same(la.lt(lb).select(la, lb), &|x, y| x.lt(y).select(x, y));
            same(la.eq(lb).select(la, lb), &|x, y| x.eq(y).select(x, y));
            same(la.is_nan().select(la, lb), &|x, y| x.is_nan().select(x, y));
            same(la.to_bits().and(3).ne0().select(la, lb), &|x, y| {
                x.to_bits().and(3).ne0().select(x, y)
            });
            same(
                la.to_bits().wrapping_add(1023).shl::<52>().to_f64(),
                &|x, _| x.to_bits().wrapping_add(1023).shl::<52>().to_f64(),
            );
            for j in 0..W {
                assert_eq!(la.max(lb).0[j].to_bits(), la.0[j].max(lb.0[j]).to_bits());
                assert_eq!(la.min(lb).0[j].to_bits(), la.0[j].min(lb.0[j]).to_bits());
                assert_eq!(la.is_finite().get(j), la.0[j].is_finite());
                assert_eq!(
                    la.clamp(-2.0, 2.0).0[j].to_bits(),
                    la.0[j].clamp(-2.0, 2.0).to_bits()
                );
            }
        }
        for k in 0..8 {
            check::<1>(wide(k), wide(k + 3));
            check::<2>(wide(k), wide(k + 3));
            #[cfg(target_arch = "x86_64")]
            {
                if std::is_x86_feature_detected!("avx2") {
                    check::<4>(wide(k), wide(k + 3));
                }
                if std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("avx512dq")
                    && std::is_x86_feature_detected!("avx512vl")
                {
                    check::<8>(wide(k), wide(k + 3));
                }
            }
        }
    }
}
