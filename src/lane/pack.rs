//! [`Pack<N>`]: N f32 lanes as a plain array, every operation a loop over
//! the lanes. Inlined into a `#[target_feature]` function the loops become
//! vector instructions of that function's width (`reference::simd`), so one
//! type serves SSE (N = 4), AVX2 (8) and AVX-512 (16) from a portable
//! build; `wide`'s types choose their instructions at compile time and
//! cannot.
//!
//! Masks are all-ones / all-zeros words, so a select is a bitwise blend.
//!
//! `F` (fused multiply-add) is for levels with FMA hardware: the
//! polynomials of [`math`] then round once per multiply-add. Packs of one
//! `F` give the same bits at every width.

// Index loops over the lanes are the form the vectoriser turns into one
// instruction per operation; keep them.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use super::{math, Lane, LaneMask};

/// N simulations' f32 values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Pack<const N: usize, const F: bool = false>(pub [f32; N]);

/// N lanes' truth values: `u32::MAX` true, 0 false.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct PackMask<const N: usize>(pub [u32; N]);

#[inline(always)]
fn map<const N: usize>(a: [f32; N], f: impl Fn(f32) -> f32) -> [f32; N] {
    let mut o = [0f32; N];
    for i in 0..N {
        o[i] = f(a[i]);
    }
    o
}

#[inline(always)]
fn zip<const N: usize>(a: [f32; N], b: [f32; N], f: impl Fn(f32, f32) -> f32) -> [f32; N] {
    let mut o = [0f32; N];
    for i in 0..N {
        o[i] = f(a[i], b[i]);
    }
    o
}

#[inline(always)]
fn cmp<const N: usize>(a: [f32; N], b: [f32; N], f: impl Fn(f32, f32) -> bool) -> PackMask<N> {
    let mut o = [0u32; N];
    for i in 0..N {
        o[i] = if f(a[i], b[i]) { u32::MAX } else { 0 };
    }
    PackMask(o)
}

macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize, const F: bool> $tr for Pack<N, F> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Pack(zip(self.0, o.0, |a, b| a $op b))
            }
        }
    };
}
binop!(Add, add, +);
binop!(Sub, sub, -);
binop!(Mul, mul, *);
binop!(Div, div, /);

impl<const N: usize, const F: bool> Neg for Pack<N, F> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Pack(map(self.0, |a| -a))
    }
}

impl<const N: usize, const F: bool> AddAssign for Pack<N, F> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

macro_rules! maskop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for PackMask<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = [0u32; N];
                for i in 0..N {
                    r[i] = self.0[i] $op o.0[i];
                }
                PackMask(r)
            }
        }
    };
}
maskop!(BitAnd, bitand, &);
maskop!(BitOr, bitor, |);

impl<const N: usize> Not for PackMask<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        let mut r = [0u32; N];
        for i in 0..N {
            r[i] = !self.0[i];
        }
        PackMask(r)
    }
}

impl<const N: usize> LaneMask for PackMask<N> {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        PackMask([if b { u32::MAX } else { 0 }; N])
    }
    #[inline(always)]
    fn any(self) -> bool {
        let mut a = 0;
        for i in 0..N {
            a |= self.0[i];
        }
        a != 0
    }
    #[inline(always)]
    fn all(self) -> bool {
        let mut a = u32::MAX;
        for i in 0..N {
            a &= self.0[i];
        }
        a != 0
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        self.0[i] != 0
    }
}

impl<const N: usize, const F: bool> Pack<N, F> {
    /// Whether the transcendentals (sin/cos, exp, ln(1 + n/d)) run phase
    /// by phase over all lanes (`math`'s `*_reduce`, `*_poly`, …) rather
    /// than the whole function lane after lane. The same operations per
    /// lane, so the same bits; what differs is the code LLVM's vectoriser
    /// makes of the unrolled lanes. Measured (BENCHMARKS.md §9, 2026-12-21):
    /// at 16 lanes (AVX-512) the per-lane bodies came out partly as xmm
    /// pieces and scalar operations with shuffles, the phases as whole zmm
    /// operations (+14–17 %); at 8 lanes (AVX2) the per-lane bodies are
    /// whole ymm operations and the phases came out partly scalar (−20 %).
    const PHASES: bool = N >= 16;

    /// An exp: `whole` lane after lane, or where [`Self::PHASES`] its
    /// first phase `reduce` over all lanes, then the polynomial and the
    /// scaling (`whole` is `reduce`, [`math::exp_poly`], [`math::exp_scale`]).
    #[inline(always)]
    fn exp_by(self, whole: impl Fn(f32) -> f32, reduce: impl Fn(f32) -> (i32, f32)) -> Self {
        if !Self::PHASES {
            return Pack(map(self.0, whole));
        }
        let (mut k, mut r) = ([0i32; N], [0f32; N]);
        for i in 0..N {
            (k[i], r[i]) = reduce(self.0[i]);
        }
        let mut y = [0f32; N];
        for i in 0..N {
            y[i] = math::exp_scale(math::exp_poly::<F>(r[i]), k[i]);
        }
        Pack(y)
    }
}

impl<const N: usize, const F: bool> Lane for Pack<N, F> {
    type Mask = PackMask<N>;
    type One = Pack<1, F>;
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: Pack<1, F>) {
        self.0[i] = v.0[0];
    }
    const LANES: usize = N;
    const EPS: f64 = f32::EPSILON as f64;
    #[inline(always)]
    fn c(x: f64) -> Self {
        Pack([x as f32; N])
    }
    #[inline(always)]
    fn from_fn(f: impl Fn(usize) -> f64) -> Self {
        Pack(std::array::from_fn(|i| f(i) as f32))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i] as f64
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.sin_cos().0
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.sin_cos().1
    }
    /// [`math::sin_cos`], phase by phase over all lanes where
    /// [`Self::PHASES`] (the same bits either way).
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (mut s, mut c) = ([0f32; N], [0f32; N]);
        if !Self::PHASES {
            for i in 0..N {
                (s[i], c[i]) = math::sin_cos::<F>(self.0[i]);
            }
            return (Pack(s), Pack(c));
        }
        let (mut q, mut r) = ([0u32; N], [0f32; N]);
        for i in 0..N {
            (q[i], r[i]) = math::sin_cos_reduce(self.0[i]);
        }
        for i in 0..N {
            (s[i], c[i]) = math::sin_cos_poly(r[i]);
        }
        for i in 0..N {
            (s[i], c[i]) = math::sin_cos_quadrant(q[i], s[i], c[i]);
        }
        (Pack(s), Pack(c))
    }
    /// [`math::exp`], phase by phase where [`Self::PHASES`] (the same bits).
    #[inline(always)]
    fn exp(self) -> Self {
        self.exp_by(math::exp::<F>, math::exp_reduce::<F>)
    }
    /// [`math::exp_in_range`], phased as [`Self::exp`].
    #[inline(always)]
    fn exp_in_range(self) -> Self {
        self.exp_by(math::exp_in_range::<F>, math::exp_reduce_in_range::<F>)
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        let mut r = [0f32; N];
        for i in 0..N {
            r[i] = math::fma::<F>(self.0[i], b.0[i], c.0[i]);
        }
        Pack(r)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Pack(map(self.0, |a| f32::from_bits(a.to_bits() & 0x7fff_ffff)))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Pack(zip(self.0, o.0, |a, b| if a > b { a } else { b }))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Pack(zip(self.0, o.0, |a, b| if a < b { a } else { b }))
    }
    #[inline(always)]
    fn ln_1p_ratio(self, den: Self) -> Self {
        if !Self::PHASES {
            return Pack(zip(self.0, den.0, math::ln_1p_ratio::<F>));
        }
        let z = zip(self.0, den.0, math::ln_1p_ratio_z::<F>);
        Pack(map(z, math::ln_1p_ratio_poly::<F>))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> PackMask<N> {
        cmp(self.0, o.0, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> PackMask<N> {
        cmp(self.0, o.0, |a, b| a <= b)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> PackMask<N> {
        cmp(self.0, o.0, |a, b| a == b)
    }
    #[inline(always)]
    fn is_finite(self) -> PackMask<N> {
        let mut r = [0u32; N];
        for i in 0..N {
            r[i] = if self.0[i].to_bits() & 0x7f80_0000 != 0x7f80_0000 {
                u32::MAX
            } else {
                0
            };
        }
        PackMask(r)
    }
    #[inline(always)]
    fn select(m: PackMask<N>, a: Self, b: Self) -> Self {
        let mut r = [0f32; N];
        for i in 0..N {
            let (x, y) = (a.0[i].to_bits(), b.0[i].to_bits());
            r[i] = f32::from_bits((x & m.0[i]) | (y & !m.0[i]));
        }
        Pack(r)
    }
}
