//! The one integrator: fixed-step classic RK4 over whole drive cycles, the
//! §6 cycle means, settling, periods, error bars and the summary, generic
//! over the [`Lane`] type (f64 reference, f32 twin, SIMD packs).
//! `shaders/wing.wgsl` is its transcription, in the same operation order and
//! the same shape: `main` (a cycle of steps, then `boundary`, the summary of
//! a lane that finished, `push_history`) is [`integrate`]'s loop ([`cycle`],
//! [`Track::boundary`], [`summarize`], [`Track::push_history`]). The
//! records the two share are written once: [`Track`] and [`CycleAcc`] here
//! (WGSL `SimState`, `Acc`), the summary in [`crate::summary`].
//!
//! * The kink of the drive sits on a step boundary (MODEL.md §6): n₁ steps of
//!   h₁ = κT/n₁, then N − n₁ steps of h₂ = (1 − κ)T/(N − n₁).
//! * Time never accumulates: the phase at stage c ∈ {0, ½, 1} of step j is
//!   θ = j·π/n₁ + c·π/n₁ in the first part and π + (j − n₁ + c)·π/(N − n₁) in
//!   the second. Per-lane n₁ differ, so the part is a select on j < n₁. The
//!   CPU computes each step's h, M_act and weight once per simulation (a
//!   table over j), the WGSL at every step; the numbers are the same.
//! * M_act at the end of a step is M_act at the start of the next, so a step
//!   costs two cosines of the drive, not four.
//! * Cycle means use the periodic trapezoid rule on the step starts: sample j
//!   has weight (h_{j−1} + h_j)/2 (h₋₁ = h_{N−1}); the weights sum to T, and
//!   in a periodic state this is the trapezoid rule on step ends exactly. The
//!   samples come free with the first RK stage. Every cycle's means are
//!   formed (the settling test and the error bars need them).
//! * At every cycle boundary a lane in its transient takes the settling
//!   test of [`settle`] (auto) or counts to n_tr (fixed); then it averages
//!   a window of whole periods ([`Numerics::window`]) in two halves, whose
//!   difference gives the error bars, and finishes.
//! * Lanes are refilled: a lane that finishes (or diverges) hands its
//!   summary to `emit` and takes the next simulation of the batch at once,
//!   so a slow transient holds up one lane, not the vector. The loop ends
//!   when every simulation has finished.
//! * A lane that diverges (non-finite state or |ψ| > π) finishes at the end
//!   of that cycle as diverged. A summary with a non-finite field is
//!   reported diverged too.

use super::settle::{self, MAX_PERIOD};
use crate::lane::{Lane, LaneMask};
use crate::model::dynamics::{eval_with, AnyTerms, Loads, Plain, State, Terms, Wing};
use crate::model::sim_params::SimParams;
use crate::params::{Numerics, Params, Steps, Transient};
use crate::summary::{Record, Status, Summary};
use std::sync::atomic::{AtomicUsize, Ordering};

/// One sample of the averaged cycles, handed to a trace observer.
#[derive(Clone, Copy, Debug)]
pub struct Sample<T> {
    /// Time since the start of the averaging window (ms), of lane 0.
    pub t: f64,
    pub state: State<T>,
    /// M_act (µN·m).
    pub m_act: T,
    pub loads: Loads<T>,
}

/// One lane of a lane value, an array of them, or a record of them copied
/// (what `Track::reset` does field by field).
pub trait CopyLane<L: Lane>: Copy {
    /// Lane `i` of `from` into lane `i` of `self`, the other lanes kept.
    fn copy_lane(&mut self, i: usize, from: &Self);
}

impl<L: Lane> CopyLane<L> for L {
    #[inline(always)]
    fn copy_lane(&mut self, i: usize, from: &Self) {
        // Exact: every element type is an f64 subset.
        self.set_lane(i, <L::One as Lane>::c(from.lane(i)));
    }
}

impl<L: Lane, T: CopyLane<L>, const N: usize> CopyLane<L> for [T; N] {
    #[inline(always)]
    fn copy_lane(&mut self, i: usize, from: &Self) {
        for (x, f) in self.iter_mut().zip(from) {
            x.copy_lane(i, f);
        }
    }
}

macro_rules! cycle_acc {
    ($( $(#[doc = $doc:literal])* $f:ident: $kind:ident from $init:expr ),* $(,)?) => {
        /// Sums over one cycle's samples (weights × values) or over cycles
        /// of their means (`sum`), and extrema (`max`, `min`). One record
        /// for the Rust kernel and the GPU: `CycleAcc<f32>` is WGSL `Acc`
        /// (`gpu::layout`'s naga test checks it member by member).
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct CycleAcc<T> {
            $( $(#[doc = $doc])* pub $f: T, )*
        }

        impl<T: Lane> CycleAcc<T> {
            /// Nothing accumulated (twin: wing.wgsl `acc_new`).
            #[inline(always)]
            pub fn new() -> Self {
                CycleAcc { $($f: T::c($init),)* }
            }

            /// One cycle's sums scaled by 1/T: its means (extrema unchanged).
            #[inline(always)]
            fn means(&self, ip: T) -> Self {
                CycleAcc { $($f: cycle_acc!(@mean $kind, self.$f, ip),)* }
            }

            /// Add one cycle's means `c` in the lanes of `m`.
            /// Twin: wing.wgsl `acc_add`.
            #[inline(always)]
            fn add(&self, m: T::Mask, c: &Self) -> Self {
                let z = T::c(0.0);
                CycleAcc { $($f: cycle_acc!(@add $kind, m, self.$f, c.$f, z),)* }
            }
        }

        impl<T: Lane> CopyLane<T> for CycleAcc<T> {
            #[inline(always)]
            fn copy_lane(&mut self, i: usize, from: &Self) {
                $( self.$f.copy_lane(i, &from.$f); )*
            }
        }

        impl CycleAcc<f32> {
            /// The field names in storage order.
            pub const NAMES: &'static [&'static str] = &[$(stringify!($f)),*];

            /// (field name, byte offset) in storage order, for the naga test.
            pub fn offsets() -> Vec<(&'static str, usize)> {
                vec![$((stringify!($f), std::mem::offset_of!(CycleAcc<f32>, $f))),*]
            }
        }
    };
    (@mean sum, $x:expr, $ip:expr) => { $x * $ip };
    (@mean $other:ident, $x:expr, $ip:expr) => { $x };
    (@add sum, $m:expr, $a:expr, $b:expr, $z:expr) => { $a + <T as Lane>::select($m, $b, $z) };
    (@add max, $m:expr, $a:expr, $b:expr, $z:expr) => { <T as Lane>::select($m, $a.max($b), $a) };
    (@add min, $m:expr, $a:expr, $b:expr, $z:expr) => { <T as Lane>::select($m, $a.min($b), $a) };
}

cycle_acc! {
    lift: sum from 0.0,
    drag_abs: sum from 0.0,
    yaw_moment: sum from 0.0,
    power: sum from 0.0,
    power_aero: sum from 0.0,
    phi: sum from 0.0,
    psi_abs: sum from 0.0,
    phi_max: max from -settle::UNSET,
    phi_min: min from settle::UNSET,
    /// |ψ| ≥ 0: starts at 0.
    psi_max: max from 0.0,
    /// Σ weight × [`kink`] over the steps whose samples change sign (the
    /// summary's `drag_kink` is its mean: what the trapezoid rule of
    /// `drag_abs` misses there).
    drag_kink: sum from 0.0,
}

impl<T: Lane> Default for CycleAcc<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// What step j of every cycle needs: step size h (ms), M_act at its middle
/// and end (µN·m), and the trapezoid weight of its start sample (ms).
#[derive(Clone, Copy, Debug)]
struct StepConsts<L> {
    h: L,
    m_mid: L,
    m_end: L,
    wt: L,
}

/// The step table of `p` (see the module docs): depends on the step index
/// alone, the same numbers the loop would compute, two cosines per step
/// fewer.
#[inline(always)]
fn step_table<L: Lane>(p: &SimParams<L>, steps: u32) -> Vec<StepConsts<L>> {
    step_consts(p, &drive_cosines(p, steps)).collect()
}

/// cos θ at the middle and the end of each step of a cycle.
type DriveCosines<L> = Vec<(L, L)>;

/// The [`DriveCosines`] of a cycle of `steps` steps, n₁ of them in the
/// first part: a function of n₁ and N alone (θ's step is π/n₁, then
/// π/(N − n₁)), so refilled lanes share them by n₁.
#[inline(always)]
fn drive_cosines<L: Lane>(p: &SimParams<L>, steps: u32) -> DriveCosines<L> {
    let half = L::c(0.5);
    let pi = L::c(std::f64::consts::PI);
    (0..steps)
        .map(|j| {
            let jf = L::c(j as f64);
            let first = jf.lt(p.n1);
            let dtheta = L::select(first, p.dtheta1, p.dtheta2);
            let theta0 = L::select(first, jf * p.dtheta1, pi + (jf - p.n1) * p.dtheta2);
            ((theta0 + half * dtheta).cos(), (theta0 + dtheta).cos())
        })
        .collect()
}

/// The step table of `p`, step by step, from its [`drive_cosines`].
#[inline(always)]
fn step_consts<'a, L: Lane>(
    p: &'a SimParams<L>,
    cosines: &'a [(L, L)],
) -> impl Iterator<Item = StepConsts<L>> + 'a {
    let half_h12 = L::c(0.5) * (p.h1 + p.h2);
    cosines.iter().enumerate().map(move |(j, &(c_mid, c_end))| {
        let jf = L::c(j as f64);
        let h = L::select(jf.lt(p.n1), p.h1, p.h2);
        StepConsts {
            h,
            m_mid: p.mmax * c_mid,
            m_end: p.mmax * c_end,
            // Periodic trapezoid weight of the sample at the step start.
            wt: if j == 0 {
                half_h12
            } else {
                L::select(jf.eq(p.n1), half_h12, h)
            },
        }
    })
}

/// The trapezoid rule's error on ∫|D| over one step whose end samples
/// `a`, `b` do not have one sign, divided by the step's length h (0 where
/// they have one sign).
/// |D| kinks at every zero of D; where D crosses zero with slope m, a
/// fraction s of a step after a sample, the trapezoid of |D| errs by
/// m·h²·(s(1 − s) − 1/6) (Euler–Maclaurin across the jump 2m of |D|'s
/// slope, to the curvature's O(h³)), between −m·h²/6 and m·h²/12 as s
/// varies. With D linear between the samples m·h = |a| + |b| and s =
/// |a|/(|a| + |b|), so that error is h·(|a||b|/(|a| + |b|) − (|a| + |b|)/6);
/// this is its magnitude over h. So drag_abs errs by O(N⁻²) where D crosses
/// zero with a non-zero slope, by an amount that depends on where the zero
/// falls and not smoothly on N: no Richardson difference follows it. Only
/// added mass makes D cross zero with a slope. Without it D = q·C_D(ψ)·S₂
/// with C_D > 0 (MODEL.md §5) vanishes only where φ̇ does, and there
/// |D| ∝ φ̇²·C_D is smooth: no kink, and the linear model of the crossing
/// would report a spurious O(h³) (measured on the design map: 6–14× the
/// whole drag_abs error at 128–256 steps, which drove auto to 256 where 96–128
/// met `step_tol`). So the step loop sums it on added-mass lanes only,
/// weighted by the sample's trapezoid weight (h of the step before it, but
/// at j = 0 and n₁, where it is (h₁ + h₂)/2, h₁ and h₂ differing by a
/// step's rounding), and `drag_kink` is 0 elsewhere.
#[inline(always)]
pub fn kink<L: Lane>(a: L, b: L) -> L {
    let (x, y) = (a.abs(), b.abs());
    let sum = x + y;
    let e = (x * y / sum.max(L::c(settle::TINY)) - L::c(1.0 / 6.0) * sum).abs();
    // A zero on a sample counts once, on the step that ends there.
    let zero = L::c(0.0);
    L::select((a * b).lt(zero) | b.eq(zero), e, zero)
}

/// `[f(0), f(1), f(2), f(3)]`, written out: over arrays of lane values
/// `std::array::from_fn`'s loop (and a `for` over k) is vectorised *across*
/// k, with gathers of one lane at a stride of one lane vector (measured:
/// the cycle boundary's four such loops took a fifth of a 32-step run at
/// 16 lanes); written out, each k is whole lane vectors.
#[inline(always)]
fn four<T>(mut f: impl FnMut(usize) -> T) -> [T; 4] {
    [f(0), f(1), f(2), f(3)]
}

const _: () = assert!(MAX_PERIOD == 4, "the boundary's `four` is one per period");

/// y + a·k, component by component. Written out rather than as a loop over
/// the four components: a loop invites the compiler to vectorise *across*
/// them (gathers with a stride of one lane vector) instead of within lanes.
#[inline(always)]
fn axpy<L: Lane>(y: &State<L>, a: L, k: &State<L>) -> State<L> {
    [
        y[0] + a * k[0],
        y[1] + a * k[1],
        y[2] + a * k[2],
        y[3] + a * k[3],
    ]
}

#[inline(always)]
fn select4<L: Lane>(m: L::Mask, a: [L; 4], b: [L; 4]) -> [L; 4] {
    [
        L::select(m, a[0], b[0]),
        L::select(m, a[1], b[1]),
        L::select(m, a[2], b[2]),
        L::select(m, a[3], b[3]),
    ]
}

/// Largest relative change of the cycle signature (lift, drag_abs, yaw,
/// phi_pp) between two cycles one period apart (MODEL.md §6, "between the
/// last two cycles" for period 1), in the kernel's operation order. Lift is
/// scaled by max(|lift|, drag_abs) because a rigid or stiff wing has
/// lift ≈ 0; yaw, a torque, by drag_abs·R.
#[inline(always)]
pub fn periodicity<T: Lane>(prev: [T; 4], last: [T; 4], span: T) -> T {
    let tiny = T::c(settle::TINY);
    let d = last[1].abs().max(tiny);
    let r_lift = (last[0] - prev[0]).abs() / last[0].abs().max(d);
    let r_drag = (last[1] - prev[1]).abs() / d;
    let r_yaw = (last[2] - prev[2]).abs() / (d * span);
    let r_phi = (last[3] - prev[3]).abs() / last[3].abs().max(tiny);
    r_lift.max(r_drag).max(r_yaw).max(r_phi)
}

macro_rules! lane_state {
    ($( $(#[doc = $doc:literal])* $f:ident: $t:ty ),* $(,)?) => {
        /// Per-lane bookkeeping of the cycle loop (one value per lane; a
        /// refilled lane is reset with [`Track::reset`]). One record for the
        /// Rust kernel and the GPU: `Track<f32>` is WGSL `SimState` but its
        /// last member (`gpu::layout::SimState`; the naga test checks it
        /// member by member). The vectors come first, so the WGSL struct
        /// has no implicit padding.
        #[repr(C)]
        #[derive(Clone, Copy, Debug)]
        pub struct Track<L: Lane> {
            $( $(#[doc = $doc])* pub $f: $t, )*
        }

        impl<L: Lane> Track<L> {
            /// Lane `i` becomes `fresh`'s (a refilled lane), the others
            /// kept: one lane's elements, not a select over every lane.
            #[inline(always)]
            fn reset(&mut self, i: usize, fresh: &Self) {
                $( <$t as CopyLane<L>>::copy_lane(&mut self.$f, i, &fresh.$f); )*
            }
        }

        impl Track<f32> {
            /// The field names in storage order.
            pub const NAMES: &'static [&'static str] = &[$(stringify!($f)),*];

            /// (field name, byte offset) in storage order, for the naga test.
            pub fn offsets() -> Vec<(&'static str, usize)> {
                vec![$((stringify!($f), std::mem::offset_of!(Track<f32>, $f))),*]
            }
        }
    };
}

lane_state! {
    /// State at the current step.
    y: State<L>,
    /// Cycle-start states of the last [`MAX_PERIOD`] boundaries, newest
    /// first: `hist[k − 1]` is y at boundary n − k.
    hist: [State<L>; MAX_PERIOD],
    /// `dist[k − 1][j]`: Dₖ at boundary n − 1 − j.
    dist: [[L; MAX_PERIOD]; MAX_PERIOD],
    /// Signatures (lift, drag_abs, yaw, phi_pp) of the last cycles, newest first.
    sig: [[L; 4]; MAX_PERIOD],
    /// States at the window's start and middle.
    y_start: State<L>,
    y_mid: State<L>,
    /// What the settling test left of (lift, drag_abs, yaw, phi_pp) when
    /// the transient ended: their change over the last period × q/(1 − q).
    tail: [L; 4],
    /// Sums of cycle means over the window's halves.
    a: CycleAcc<L>,
    b: CycleAcc<L>,
    /// 0 in the transient, 1 averaging.
    mode: L,
    /// Cycles integrated.
    age: L,
    /// Period k (cycles); 0 = none found within the cap.
    period: L,
    /// Window length, its first half, cycles averaged so far.
    win: L,
    half: L,
    cnt: L,
    /// Dₖ when the transient ended.
    settle_distance: L,
    /// The smallest Dₖ at the last give-up mark, and cycles since it.
    mark_d: L,
    since_mark: L,
    /// D of the last cycle's last sample (mN; 0 before the first cycle),
    /// for the kink of the step that ends the cycle ([`kink`]).
    drag_end: L,
    /// The contraction per cycle q (`backend::Outcome::contraction`): in
    /// the transient, the one a warm start inherited (0: none), which the
    /// first boundary's settling test takes for the D₁ it has no earlier
    /// distance to divide by; from the transient's end, the one measured
    /// then (period 1; 0 otherwise).
    contraction: L,
    /// Largest and smallest cycle means in the window of (lift, drag_abs,
    /// yaw, psi_abs, phi_pp).
    hi: [L; 5],
    lo: [L; 5],
}

// SAFETY: `Track<f32>` and `CycleAcc<f32>` are `repr(C)` with only `f32`
// fields and arrays of them (no padding), so every bit pattern is valid.
unsafe impl bytemuck::Zeroable for CycleAcc<f32> {}
unsafe impl bytemuck::Pod for CycleAcc<f32> {}
unsafe impl bytemuck::Zeroable for Track<f32> {}
unsafe impl bytemuck::Pod for Track<f32> {}

impl<L: Lane> Track<L> {
    /// A lane at rest before its first cycle (twin: wing.wgsl `fresh_state`).
    fn start(num: &Numerics) -> Self {
        let zero = L::c(0.0);
        let big = L::c(settle::NO_HISTORY);
        let none = [big; 4];
        // n_tr = 0: the window starts at once.
        let averaging = num.transient == Transient::Fixed(0);
        let (win, half) = window(num, 1);
        Track {
            y: [zero; 4],
            // The initial state is boundary 0.
            hist: [[zero; 4], none, none, none],
            dist: [none; MAX_PERIOD],
            sig: [[zero; 4]; MAX_PERIOD],
            y_start: [zero; 4],
            y_mid: [zero; 4],
            tail: [zero; 4],
            a: CycleAcc::new(),
            b: CycleAcc::new(),
            mode: L::c(averaging as u8 as f64),
            age: zero,
            period: L::c(averaging as u8 as f64),
            win: L::c(win),
            half: L::c(half),
            cnt: zero,
            settle_distance: zero,
            mark_d: big,
            since_mark: zero,
            drag_end: zero,
            contraction: zero,
            hi: [L::c(-settle::UNSET); 5],
            lo: [L::c(settle::UNSET); 5],
        }
    }

    /// The signature of the cycle one period (`period` cycles; 1 where
    /// it is 0) before the cycle just completed.
    #[inline(always)]
    fn period_back(&self, period: L) -> [L; 4] {
        let mut s = self.sig[0];
        for k in 1..MAX_PERIOD {
            s = select4(period.eq(L::c((k + 1) as f64)), self.sig[k], s);
        }
        s
    }
}

impl<L: Lane> Track<L> {
    /// Lane `i`, fresh, starts from `start` instead of rest (a warm
    /// start): its state, boundary 0 and window start are `start.y`, and it
    /// inherits `start.contraction`.
    #[inline(always)]
    fn warm(&mut self, i: usize, start: Option<&Start>) {
        let Some(&Start { y, contraction }) = start else {
            return;
        };
        self.contraction
            .set_lane(i, <L::One as Lane>::c(contraction));
        for (c, &v) in y.iter().enumerate() {
            let v = <L::One as Lane>::c(v);
            self.y[c].set_lane(i, v);
            self.hist[0][c].set_lane(i, v);
            self.y_start[c].set_lane(i, v);
            self.y_mid[c].set_lane(i, v);
        }
    }
}

/// Window length and first half (cycles) for period k.
fn window(num: &Numerics, k: u32) -> (f64, f64) {
    let w = num.window(k);
    (w as f64, (w / 2) as f64)
}

/// The value of `table[k]` in each lane, k = `period` (0..=MAX_PERIOD).
#[inline(always)]
fn by_period<L: Lane>(period: L, table: [f64; MAX_PERIOD + 1]) -> L {
    let mut v = L::c(table[0]);
    for (k, &t) in table.iter().enumerate().skip(1) {
        v = L::select(period.eq(L::c(k as f64)), L::c(t), v);
    }
    v
}

/// The batch-wide numbers the cycle boundary reads (the WGSL's `Job`).
struct Rules<L: Lane> {
    /// Settling tolerance ε_s.
    tol: L,
    /// Fixed transient n_tr, or None (auto).
    fixed: Option<L>,
    /// Auto: the most transient cycles.
    cap: f64,
    /// Window length and first half (cycles) by period 0..=MAX_PERIOD.
    wins: [f64; MAX_PERIOD + 1],
    halves: [f64; MAX_PERIOD + 1],
}

impl<L: Lane> Rules<L> {
    fn new(num: &Numerics) -> Self {
        Rules {
            tol: L::c(num.settle_tol),
            fixed: num.transient.fixed().map(|n| L::c(n as f64)),
            cap: num.max_transient as f64,
            wins: std::array::from_fn(|k| window(num, k as u32).0),
            halves: std::array::from_fn(|k| window(num, k as u32).1),
        }
    }
}

/// What a cycle boundary hands back to the cycle loop.
struct Boundary<L: Lane> {
    /// The cycle's signature (lift, drag_abs, yaw, phi_pp).
    sig_now: [L; 4],
    /// The lanes that finished (averaged their window, or diverged).
    finish: L::Mask,
    /// Dₖ(n), k = 1..=MAX_PERIOD, for the histories.
    d: [L; MAX_PERIOD],
}

impl<L: Lane> Track<L> {
    /// The cycle boundary after a cycle whose sums are `acc` (the lanes in
    /// `dead` diverged in it; `self.y` is the state at its end): the
    /// window's halves and spread, settling and the give-up marks, and where
    /// the transient ends, the period, window and tail. The finished lanes'
    /// summaries are read after it, and then [`Track::push_history`] runs.
    /// Twin: wing.wgsl `boundary`, statement by statement.
    #[inline(always)]
    fn boundary(
        &mut self,
        acc: &CycleAcc<L>,
        dead: L::Mask,
        p: &SimParams<L>,
        r: &Rules<L>,
    ) -> Boundary<L> {
        let (zero, one, two) = (L::c(0.0), L::c(1.0), L::c(2.0));
        let pi = L::c(std::f64::consts::PI);
        let big = L::c(settle::NO_HISTORY);
        let t = self;
        let y = t.y;
        let cyc = acc.means(p.inv_period);
        let sig_now = [
            cyc.lift,
            cyc.drag_abs,
            two * cyc.yaw_moment,
            cyc.phi_max - cyc.phi_min,
        ];
        let avg = t.mode.eq(one) & !dead;
        let in_a = t.cnt.lt(t.half);
        t.a = t.a.add(avg & in_a, &cyc);
        t.b = t.b.add(avg & !in_a, &cyc);
        // Written out, not a loop over k (see [`four`]).
        let mut spread = |k: usize, v: L| {
            t.hi[k] = L::select(avg, t.hi[k].max(v), t.hi[k]);
            t.lo[k] = L::select(avg, t.lo[k].min(v), t.lo[k]);
        };
        spread(0, cyc.lift);
        spread(1, cyc.drag_abs);
        spread(2, sig_now[2]);
        spread(3, cyc.psi_abs);
        spread(4, sig_now[3]);
        t.cnt += L::select(avg, one, zero);
        t.y_mid = select4(avg & t.cnt.eq(t.half), y, t.y_mid);
        // A transient that ended at the first boundary on an inherited
        // contraction had no earlier cycle to take the change of its means
        // from (its tail is −1, pending): the window's first cycle gives it,
        // against the cycle before, as the test would have at boundary 2.
        let pending = avg & t.tail[0].lt(zero);
        let g = t.contraction / (one - t.contraction);
        let late: [L; 4] = four(|f| (sig_now[f] - t.sig[0][f]).abs() * g);
        t.tail = select4(pending, late, t.tail);
        t.age += one;
        let finish = (avg & !t.cnt.lt(t.win)) | dead;

        let transient = t.mode.eq(zero) & !dead;
        let inv_omega = one / (two * pi * p.inv_period);
        let d: [L; MAX_PERIOD] = four(|k| {
            let dk = settle::distance(&y, &t.hist[k], inv_omega);
            L::select(t.age.lt(L::c((k + 1) as f64)), big, dk)
        });
        // At the first boundary D₁ has no earlier distance; a warm start's
        // inherited contraction q stands in for it (D₁/q: the test then
        // sees q). Only period 1: Dₖ for k > 1 starts at boundary k.
        let inherited = t.age.eq(one) & zero.lt(t.contraction);
        let back: [L; MAX_PERIOD] = four(|k| t.dist[k][k]);
        let back0 = L::select(
            inherited,
            d[0] / t.contraction.max(L::c(settle::TINY)),
            back[0],
        );
        let back = [back0, back[1], back[2], back[3]];
        let c = settle::check(d, back, r.tol);
        let (start, period) = match r.fixed {
            None => {
                // Every MARK cycles: give up on a lane that cannot make it.
                t.since_mark += L::select(transient, one, zero);
                let at_mark = transient & !t.since_mark.lt(L::c(settle::MARK));
                let gave_up = at_mark
                    & !t.age.lt(L::c(settle::GIVE_UP_FROM))
                    & !c.settled
                    & settle::hopeless(c.distance, t.mark_d, t.age, r.cap, r.tol);
                t.mark_d = L::select(at_mark, c.distance, t.mark_d);
                t.since_mark = L::select(at_mark, zero, t.since_mark);
                (
                    transient & (c.settled | gave_up | !t.age.lt(L::c(r.cap))),
                    L::select(c.settled, c.period, zero),
                )
            }
            Some(n_tr) => (transient & !t.age.lt(n_tr), one),
        };
        t.period = L::select(start, period, t.period);
        t.win = L::select(start, by_period(period, r.wins), t.win);
        t.half = L::select(start, by_period(period, r.halves), t.half);
        t.mode = L::select(start, one, t.mode);
        t.y_start = select4(start, y, t.y_start);
        t.settle_distance = L::select(start, c.distance, t.settle_distance);
        // q = g/(1 + g) from the gain g = q/(1 − q); 0 where not contracting.
        let q = L::select(period.eq(one), c.gain / (one + c.gain), zero);
        t.contraction = L::select(start, q, t.contraction);
        // The change of each cycle mean over the settled period, as far as
        // the contraction says is still to come.
        let sig_back = t.period_back(c.period);
        let tail: [L; 4] = four(|f| (sig_now[f] - sig_back[f]).abs() * c.gain);
        let tail = select4(inherited, [-one; 4], tail);
        t.tail = select4(start, tail, t.tail);
        Boundary { sig_now, finish, d }
    }

    /// The boundary's distances, state and signature into the histories,
    /// newest first (twin: the end of wing.wgsl `boundary`).
    #[inline(always)]
    fn push_history(&mut self, b: &Boundary<L>) {
        let (t, d) = (self, &b.d);
        t.dist = four(|k| [d[k], t.dist[k][0], t.dist[k][1], t.dist[k][2]]);
        t.hist = [t.y, t.hist[0], t.hist[1], t.hist[2]];
        t.sig = [b.sig_now, t.sig[0], t.sig[1], t.sig[2]];
    }
}

/// One drive cycle of RK4 steps from `y` (WGSL: the step loop of `main`),
/// `d_last` the drag of the sample before it (the last cycle's last): the
/// cycle's sums, the state at its end, the state at the drive's half phase
/// (θ = π, after n₁ steps), this cycle's last drag, and `dead` with the
/// lanes that diverged in it. `observe` sees lane 0's samples when `window_t0` (the
/// time since the window started) is given. `terms`: which optional terms
/// the evaluations compute ([`cycle`] picks them per batch).
#[inline(always)]
fn cycle_with<L: Lane, T: Terms>(
    w: &Wing<L>,
    terms: T,
    grid: &[StepConsts<L>],
    (mut y, mut d_last): (State<L>, L),
    mut dead: L::Mask,
    window_t0: Option<f64>,
    observe: &mut impl FnMut(&Sample<L>),
) -> (CycleAcc<L>, State<L>, State<L>, L, L::Mask) {
    let half = L::c(0.5);
    let sixth = L::c(1.0 / 6.0);
    let two = L::c(2.0);
    let pi = L::c(std::f64::consts::PI);
    let p = &w.p;
    let mut acc = CycleAcc::<L>::new();
    let mut m_start = p.mmax; // cos θ(0) = 1, exactly, at every cycle start
    let mut y_half = y;
    for (j, step) in grid.iter().enumerate() {
        let StepConsts {
            h,
            m_mid,
            m_end,
            wt,
        } = *step;
        // The state at the drive's half phase θ = π (step n₁'s start).
        y_half = select4(L::c(j as f64).eq(p.n1), y, y_half);
        let k1 = eval_with(w, &y, m_start, terms);
        let l = &k1.loads;
        acc.lift = wt.mul_add(l.lift, acc.lift);
        acc.drag_abs = wt.mul_add(l.drag.abs(), acc.drag_abs);
        acc.yaw_moment = wt.mul_add(l.yaw_moment, acc.yaw_moment);
        acc.power = wt.mul_add(l.power, acc.power);
        acc.power_aero = wt.mul_add(l.power_aero, acc.power_aero);
        acc.phi = wt.mul_add(y[0], acc.phi);
        acc.psi_abs = wt.mul_add(y[1].abs(), acc.psi_abs);
        acc.phi_max = acc.phi_max.max(y[0]);
        acc.phi_min = acc.phi_min.min(y[0]);
        acc.psi_max = acc.psi_max.max(y[1].abs());
        // The step that ends at this sample (at j = 0 the last cycle's
        // last). Only added mass makes D cross zero with a slope: without
        // it D = q·C_D·S₂ with C_D > 0, whose zeros are φ̇'s, where
        // |D| ∝ φ̇² is smooth (no kink, [`kink`]).
        if terms.needs(w).added_mass {
            let k = L::select(w.added_mass, kink(d_last, l.drag), L::c(0.0));
            acc.drag_kink = wt.mul_add(k, acc.drag_kink);
        }
        d_last = l.drag;
        if let Some(t0) = window_t0 {
            observe(&Sample {
                t: t0 + p.step_start_time(j as u32),
                state: y,
                m_act: m_start,
                loads: k1.loads,
            });
        }
        let hh = half * h;
        let k2 = eval_with(w, &axpy(&y, hh, &k1.dy), m_mid, terms).dy;
        let k3 = eval_with(w, &axpy(&y, hh, &k2), m_mid, terms).dy;
        // k1 + 2(k2 + k3) as soon as k3 is known, so that k1…k3 are not
        // live across the last evaluation (the same operations as summing
        // after it). Written out: a closure here was not inlined into the
        // `#[target_feature]` instantiations (a call per component).
        let d = k1.dy;
        let s = [
            two.mul_add(k2[0] + k3[0], d[0]),
            two.mul_add(k2[1] + k3[1], d[1]),
            two.mul_add(k2[2] + k3[2], d[2]),
            two.mul_add(k2[3] + k3[3], d[3]),
        ];
        let k4 = eval_with(w, &axpy(&y, h, &k3), m_end, terms).dy;
        let h6 = sixth * h;
        y = [
            h6.mul_add(s[0] + k4[0], y[0]),
            h6.mul_add(s[1] + k4[1], y[1]),
            h6.mul_add(s[2] + k4[2], y[2]),
            h6.mul_add(s[3] + k4[3], y[3]),
        ];
        m_start = m_end;
        let ok = y[0].is_finite()
            & y[1].is_finite()
            & y[2].is_finite()
            & y[3].is_finite()
            & y[1].abs().le(pi);
        dead = dead | !ok;
        if dead.all() {
            break;
        }
    }
    (acc, y, y_half, d_last, dead)
}

/// [`cycle_with`] at the batch's terms: the default model's (with or
/// without the stop hinge) fixed at compile time, where the batch fits
/// them ([`Plain::fits`]), else read at every evaluation ([`AnyTerms`]).
/// Three copies of the step loop, the same numbers.
#[inline(always)]
fn cycle<L: Lane>(
    w: &Wing<L>,
    grid: &[StepConsts<L>],
    y: State<L>,
    d_last: L,
    dead: L::Mask,
    window_t0: Option<f64>,
    observe: &mut impl FnMut(&Sample<L>),
) -> (CycleAcc<L>, State<L>, State<L>, L, L::Mask) {
    if Plain::<true>::fits(w) {
        cycle_with(
            w,
            Plain::<true>,
            grid,
            (y, d_last),
            dead,
            window_t0,
            observe,
        )
    } else if Plain::<false>::fits(w) {
        cycle_with(
            w,
            Plain::<false>,
            grid,
            (y, d_last),
            dead,
            window_t0,
            observe,
        )
    } else {
        cycle_with(w, AnyTerms, grid, (y, d_last), dead, window_t0, observe)
    }
}

/// The simulations of a batch that no lane has taken yet: lane kernels on
/// several threads share one queue, each lane taking the next index when
/// it frees, so the threads run out of work together (at most one
/// simulation's length apart) instead of each at the end of its own chunk.
#[derive(Debug)]
pub struct Queue {
    next: AtomicUsize,
    total: usize,
}

impl Queue {
    /// Simulations 0..`total`, in order.
    pub fn new(total: usize) -> Queue {
        Queue {
            next: AtomicUsize::new(0),
            total,
        }
    }

    /// The next simulation, or None when every one has been taken.
    fn take(&self) -> Option<usize> {
        // Relaxed: the index is all that is shared (the simulations are
        // read-only), and each is handed out once.
        let i = self.next.fetch_add(1, Ordering::Relaxed);
        (i < self.total).then_some(i)
    }
}

/// The simulations a lane kernel may run, by index: built parameter
/// records, or a batch's [`Params`] built one at a time as lanes take them
/// (a record is twice a `Params`; built all at once, a round of the
/// ladder's took a fresh allocation the size of its outcomes).
pub trait Sims: Sync {
    /// How many there are.
    fn count(&self) -> usize;
    /// Simulation `i`'s record.
    fn get(&self, i: usize) -> SimParams<f64>;
}

impl Sims for [SimParams<f64>] {
    fn count(&self) -> usize {
        self.len()
    }
    fn get(&self, i: usize) -> SimParams<f64> {
        self[i]
    }
}

/// Which simulation each lane runs: lane i runs `sim[i]`, `live[i]` until
/// it finished and the queue had no simulation left to refill it.
struct Lanes<'q> {
    sim: Vec<usize>,
    live: Vec<bool>,
    queue: &'q Queue,
}

impl<'q> Lanes<'q> {
    /// Each lane takes a simulation from `queue`; lanes it cannot fill run
    /// lane 0's (their results are never read). None: the queue was empty.
    fn new(lanes: usize, queue: &'q Queue) -> Option<Lanes<'q>> {
        let taken: Vec<Option<usize>> = (0..lanes).map(|_| queue.take()).collect();
        let first = taken[0]?;
        Some(Lanes {
            sim: taken.iter().map(|s| s.unwrap_or(first)).collect(),
            live: taken.iter().map(Option::is_some).collect(),
            queue,
        })
    }

    /// Lane `i` finished: give it the next simulation (true) or retire it.
    fn refill(&mut self, i: usize) -> bool {
        match self.queue.take() {
            Some(s) => {
                self.sim[i] = s;
                true
            }
            None => {
                self.live[i] = false;
                false
            }
        }
    }
}

/// Integrate the simulations of `sims` that this kernel takes from `queue`
/// (every one, where no other thread shares it) from rest (or, where
/// `init` is not empty, simulation i from the state `init[i]` at its cycle
/// start: a warm start) until each has finished (settled and averaged,
/// capped, or diverged) and hand its [`Outcome`] (summary, final state, the
/// last cycle's half-phase state) to `emit(index, outcome)`, `L::LANES` at
/// a time with refilling, at the fixed `num.steps` (auto is resolved above
/// the kernel by [`crate::steps::run_auto`]; given auto, the ladder's top).
/// `observe` sees every sample of the first simulation's
/// averaged cycles (pass `|_| {}` when no trace is wanted). Each pass of the
/// loop is wing.wgsl `main`'s: [`cycle`], [`Track::boundary`], the
/// finished lanes' summaries, [`Track::push_history`].
#[inline(always)]
pub fn integrate<L: Lane, S: Sims + ?Sized>(
    sims: &S,
    queue: &Queue,
    num: &Numerics,
    init: &[Start],
    mut emit: impl FnMut(usize, Outcome),
    mut observe: impl FnMut(&Sample<L>),
) {
    assert_eq!(queue.total, sims.count());
    assert!(init.is_empty() || init.len() == sims.count());
    let Some(mut lanes) = Lanes::new(L::LANES, queue) else {
        return;
    };
    let steps = num.steps.most();
    let rules = Rules::<L>::new(num);
    let fresh = Track::<L>::start(num);
    let gathered: Vec<SimParams<f64>> = lanes.sim.iter().map(|&i| sims.get(i)).collect();
    let mut w = Wing::new(SimParams::gather::<L>(&gathered));
    let mut grid = step_table(&w.p, steps);
    // Each first-part length n₁'s drive cosines, one lane wide, for the
    // refilled lanes' step-table columns (a batch has few distinct n₁).
    let mut cosines: Vec<Option<DriveCosines<L::One>>> = vec![None; steps as usize + 1];
    let mut t = fresh;
    for i in (0..L::LANES).filter(|&i| lanes.live[i]) {
        t.warm(i, init.get(lanes.sim[i]));
    }
    let mut dead = L::Mask::splat(false);
    loop {
        let observing = lanes.sim[0] == 0 && lanes.live[0] && t.mode.lane(0) == 1.0;
        let window_t0 = t.cnt.lane(0) / w.p.inv_period.lane(0);
        let (acc, y, y_half, d_end, now_dead) = cycle(
            &w,
            &grid,
            t.y,
            t.drag_end,
            dead,
            observing.then_some(window_t0),
            &mut observe,
        );
        (t.y, t.drag_end, dead) = (y, d_end, now_dead);
        let b = t.boundary(&acc, dead, &w.p, &rules);

        let mut refill = false;
        if b.finish.any() {
            let out = summarize(&t, b.sig_now, y_half, dead, &w.p, num);
            for i in 0..L::LANES {
                if lanes.live[i] && b.finish.lane(i) {
                    let outcome = Outcome {
                        summary: out(i),
                        state: t.y.map(|c| c.lane(i)),
                        half: y_half.map(|c| c.lane(i)),
                        contraction: t.contraction.lane(i),
                    };
                    emit(lanes.sim[i], outcome);
                    refill |= lanes.refill(i);
                }
            }
        }
        t.push_history(&b);

        if !lanes.live.iter().any(|&l| l) {
            break;
        }
        if refill {
            // The finished lanes start their new simulation from rest (a
            // retired one too, so that it idles in a transient): their
            // state, parameters and step-table columns are set one lane wide
            // (`L::One`, the same element arithmetic), not by selects over
            // the whole vector and a re-gather of every lane (measured: a
            // fifth of a 32-step run's time), the drive's cosines shared by
            // n₁.
            let mut p = w.p;
            for i in (0..L::LANES).filter(|&i| b.finish.lane(i)) {
                t.reset(i, &fresh);
                if !lanes.live[i] {
                    continue;
                }
                let sim = sims.get(lanes.sim[i]);
                p.set_lane(i, &sim);
                t.warm(i, init.get(lanes.sim[i]));
                let one = SimParams::gather::<L::One>(std::slice::from_ref(&sim));
                let unit =
                    cosines[sim.n1 as usize].get_or_insert_with(|| drive_cosines(&one, steps));
                for (g, c) in grid.iter_mut().zip(step_consts(&one, unit)) {
                    g.h.set_lane(i, c.h);
                    g.m_mid.set_lane(i, c.m_mid);
                    g.m_end.set_lane(i, c.m_end);
                    g.wt.set_lane(i, c.wt);
                }
            }
            w = Wing::new(p);
            dead = dead & !b.finish;
        }
    }
}

/// The summaries of the lanes of `t` at a boundary (those in `finish` are
/// read): window means, error bars, period, the last cycle's asymmetry
/// (its start `t.hist[0]` against `y_half`), status. A dead lane, or one
/// with any non-finite field (e.g. L/D = 0/0 without drive, or an overflow
/// that stayed finite in the state), is [`Summary::diverged`]. Twin:
/// wing.wgsl `summarize`.
#[inline(always)]
fn summarize<'a, L: Lane>(
    t: &Track<L>,
    sig_now: [L; 4],
    y_half: State<L>,
    dead: L::Mask,
    p: &SimParams<L>,
    num: &'a Numerics,
) -> impl Fn(usize) -> Summary + 'a {
    let one = L::c(1.0);
    let two = L::c(2.0);
    let (a, b) = (&t.a, &t.b);
    let inv_w = one / t.win;
    let inv_a = one / t.half;
    let inv_b = one / (t.win - t.half);
    let lift = (a.lift + b.lift) * inv_w;
    let drag_abs = (a.drag_abs + b.drag_abs) * inv_w;
    let lift_to_drag = lift / drag_abs;
    let yaw = two * (a.yaw_moment + b.yaw_moment) * inv_w;
    let phi_pp = a.phi_max.max(b.phi_max) - a.phi_min.min(b.phi_min);
    let psi_abs_mean = (a.psi_abs + b.psi_abs) * inv_w;
    let inv_omega = one / (two * L::c(std::f64::consts::PI) * p.inv_period);
    let gain = settle::error_gain(
        settle::distance(&t.y, &t.y_mid, inv_omega),
        settle::distance(&t.y_mid, &t.y_start, inv_omega),
    );
    // The spread of cycle means counts where the period is 1 (or none).
    let one_cycle = t.period.lt(L::c(1.5));
    // …and what settling left of the signature fields counts always.
    let tail_of = [t.tail[0], t.tail[1], t.tail[2], L::c(0.0), t.tail[3]];
    let spread = |k: usize| L::select(one_cycle, t.hi[k] - t.lo[k], L::c(0.0)).max(tail_of[k]);
    let bar = |x: L, y: L, k: usize, scale: L| {
        settle::error_bar(x * inv_a, y * inv_b, gain, spread(k), scale)
    };
    let lift_err = bar(a.lift, b.lift, 0, lift.abs().max(drag_abs));
    let drag_abs_err = bar(a.drag_abs, b.drag_abs, 1, drag_abs);
    let yaw_err = bar(two * a.yaw_moment, two * b.yaw_moment, 2, drag_abs * p.span);
    let lift_to_drag_err = (lift_to_drag.abs().mul_add(drag_abs_err, lift_err)) / drag_abs;
    let phi_pp_err = settle::error_bar(
        a.phi_max - a.phi_min,
        b.phi_max - b.phi_min,
        gain,
        spread(4),
        phi_pp,
    );
    let psi_abs_mean_err = bar(a.psi_abs, b.psi_abs, 3, psi_abs_mean);
    let periodicity = periodicity(t.period_back(t.period), sig_now, p.span);
    // Every field by name (the summary table's; the compiler asks for a new one).
    let rec = Record {
        lift,
        drag_abs,
        lift_to_drag,
        yaw,
        phi_pp,
        phi_mean: (a.phi + b.phi) * inv_w,
        psi_max: a.psi_max.max(b.psi_max),
        psi_abs_mean,
        power: (a.power + b.power) * inv_w,
        power_aero: (a.power_aero + b.power_aero) * inv_w,
        periodicity,
        lift_err,
        drag_abs_err,
        lift_to_drag_err,
        yaw_err,
        phi_pp_err,
        psi_abs_mean_err,
        settle_distance: t.settle_distance,
        // The last cycle's start (not yet pushed) against its half phase.
        asymmetry: settle::asymmetry(&t.hist[0], &y_half, inv_omega),
        period: t.period,
        cycles: t.age,
        steps: L::c(num.steps.most() as f64),
        drag_kink: (a.drag_kink + b.drag_kink) * inv_w,
    };
    let mut finite = !dead;
    for c in rec.values() {
        finite = finite & c.is_finite();
    }
    let ok = periodicity.le(L::c(num.periodic_tol)) & !t.period.eq(L::c(0.0));
    move |i| {
        if !finite.lane(i) {
            return Summary::diverged_after(rec.cycles.lane(i));
        }
        let status = if ok.lane(i) {
            Status::Ok
        } else {
            Status::NotPeriodic
        };
        Summary::from_record(rec.map(|x| x.lane(i)), status)
    }
}

/// One simulation's outcome: its summary and final states (φ, ψ, φ̇, ψ̇).
pub use crate::backend::{Outcome, Start};

/// Integrate one validated parameter set in scalar precision `T` (f64 or
/// f32), with `num.steps` fixed or auto ([`crate::steps::run_auto`]; the
/// states are those of the run reported).
pub fn simulate<T: Lane<Mask = bool>>(p: &Params, num: &Numerics) -> Outcome {
    simulate_from::<T>(p, num, None)
}

/// [`simulate`] from the cycle-start state `init` (None: from rest; with
/// auto steps, the first rung's start).
pub fn simulate_from<T: Lane<Mask = bool>>(
    p: &Params,
    num: &Numerics,
    init: Option<State<f64>>,
) -> Outcome {
    let init: Vec<State<f64>> = init.into_iter().collect();
    let out = crate::steps::run_auto(std::slice::from_ref(p), &init, num, |ps, ys, steps, n| {
        let at = Numerics {
            steps: Steps::Fixed(steps[0]),
            ..*n
        };
        Ok::<_, std::convert::Infallible>(vec![fixed_from::<T>(&ps[0], ys, &at)])
    });
    match out {
        Ok(v) => v[0],
        Err(e) => match e {},
    }
}

/// One simulation at the fixed count of `num` from rest (`init` empty) or
/// from `init[0]`.
pub(crate) fn fixed_from<T: Lane<Mask = bool>>(
    p: &Params,
    init: &[Start],
    num: &Numerics,
) -> Outcome {
    let sims = [SimParams::new(p, num.steps.most())];
    let mut out = Outcome::none();
    integrate::<T, _>(&sims[..], &Queue::new(1), num, init, |_, o| out = o, |_| {});
    out
}

/// One sample of a trace, in f64 whatever the precision.
#[derive(Clone, Copy, Debug)]
pub struct TraceSample {
    /// Time since the start of the averaging window (ms).
    pub t: f64,
    /// (φ, ψ, φ̇, ψ̇) in rad and rad/ms.
    pub state: [f64; 4],
    /// M_act (µN·m).
    pub m_act: f64,
    /// L, D (mN) and M_z (µN·m).
    pub lift: f64,
    pub drag: f64,
    pub yaw_moment: f64,
}

/// Integrate one simulation in f64 (`f32 = false`) or f32 and hand every
/// sample of the averaged cycles to `observe`; returns the summary. With
/// auto steps the summary is [`simulate`]'s (the ladder's) and the samples
/// come from a run from rest at the count it chose.
pub fn trace(
    p: &Params,
    num: &Numerics,
    f32: bool,
    mut observe: impl FnMut(&TraceSample),
) -> Summary {
    fn run<T: Lane<Mask = bool>>(
        p: &Params,
        num: &Numerics,
        observe: &mut dyn FnMut(&TraceSample),
    ) -> Summary {
        let sims = [SimParams::new(p, num.steps.most())];
        let f = |x: T| x.lane(0);
        let mut summary = Summary::diverged();
        integrate::<T, _>(
            &sims[..],
            &Queue::new(1),
            num,
            &[],
            |_, o| summary = o.summary,
            |s: &Sample<T>| {
                observe(&TraceSample {
                    t: s.t,
                    state: s.state.map(f),
                    m_act: f(s.m_act),
                    lift: f(s.loads.lift),
                    drag: f(s.loads.drag),
                    yaw_moment: f(s.loads.yaw_moment),
                })
            },
        );
        summary
    }
    let chosen = match num.steps {
        Steps::Fixed(_) => None,
        Steps::Auto => Some(if f32 {
            simulate::<f32>(p, num).summary
        } else {
            simulate::<f64>(p, num).summary
        }),
    };
    let fixed = Numerics {
        steps: Steps::Fixed(chosen.map_or(num.steps.most(), |s| s.steps as u32)),
        ..*num
    };
    let summary = if f32 {
        run::<f32>(p, &fixed, &mut observe)
    } else {
        run::<f64>(p, &fixed, &mut observe)
    };
    let mut summary = chosen.unwrap_or(summary);
    summary.steps = fixed.steps.most() as f64;
    summary
}

#[cfg(test)]
mod tests {
    use super::{integrate, kink, Queue};
    use crate::lane::Pack;
    use crate::model::sim_params::SimParams;
    use crate::params::{Numerics, Steps};
    use std::f64::consts::PI;

    /// Lane kernels on several threads sharing one [`Queue`] run every
    /// simulation once, with the bits one kernel alone gives it: a lane's
    /// result does not depend on which vector, lane or thread ran it.
    #[test]
    fn kernels_sharing_a_queue_run_each_simulation_once_with_the_same_bits() {
        let num = Numerics {
            steps: Steps::Fixed(48),
            ..Numerics::default()
        };
        let sims: Vec<SimParams<f64>> = crate::compare::random_params(203, 11)
            .iter()
            .map(|p| SimParams::new(p, 48))
            .collect();
        let alone = {
            let mut out = vec![None; sims.len()];
            let queue = Queue::new(sims.len());
            integrate::<Pack<4, false>, _>(
                &sims[..],
                &queue,
                &num,
                &[],
                |i, o| out[i] = Some(o),
                |_| {},
            );
            out
        };
        let queue = Queue::new(sims.len());
        let shared: Vec<Vec<(usize, super::Outcome)>> = std::thread::scope(|scope| {
            let kernels: Vec<_> = (0..3)
                .map(|_| {
                    scope.spawn(|| {
                        let mut got = Vec::new();
                        let emit = |i, o| got.push((i, o));
                        integrate::<Pack<4, false>, _>(&sims[..], &queue, &num, &[], emit, |_| {});
                        got
                    })
                })
                .collect();
            kernels.into_iter().map(|k| k.join().unwrap()).collect()
        });
        let mut seen = vec![0; sims.len()];
        for (i, o) in shared.into_iter().flatten() {
            seen[i] += 1;
            let a = alone[i].as_ref().expect("run alone");
            assert_eq!(format!("{:?}", a), format!("{:?}", o), "simulation {i}");
        }
        assert!(seen.iter().all(|&n| n == 1), "{seen:?}");
        assert!(alone.iter().all(Option::is_some));
    }

    /// ∫₀^2π |sin θ + c| dθ, |c| < 1: D < 0 between π + asin c and 2π − asin c.
    fn exact(c: f64) -> f64 {
        2.0 * PI * c + 4.0 * (1.0 - c * c).sqrt() - 2.0 * c * (PI - 2.0 * c.asin())
    }

    /// The periodic trapezoid rule of |D| for D = sin θ + c, a drag that
    /// crosses zero twice a cycle with slope m = √(1 − c²), errs by at
    /// most what [`kink`] sums over the steps whose samples change sign
    /// (to the curvature's O(h³)) at every N and wherever the zeros fall
    /// between samples (the phase); the sum is at most 2·m·h²/6, and it is
    /// the error at c = 0, where both zeros fall alike (elsewhere their
    /// errors partly cancel).
    #[test]
    fn kink_bounds_the_trapezoid_error_of_an_absolute_value() {
        for c in [0.0f64, 0.3, -0.6] {
            let m = (1.0 - c * c).sqrt();
            for n in [32usize, 64, 128, 256] {
                let h = 2.0 * PI / n as f64;
                for k in 0..16 {
                    let phase = k as f64 / 16.0 * h;
                    let d: Vec<f64> = (0..n).map(|j| (j as f64 * h + phase).sin() + c).collect();
                    let trapezoid: f64 = d.iter().map(|x| x.abs() * h).sum();
                    let bound: f64 = (0..n).map(|j| h * kink(d[j], d[(j + 1) % n])).sum();
                    let err = (trapezoid - exact(c)).abs();
                    let curvature = h.powi(3);
                    assert!(
                        err <= bound + curvature,
                        "c {c} N {n} phase {phase}: error {err:e} > bound {bound:e}"
                    );
                    // At most m·h²/6 a zero.
                    let two_kinks = 2.0 * m * h * h / 6.0;
                    assert!(
                        bound <= two_kinks + curvature,
                        "{bound:e} against {two_kinks:e}"
                    );
                    if c == 0.0 {
                        // Both zeros at the same s: their errors add, and
                        // the estimate is the error to O(h³).
                        assert!(
                            (bound - err).abs() <= curvature,
                            "N {n}: {bound:e} against {err:e}"
                        );
                    }
                }
            }
        }
        // Samples of one sign: nothing missed; a zero on a sample counts
        // on the step that ends there.
        assert_eq!(kink(1.0f64, 2.0), 0.0);
        assert_eq!(kink(-1.0f64, -2.0), 0.0);
        assert_eq!(kink(0.0f64, -2.0), 0.0);
        assert!((kink(-2.0f64, 0.0) - 2.0 / 6.0).abs() < 1e-15);
        // s = 1/4: |3/4 − 4/6|.
        assert!((kink(1.0f64, -3.0) - (0.75 - 4.0 / 6.0)).abs() < 1e-15);
        assert_eq!(kink(0.0f64, 0.0), 0.0);
    }
}
