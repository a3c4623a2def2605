//! The numbers the model is written over, once: `Real` for the physics (f64 for one run, the
//! dual numbers of num-dual for the optimal-control solver's derivatives, `simd::L<W>` for W
//! runs in lockstep), `Lanes` for the closed loop's bookkeeping (f64 as one lane, `L<W>` as
//! W), and `kernels::Kernels` for the transcendental functions, passed as a type parameter so
//! that the same code runs with the platform's libm (`Libm`) or the lane engine's branch-free
//! polynomials (`Poly`). The pattern is simba's `SimdRealField` under nalgebra: comparisons
//! give masks, and branches become `select` (a plain `if` for one run).
//!
//! Every operation keeps IEEE semantics lane by lane, with no fused multiply-add and no
//! reassociation, so lane j of a W-wide evaluation is the one-run evaluation bit for bit
//! (with the same kernels), whatever W, the lane or its neighbours.

pub mod kernels;
pub(crate) mod simd;

pub use kernels::{Kernels, Libm, Poly};

use num_dual::DualNum;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A lane mask: one bool per lane (a plain bool for one run).
pub trait Mask: Copy {
    fn splat(v: bool) -> Self;
    fn and(self, o: Self) -> Self;
    fn or(self, o: Self) -> Self;
    fn not(self) -> Self;
    /// Any lane set.
    fn any(self) -> bool;
    /// Lane-wise `if self { a } else { b }`.
    #[inline(always)]
    fn select<R: Real<Mask = Self>>(self, a: R, b: R) -> R {
        R::select(self, a, b)
    }
}

impl Mask for bool {
    #[inline(always)]
    fn splat(v: bool) -> Self {
        v
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        self && o
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        self || o
    }
    #[inline(always)]
    fn not(self) -> Self {
        !self
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
}

/// A real number of the model: arithmetic with itself and with f64 constants, comparisons as
/// masks, and the few functions that need no kernel. `min`, `max` and `clamp` have `f64`'s
/// semantics (the other operand where one is NaN; clamp keeps NaN).
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    type Mask: Mask;
    /// The constant `v` (in every lane; no derivative).
    fn splat(v: f64) -> Self;
    /// Lane-wise `if m { a } else { b }`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    /// 1 / self.
    fn recip(self) -> Self;
    fn floor(self) -> Self;
    fn gt(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn eq(self, o: Self) -> Self::Mask;
    fn is_nan(self) -> Self::Mask;
    fn is_finite(self) -> Self::Mask;
    /// Table data chosen by value: `f` of each run's (lane's) own value, as numbers of the
    /// model (constants: no derivative flows through the choice, only through what is
    /// computed from them). A table lookup written once for one run, its duals and lanes.
    fn gather<const N: usize>(self, f: impl Fn(f64) -> [f64; N]) -> [Self; N];
    /// The number's value without its derivatives: f64 for one run and its duals, the lanes
    /// themselves for `L<W>`. Table data are of this type (`gather_values`), and enter the
    /// arithmetic as constants (`mul_value`, `add_value`: no dual product for a constant).
    type Value: Real;
    fn value(self) -> Self::Value;
    fn mul_value(self, v: Self::Value) -> Self;
    fn add_value(self, v: Self::Value) -> Self;
    /// `gather` chosen by several values at once (a table over two axes, or one of several
    /// tables), as values: `f` of each run's (lane's) own values.
    fn gather_values<const M: usize, const N: usize>(
        xs: [Self; M],
        f: impl Fn([f64; M]) -> [f64; N],
    ) -> [Self::Value; N];
    /// `f64::max`: the larger, and the other operand where one is NaN.
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        let bigger = Self::select(self.gt(o), self, o);
        Self::select(o.is_nan(), self, bigger)
    }
    /// `f64::min`: the smaller, and the other operand where one is NaN.
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        let smaller = Self::select(self.lt(o), self, o);
        Self::select(o.is_nan(), self, smaller)
    }
    /// `f64::clamp` (NaN stays NaN).
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> Self {
        self.clamp_to(Self::splat(lo), Self::splat(hi))
    }
    /// The polynomial sum c_i self^i, by Horner's rule in self. `centre` is the middle of the
    /// range it is evaluated over: a number type of less precision may expand it there
    /// instead (the shaders, whose f32 form would lose digits to cancellation: gpu::codegen).
    #[inline(always)]
    fn polynomial<const N: usize>(self, c: &[f64; N], centre: f64) -> Self {
        let _ = centre;
        let mut p = Self::splat(c[N - 1]);
        for i in (0..N - 1).rev() {
            p = p * self + c[i];
        }
        p
    }
    /// `f64::clamp` between numbers of the model (NaN stays NaN).
    #[inline(always)]
    fn clamp_to(self, lo: Self, hi: Self) -> Self {
        let x = Self::select(self.lt(lo), lo, self);
        Self::select(x.gt(hi), hi, x)
    }
}

/// A number that a vehicle's parameters of type `P` act on: `P = Self` for f64 and the lanes
/// (each lane its own run's parameters), `P = f64` for the dual numbers (a parameter is a
/// constant of the derivative: multiplied in as a scalar, without dual arithmetic).
pub trait ParamOps<P>:
    Real + Add<P, Output = Self> + Sub<P, Output = Self> + Mul<P, Output = Self> + Div<P, Output = Self>
{
}

impl<R, P> ParamOps<P> for R where
    R: Real + Add<P, Output = R> + Sub<P, Output = R> + Mul<P, Output = R> + Div<P, Output = R>
{
}

/// One run's numbers: f64, and every dual number of num-dual (comparisons read the real part;
/// the functions carry their derivatives).
impl<D: DualNum<f64> + Copy> Real for D {
    type Mask = bool;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        D::from(v)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        num_traits::Signed::abs(&self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        DualNum::sqrt(&self)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        DualNum::recip(&self)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        D::from(self.re().floor())
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self.re() > o.re()
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self.re() >= o.re()
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self.re() < o.re()
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self.re() <= o.re()
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self.re() == o.re()
    }
    #[inline(always)]
    fn is_nan(self) -> bool {
        self.re().is_nan()
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        self.re().is_finite()
    }
    #[inline(always)]
    fn gather<const N: usize>(self, f: impl Fn(f64) -> [f64; N]) -> [Self; N] {
        f(self.re()).map(D::from)
    }
    type Value = f64;
    #[inline(always)]
    fn value(self) -> f64 {
        self.re()
    }
    #[inline(always)]
    fn mul_value(self, v: f64) -> Self {
        self * v
    }
    #[inline(always)]
    fn add_value(self, v: f64) -> Self {
        self + v
    }
    #[inline(always)]
    fn gather_values<const M: usize, const N: usize>(
        xs: [Self; M],
        f: impl Fn([f64; M]) -> [f64; N],
    ) -> [f64; N] {
        f(xs.map(|x| x.re()))
    }
}

/// Numbers with lanes the closed loop can address one by one: f64 (one lane) and `L<W>`.
/// What a run does alone (its events, its end) reads and writes its own lane.
pub trait Lanes: Real {
    /// The number of lanes.
    const N: usize;
    /// Lane `j`.
    fn lane(self, j: usize) -> f64;
    fn set_lane(&mut self, j: usize, v: f64);
    /// Lane `j` of a mask.
    fn mask_lane(m: Self::Mask, j: usize) -> bool;
    fn set_mask_lane(m: &mut Self::Mask, j: usize, v: bool);
    /// One T per lane.
    type Array<T: Copy>: Copy;
    fn array<T: Copy>(v: T) -> Self::Array<T>;
    fn array_ref<T: Copy>(a: &Self::Array<T>) -> &[T];
    fn array_mut<T: Copy>(a: &mut Self::Array<T>) -> &mut [T];
    /// Lane `j` is `f(j)`.
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let mut o = Self::splat(0.0);
        for j in 0..Self::N {
            o.set_lane(j, f(j));
        }
        o
    }
}

impl Lanes for f64 {
    const N: usize = 1;
    #[inline(always)]
    fn lane(self, _j: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn set_lane(&mut self, _j: usize, v: f64) {
        *self = v;
    }
    #[inline(always)]
    fn mask_lane(m: bool, _j: usize) -> bool {
        m
    }
    #[inline(always)]
    fn set_mask_lane(m: &mut bool, _j: usize, v: bool) {
        *m = v;
    }
    type Array<T: Copy> = [T; 1];
    #[inline(always)]
    fn array<T: Copy>(v: T) -> [T; 1] {
        [v]
    }
    #[inline(always)]
    fn array_ref<T: Copy>(a: &[T; 1]) -> &[T] {
        a
    }
    #[inline(always)]
    fn array_mut<T: Copy>(a: &mut [T; 1]) -> &mut [T] {
        a
    }
}

/// A field of a `lane_struct!`: a number or an array of numbers, with its one-run (f64) form.
pub trait LaneField: Copy {
    type One: Copy;
    fn splat_of(v: &Self::One) -> Self;
    fn lane_of(&self, j: usize) -> Self::One;
    fn set_lane_of(&mut self, j: usize, v: &Self::One);
}

impl<R: Lanes> LaneField for R {
    type One = f64;
    #[inline(always)]
    fn splat_of(v: &f64) -> Self {
        R::splat(*v)
    }
    #[inline(always)]
    fn lane_of(&self, j: usize) -> f64 {
        self.lane(j)
    }
    #[inline(always)]
    fn set_lane_of(&mut self, j: usize, v: &f64) {
        self.set_lane(j, *v)
    }
}

impl<R: Lanes, const N: usize> LaneField for [R; N] {
    type One = [f64; N];
    #[inline(always)]
    fn splat_of(v: &[f64; N]) -> Self {
        v.map(R::splat)
    }
    #[inline(always)]
    fn lane_of(&self, j: usize) -> [f64; N] {
        self.map(|x| x.lane(j))
    }
    #[inline(always)]
    fn set_lane_of(&mut self, j: usize, v: &[f64; N]) {
        for (x, v) in self.iter_mut().zip(v) {
            x.set_lane(j, *v);
        }
    }
}

/// A one-run field (f64 or [f64; N]) mapped to another number type, for `lane_struct!`'s `map`.
pub trait MapField<S> {
    type Out;
    fn map_field(&self, f: &impl Fn(f64) -> S) -> Self::Out;
}

impl<S> MapField<S> for f64 {
    type Out = S;
    #[inline(always)]
    fn map_field(&self, f: &impl Fn(f64) -> S) -> S {
        f(*self)
    }
}

impl<S, const N: usize> MapField<S> for [f64; N] {
    type Out = [S; N];
    #[inline(always)]
    fn map_field(&self, f: &impl Fn(f64) -> S) -> [S; N] {
        self.map(f)
    }
}

/// A struct of numbers over R (fields `R` or `[R; N]`) with its lane conversions written once:
/// `splat` (every lane the one-run value), `lane(j)` (lane j as the one-run struct, R = f64),
/// `set_lane(j, v)`, and `map` of the one-run struct into any number type (a dual's constant).
macro_rules! lane_struct {
    (
        $(#[$m:meta])*
        $vis:vis struct $name:ident<R> {
            $( $(#[$fm:meta])* $fvis:vis $f:ident : $t:ty ),* $(,)?
        }
    ) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        $vis struct $name<R> {
            $( $(#[$fm])* $fvis $f: $t ),*
        }
        #[allow(dead_code)]
        impl<R: $crate::num::Lanes> $name<R> {
            /// Every lane the one-run value `v`.
            #[inline(always)]
            pub fn splat(v: &$name<f64>) -> Self {
                $name { $( $f: $crate::num::LaneField::splat_of(&v.$f) ),* }
            }
            /// Lane `j` as one run.
            #[inline(always)]
            pub fn lane(&self, j: usize) -> $name<f64> {
                $name { $( $f: $crate::num::LaneField::lane_of(&self.$f, j) ),* }
            }
            /// Lane `j` takes the one-run value `v`.
            #[inline(always)]
            pub fn set_lane(&mut self, j: usize, v: &$name<f64>) {
                $( $crate::num::LaneField::set_lane_of(&mut self.$f, j, &v.$f); )*
            }
        }
        #[allow(dead_code)]
        impl $name<f64> {
            /// Every number through `f`.
            #[inline(always)]
            pub fn map<S>(&self, f: impl Fn(f64) -> S) -> $name<S> {
                $name { $( $f: $crate::num::MapField::map_field(&self.$f, &f) ),* }
            }
        }
        // A lane struct is a field of another.
        impl<R: $crate::num::Lanes> $crate::num::LaneField for $name<R> {
            type One = $name<f64>;
            #[inline(always)]
            fn splat_of(v: &$name<f64>) -> Self {
                $name::splat(v)
            }
            #[inline(always)]
            fn lane_of(&self, j: usize) -> $name<f64> {
                self.lane(j)
            }
            #[inline(always)]
            fn set_lane_of(&mut self, j: usize, v: &$name<f64>) {
                self.set_lane(j, v)
            }
        }
        impl<S> $crate::num::MapField<S> for $name<f64> {
            type Out = $name<S>;
            #[inline(always)]
            fn map_field(&self, f: &impl Fn(f64) -> S) -> $name<S> {
                self.map(f)
            }
        }
    };
}
pub(crate) use lane_struct;

/// A field every lane shares, behind a `&'static` reference (the planet, the atmosphere): the
/// lane conversions pass it through; setting a lane keeps it, since lanes fly one vehicle.
macro_rules! shared_lane_field {
    ($t:ty) => {
        impl $crate::num::LaneField for &'static $t {
            type One = &'static $t;
            #[inline(always)]
            fn splat_of(v: &Self::One) -> Self {
                v
            }
            #[inline(always)]
            fn lane_of(&self, _j: usize) -> Self::One {
                self
            }
            #[inline(always)]
            fn set_lane_of(&mut self, _j: usize, v: &Self::One) {
                debug_assert!(std::ptr::eq(*self, *v) || **self == **v);
                *self = v;
            }
        }
        impl<S> $crate::num::MapField<S> for &'static $t {
            type Out = &'static $t;
            #[inline(always)]
            fn map_field(&self, _f: &impl Fn(f64) -> S) -> Self::Out {
                self
            }
        }
    };
}
pub(crate) use shared_lane_field;

#[cfg(test)]
mod tests {
    use super::simd::L;
    use super::*;

    /// min, max and clamp of the trait against f64's own, NaN included, for one run (f64)
    /// and for lanes, which agree bit for bit everywhere. (f64::max and min leave the sign of
    /// two equal zeros to the compiler; the trait's give the second operand.)
    #[test]
    fn min_max_clamp_have_f64_semantics() {
        let vals = [1.5, -2.25, 0.0, -0.0, f64::NAN, 1e300, -7.0, 3.0];
        for &a in &vals {
            for &b in &vals {
                let zeros = a == 0.0 && b == 0.0;
                let (mx, mn) = (Real::max(a, b), Real::min(a, b));
                if !zeros {
                    assert_eq!(mx.to_bits(), f64::max(a, b).to_bits(), "max({a}, {b})");
                    assert_eq!(mn.to_bits(), f64::min(a, b).to_bits(), "min({a}, {b})");
                } else {
                    assert_eq!((mx.to_bits(), mn.to_bits()), (b.to_bits(), b.to_bits()));
                }
                let (lx, ln) = (
                    Real::max(L([a; 4]), L([b; 4])),
                    Real::min(L([a; 4]), L([b; 4])),
                );
                assert_eq!(
                    (lx.0[3].to_bits(), ln.0[1].to_bits()),
                    (mx.to_bits(), mn.to_bits())
                );
            }
            assert_eq!(
                Real::clamp(a, -2.0, 2.0).to_bits(),
                f64::clamp(a, -2.0, 2.0).to_bits()
            );
        }
    }

    #[test]
    fn dual_comparisons_read_the_real_part() {
        let x = num_dual::Dual64::new(2.0, -5.0);
        let y = num_dual::Dual64::new(3.0, 7.0);
        assert!(x.lt(y) && !x.gt(y));
        let m = Real::max(x, y);
        assert_eq!((m.re, m.eps), (3.0, 7.0));
        let c = Real::clamp(y, 0.0, 2.5);
        assert_eq!((c.re, c.eps), (2.5, 0.0));
    }
}
