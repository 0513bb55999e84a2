//! The number type the one kernel (`model::dynamics::eval`,
//! `reference::rk4::integrate`) is generic over: a *lane*, i.e. one or more
//! simulations side by side.
//!
//! * `f64`: the reference (one simulation, libm's transcendentals);
//! * `f32`: the scalar twin of the WGSL kernel (libm's transcendentals);
//! * [`Pack<N, F>`]: N simulations per value in f32, every operation
//!   element-wise and branch-free, with polynomial sin/cos/exp and a cheap
//!   ln(1 + n/d) ([`math`]). Compiled inside `#[target_feature]` functions
//!   (`reference::simd`) it becomes SSE, AVX2 or AVX-512 code. `F` says
//!   whether [`Lane::mul_add`] fuses: `Pack<N, false>` never fuses a
//!   multiply and an add (the scalar and SSE levels), `Pack<N, true>`
//!   rounds once per multiply-add (the FMA levels, AVX2 and AVX-512). Packs
//!   of one `F` give the same bits at every width; the two families differ
//!   by f32 round-off.
//!
//! Per-simulation branches are [`Lane::select`]s on a [`Lane::Mask`]
//! (`bool` for the scalars), as the WGSL writes them; a term that only some
//! simulations need is computed when [`LaneMask::any`] lane needs it.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

pub mod math;
mod pack;

pub use pack::{Pack, PackMask};

/// A per-lane truth value.
pub trait LaneMask:
    Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self>
{
    fn splat(b: bool) -> Self;
    /// Some lane is true.
    fn any(self) -> bool;
    /// Every lane is true.
    fn all(self) -> bool;
    /// Lane `i`.
    fn lane(self, i: usize) -> bool;
}

impl LaneMask for bool {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        b
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn all(self) -> bool {
        self
    }
    #[inline(always)]
    fn lane(self, _: usize) -> bool {
        self
    }
}

/// The operations the kernel uses, each with the meaning of its WGSL built-in.
pub trait Lane:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + Send
    + Sync
    + 'static
{
    type Mask: LaneMask;
    /// One lane of this type with the same element arithmetic (`Pack<1, F>`
    /// for `Pack<N, F>`, the scalar itself for f64/f32): what computes a
    /// single lane's values bit for bit as the full type would.
    type One: Lane;
    /// Replace lane `i` by `v`.
    fn set_lane(&mut self, i: usize, v: Self::One);
    /// Simulations per value.
    const LANES: usize;
    /// Machine epsilon of the element type (f64 or f32): sets the noise
    /// floor of the settling test and of the error bars.
    const EPS: f64;
    /// An f64 constant rounded to the element type (WGSL: an f32 literal).
    fn c(x: f64) -> Self;
    /// Lane i = `f(i)` rounded to the element type (gathering per-simulation values).
    fn from_fn(f: impl Fn(usize) -> f64) -> Self;
    /// Lane `i` as f64.
    fn lane(self, i: usize) -> f64;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    /// (sin x, cos x).
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    fn exp(self) -> Self;
    /// eˣ for a caller that keeps −87 ≤ x ≤ 88 itself (the stop hinge's
    /// floored argument): [`Lane::exp`]'s value, in the packs without the
    /// range clamps ([`math::exp_in_range`]).
    #[inline(always)]
    fn exp_in_range(self) -> Self {
        self.exp()
    }
    /// self·b + c. Unfused (two roundings, exactly `self * b + c`) for the
    /// scalars and unfused packs; one rounding for `Pack<N, true>` (the FMA
    /// levels), the only place the kernel's arithmetic differs between them.
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        self * b + c
    }
    fn abs(self) -> Self;
    fn max(self, o: Self) -> Self;
    fn min(self, o: Self) -> Self;
    /// ln(1 + self/den) for 0 ≤ self ≤ den (WGSL `log(1.0 + self / den)`):
    /// libm's `ln_1p` for the scalars, one division and a polynomial in
    /// the packs ([`math::ln_1p_ratio`]). The stop hinge's one logarithm.
    fn ln_1p_ratio(self, den: Self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn eq(self, o: Self) -> Self::Mask;
    /// Neither NaN nor ±∞ (the kernel tests the exponent bits).
    fn is_finite(self) -> Self::Mask;
    /// WGSL `select(b, a, m)`: `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

macro_rules! scalar_lane {
    ($t:ty) => {
        impl Lane for $t {
            type Mask = bool;
            type One = $t;
            #[inline(always)]
            fn set_lane(&mut self, _: usize, v: $t) {
                *self = v;
            }
            const LANES: usize = 1;
            const EPS: f64 = <$t>::EPSILON as f64;
            #[inline(always)]
            fn c(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn from_fn(f: impl Fn(usize) -> f64) -> Self {
                f(0) as $t
            }
            #[inline(always)]
            fn lane(self, _: usize) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn sin(self) -> Self {
                <$t>::sin(self)
            }
            #[inline(always)]
            fn cos(self) -> Self {
                <$t>::cos(self)
            }
            #[inline(always)]
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                <$t>::max(self, o)
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                <$t>::min(self, o)
            }
            #[inline(always)]
            fn ln_1p_ratio(self, den: Self) -> Self {
                (self / den).ln_1p()
            }
            #[inline(always)]
            fn lt(self, o: Self) -> bool {
                self < o
            }
            #[inline(always)]
            fn le(self, o: Self) -> bool {
                self <= o
            }
            #[inline(always)]
            fn eq(self, o: Self) -> bool {
                self == o
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline(always)]
            fn select(m: bool, a: Self, b: Self) -> Self {
                if m {
                    a
                } else {
                    b
                }
            }
        }
    };
}

scalar_lane!(f32);
scalar_lane!(f64);
