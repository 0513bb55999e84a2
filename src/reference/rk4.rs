//! The one integrator: fixed-step classic RK4 over whole drive cycles, the
//! §6 cycle means, settling, periods, error bars and the summary, generic
//! over the [`Lane`] type (f64 reference, f32 twin, SIMD packs).
//! `shaders/wing.wgsl` (`main`, `boundary`) is its transcription, in the
//! same operation order.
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
use crate::model::dynamics::{eval, Loads, State, Wing};
use crate::model::sim_params::SimParams;
use crate::params::{AeroModel, Numerics, Params, Transient};
use crate::summary::{Status, Summary};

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

/// Sums over one cycle's samples (weights × values) or over cycles of
/// their means, and extrema.
#[derive(Clone, Copy, Debug)]
struct CycleAcc<T> {
    lift: T,
    drag_abs: T,
    yaw_moment: T,
    power: T,
    power_aero: T,
    phi: T,
    psi_abs: T,
    phi_max: T,
    phi_min: T,
    psi_max: T,
}

impl<T: Lane> CycleAcc<T> {
    #[inline(always)]
    fn new() -> Self {
        let z = T::c(0.0);
        CycleAcc {
            lift: z,
            drag_abs: z,
            yaw_moment: z,
            power: z,
            power_aero: z,
            phi: z,
            psi_abs: z,
            phi_max: T::c(-1e30),
            phi_min: T::c(1e30),
            psi_max: z,
        }
    }

    /// One cycle's sums scaled by 1/T: its means (extrema unchanged).
    #[inline(always)]
    fn means(&self, ip: T) -> Self {
        CycleAcc {
            lift: self.lift * ip,
            drag_abs: self.drag_abs * ip,
            yaw_moment: self.yaw_moment * ip,
            power: self.power * ip,
            power_aero: self.power_aero * ip,
            phi: self.phi * ip,
            psi_abs: self.psi_abs * ip,
            ..*self
        }
    }

    /// Add one cycle's means `c` in the lanes of `m`.
    #[inline(always)]
    fn add(&self, m: T::Mask, c: &Self) -> Self {
        let z = T::c(0.0);
        let add = |a: T, b: T| a + T::select(m, b, z);
        CycleAcc {
            lift: add(self.lift, c.lift),
            drag_abs: add(self.drag_abs, c.drag_abs),
            yaw_moment: add(self.yaw_moment, c.yaw_moment),
            power: add(self.power, c.power),
            power_aero: add(self.power_aero, c.power_aero),
            phi: add(self.phi, c.phi),
            psi_abs: add(self.psi_abs, c.psi_abs),
            phi_max: T::select(m, self.phi_max.max(c.phi_max), self.phi_max),
            phi_min: T::select(m, self.phi_min.min(c.phi_min), self.phi_min),
            psi_max: T::select(m, self.psi_max.max(c.psi_max), self.psi_max),
        }
    }

    #[inline(always)]
    fn merge(m: T::Mask, a: &Self, b: &Self) -> Self {
        let s = |x: T, y: T| T::select(m, x, y);
        CycleAcc {
            lift: s(a.lift, b.lift),
            drag_abs: s(a.drag_abs, b.drag_abs),
            yaw_moment: s(a.yaw_moment, b.yaw_moment),
            power: s(a.power, b.power),
            power_aero: s(a.power_aero, b.power_aero),
            phi: s(a.phi, b.phi),
            psi_abs: s(a.psi_abs, b.psi_abs),
            phi_max: s(a.phi_max, b.phi_max),
            phi_min: s(a.phi_min, b.phi_min),
            psi_max: s(a.psi_max, b.psi_max),
        }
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
    let half = L::c(0.5);
    let pi = L::c(std::f64::consts::PI);
    let half_h12 = half * (p.h1 + p.h2);
    (0..steps)
        .map(|j| {
            let jf = L::c(j as f64);
            let first = jf.lt(p.n1);
            let h = L::select(first, p.h1, p.h2);
            let dtheta = L::select(first, p.dtheta1, p.dtheta2);
            let theta0 = L::select(first, jf * p.dtheta1, pi + (jf - p.n1) * p.dtheta2);
            StepConsts {
                h,
                m_mid: p.mmax * (theta0 + half * dtheta).cos(),
                m_end: p.mmax * (theta0 + dtheta).cos(),
                // Periodic trapezoid weight of the sample at the step start.
                wt: if j == 0 {
                    half_h12
                } else {
                    L::select(jf.eq(p.n1), half_h12, h)
                },
            }
        })
        .collect()
}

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
    let tiny = T::c(1e-30);
    let d = last[1].abs().max(tiny);
    let r_lift = (last[0] - prev[0]).abs() / last[0].abs().max(d);
    let r_drag = (last[1] - prev[1]).abs() / d;
    let r_yaw = (last[2] - prev[2]).abs() / (d * span);
    let r_phi = (last[3] - prev[3]).abs() / last[3].abs().max(tiny);
    r_lift.max(r_drag).max(r_yaw).max(r_phi)
}

/// Per-lane bookkeeping of the cycle loop (one value per lane; a refilled
/// lane is reset with [`Track::merge`]).
#[derive(Clone, Copy, Debug)]
struct Track<L: Lane> {
    /// State at the current step.
    y: State<L>,
    /// Cycle-start states of the last [`MAX_PERIOD`] boundaries, newest
    /// first: `hist[k − 1]` is y at boundary n − k.
    hist: [State<L>; MAX_PERIOD],
    /// `dist[k − 1][j]`: Dₖ at boundary n − 1 − j.
    dist: [[L; MAX_PERIOD]; MAX_PERIOD],
    /// Signatures (lift, drag_abs, yaw, phi_pp) of the last cycles, newest first.
    sig: [[L; 4]; MAX_PERIOD],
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
    /// States at the window's start and middle.
    y_start: State<L>,
    y_mid: State<L>,
    /// What the settling test left of (lift, drag_abs, yaw, phi_pp) when
    /// the transient ended: their change over the last period × q/(1 − q).
    tail: [L; 4],
    /// Sums of cycle means over the window's halves.
    a: CycleAcc<L>,
    b: CycleAcc<L>,
    /// Dₖ when the transient ended.
    settle_distance: L,
    /// The smallest Dₖ at the last give-up mark, and cycles since it.
    mark_d: L,
    since_mark: L,
    /// Largest and smallest cycle means in the window of (lift, drag_abs,
    /// yaw, psi_abs, phi_pp).
    hi: [L; 5],
    lo: [L; 5],
}

impl<L: Lane> Track<L> {
    /// A lane at rest before its first cycle.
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
            mode: L::c(averaging as u8 as f64),
            age: zero,
            period: L::c(averaging as u8 as f64),
            win: L::c(win),
            half: L::c(half),
            cnt: zero,
            y_start: [zero; 4],
            y_mid: [zero; 4],
            tail: [zero; 4],
            a: CycleAcc::new(),
            b: CycleAcc::new(),
            settle_distance: zero,
            mark_d: big,
            since_mark: zero,
            hi: [L::c(-1e30); 5],
            lo: [L::c(1e30); 5],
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

    /// `a` in the lanes of `m`, else `b`.
    #[inline(always)]
    fn merge(m: L::Mask, a: &Self, b: &Self) -> Self {
        let s = |x: L, y: L| L::select(m, x, y);
        let s4 = |x: [L; 4], y: [L; 4]| select4(m, x, y);
        Track {
            y: s4(a.y, b.y),
            hist: std::array::from_fn(|k| s4(a.hist[k], b.hist[k])),
            dist: std::array::from_fn(|k| s4(a.dist[k], b.dist[k])),
            sig: std::array::from_fn(|k| s4(a.sig[k], b.sig[k])),
            mode: s(a.mode, b.mode),
            age: s(a.age, b.age),
            period: s(a.period, b.period),
            win: s(a.win, b.win),
            half: s(a.half, b.half),
            cnt: s(a.cnt, b.cnt),
            y_start: s4(a.y_start, b.y_start),
            y_mid: s4(a.y_mid, b.y_mid),
            tail: s4(a.tail, b.tail),
            a: CycleAcc::merge(m, &a.a, &b.a),
            b: CycleAcc::merge(m, &a.b, &b.b),
            settle_distance: s(a.settle_distance, b.settle_distance),
            mark_d: s(a.mark_d, b.mark_d),
            since_mark: s(a.since_mark, b.since_mark),
            hi: std::array::from_fn(|k| s(a.hi[k], b.hi[k])),
            lo: std::array::from_fn(|k| s(a.lo[k], b.lo[k])),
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

/// Integrate every simulation of `sims` from rest until it has finished
/// (settled and averaged, capped, or diverged) and hand its [`Summary`] and
/// final state to `emit(index, summary, state)`, `L::LANES` at a time with refilling. `observe`
/// sees every sample of the first simulation's averaged cycles (pass
/// `|_| {}` when no trace is wanted).
#[inline(always)]
pub fn integrate<L: Lane>(
    sims: &[SimParams<f64>],
    aero: AeroModel,
    num: &Numerics,
    mut emit: impl FnMut(usize, Summary, State<f64>),
    mut observe: impl FnMut(&Sample<L>),
) {
    assert!(!sims.is_empty());
    let zero = L::c(0.0);
    let one = L::c(1.0);
    let half = L::c(0.5);
    let sixth = L::c(1.0 / 6.0);
    let two = L::c(2.0);
    let pi = L::c(std::f64::consts::PI);
    let big = L::c(settle::NO_HISTORY);
    let tol = L::c(num.settle_tol);
    let fixed = num.transient.fixed();
    let n_tr = L::c(fixed.unwrap_or(0) as f64);
    let cap = num.max_transient as f64;
    let mark = L::c(settle::MARK);
    let give_up_from = L::c(settle::GIVE_UP_FROM);
    let wins: [f64; MAX_PERIOD + 1] = std::array::from_fn(|k| window(num, k as u32).0);
    let halves: [f64; MAX_PERIOD + 1] = std::array::from_fn(|k| window(num, k as u32).1);
    let fresh = Track::<L>::start(num);

    // Lane i runs simulation `lane_sim[i]`; `live[i]` until it finished and
    // no simulation was left to refill it.
    let mut lane_sim: Vec<usize> = (0..L::LANES).map(|i| i.min(sims.len() - 1)).collect();
    let mut live: Vec<bool> = (0..L::LANES).map(|i| i < sims.len()).collect();
    let mut next = L::LANES.min(sims.len());
    let wing = |lane_sim: &[usize]| {
        let gathered: Vec<SimParams<f64>> = lane_sim.iter().map(|&i| sims[i]).collect();
        Wing::new(SimParams::gather::<L>(&gathered), aero)
    };
    let mut w = wing(&lane_sim);
    let mut grid = step_table(&w.p, num.steps);
    let mut t = fresh;
    let mut dead = L::Mask::splat(false);
    loop {
        let p = &w.p;
        let observing = lane_sim[0] == 0 && live[0] && t.mode.lane(0) == 1.0;
        let window_t0 = t.cnt.lane(0) / p.inv_period.lane(0);
        let mut acc = CycleAcc::<L>::new();
        let mut y = t.y;
        let mut m_start = p.mmax; // cos θ(0) = 1, exactly, at every cycle start
        for j in 0..num.steps {
            let StepConsts {
                h,
                m_mid,
                m_end,
                wt,
            } = grid[j as usize];
            let k1 = eval(&w, &y, m_start);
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
            if observing {
                observe(&Sample {
                    t: window_t0 + p.step_start_time(j),
                    state: y,
                    m_act: m_start,
                    loads: k1.loads,
                });
            }
            let hh = half * h;
            let k2 = eval(&w, &axpy(&y, hh, &k1.dy), m_mid).dy;
            let k3 = eval(&w, &axpy(&y, hh, &k2), m_mid).dy;
            let k4 = eval(&w, &axpy(&y, h, &k3), m_end).dy;
            let h6 = sixth * h;
            let d = k1.dy;
            // Written out: a closure here was not inlined into the
            // `#[target_feature]` instantiations (a call per component).
            let s0 = two.mul_add(k2[0] + k3[0], d[0]) + k4[0];
            let s1 = two.mul_add(k2[1] + k3[1], d[1]) + k4[1];
            let s2 = two.mul_add(k2[2] + k3[2], d[2]) + k4[2];
            let s3 = two.mul_add(k2[3] + k3[3], d[3]) + k4[3];
            y = [
                h6.mul_add(s0, y[0]),
                h6.mul_add(s1, y[1]),
                h6.mul_add(s2, y[2]),
                h6.mul_add(s3, y[3]),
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
        t.y = y;

        // The cycle boundary: window halves, settling, histories.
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
        let spread_of = [cyc.lift, cyc.drag_abs, sig_now[2], cyc.psi_abs, sig_now[3]];
        for (k, v) in spread_of.into_iter().enumerate() {
            t.hi[k] = L::select(avg, t.hi[k].max(v), t.hi[k]);
            t.lo[k] = L::select(avg, t.lo[k].min(v), t.lo[k]);
        }
        t.cnt += L::select(avg, one, zero);
        t.y_mid = select4(avg & t.cnt.eq(t.half), y, t.y_mid);
        t.age += one;
        let finish = (avg & !t.cnt.lt(t.win)) | dead;

        let transient = t.mode.eq(zero) & !dead;
        let inv_omega = one / (two * pi * p.inv_period);
        let d: [L; MAX_PERIOD] = std::array::from_fn(|k| {
            let dk = settle::distance(&y, &t.hist[k], inv_omega);
            L::select(t.age.lt(L::c((k + 1) as f64)), big, dk)
        });
        let back: [L; MAX_PERIOD] = std::array::from_fn(|k| t.dist[k][k]);
        let c = settle::check(d, back, tol);
        let (start, period) = match fixed {
            None => {
                // Every MARK cycles: give up on a lane that cannot make it.
                t.since_mark += L::select(transient, one, zero);
                let at_mark = transient & !t.since_mark.lt(mark);
                let gave_up = at_mark
                    & !t.age.lt(give_up_from)
                    & !c.settled
                    & settle::hopeless(c.distance, t.mark_d, t.age, cap, tol);
                t.mark_d = L::select(at_mark, c.distance, t.mark_d);
                t.since_mark = L::select(at_mark, zero, t.since_mark);
                (
                    transient & (c.settled | gave_up | !t.age.lt(L::c(cap))),
                    L::select(c.settled, c.period, zero),
                )
            }
            Some(_) => (transient & !t.age.lt(n_tr), one),
        };
        t.period = L::select(start, period, t.period);
        t.win = L::select(start, by_period(period, wins), t.win);
        t.half = L::select(start, by_period(period, halves), t.half);
        t.mode = L::select(start, one, t.mode);
        t.y_start = select4(start, y, t.y_start);
        t.settle_distance = L::select(start, c.distance, t.settle_distance);
        // The change of each cycle mean over the settled period, as far as
        // the contraction says is still to come.
        let sig_back = t.period_back(c.period);
        let tail: [L; 4] = std::array::from_fn(|f| (sig_now[f] - sig_back[f]).abs() * c.gain);
        t.tail = select4(start, tail, t.tail);

        let mut refill = false;
        if finish.any() {
            let out = summarize(&t, sig_now, dead, p, num);
            for i in 0..L::LANES {
                if live[i] && finish.lane(i) {
                    emit(lane_sim[i], out(i), y.map(|c| c.lane(i)));
                    if next < sims.len() {
                        lane_sim[i] = next;
                        next += 1;
                        refill = true;
                    } else {
                        live[i] = false;
                    }
                }
            }
        }
        // Histories, newest first.
        t.dist = std::array::from_fn(|k| [d[k], t.dist[k][0], t.dist[k][1], t.dist[k][2]]);
        t.hist = [y, t.hist[0], t.hist[1], t.hist[2]];
        t.sig = [sig_now, t.sig[0], t.sig[1], t.sig[2]];

        if !live.iter().any(|&l| l) {
            break;
        }
        if refill {
            // The finished lanes start their new simulation from rest; their
            // step-table columns are computed one lane wide (`L::One`, the
            // same element arithmetic), not the whole table again.
            w = wing(&lane_sim);
            for i in (0..L::LANES).filter(|&i| live[i] && finish.lane(i)) {
                let one = SimParams::gather::<L::One>(&[sims[lane_sim[i]]]);
                for (g, c) in grid.iter_mut().zip(step_table(&one, num.steps)) {
                    g.h.set_lane(i, c.h);
                    g.m_mid.set_lane(i, c.m_mid);
                    g.m_end.set_lane(i, c.m_end);
                    g.wt.set_lane(i, c.wt);
                }
            }
            t = Track::merge(finish, &fresh, &t);
            dead = dead & !finish;
        }
    }
}

/// The summaries of the lanes of `t` at a boundary (those in `finish` are
/// read): window means, error bars, period, status. A dead lane, or one
/// with any non-finite field (e.g. L/D = 0/0 without drive, or an overflow
/// that stayed finite in the state), is [`Summary::diverged`].
#[inline(always)]
fn summarize<'a, L: Lane>(
    t: &Track<L>,
    sig_now: [L; 4],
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
    let per = periodicity(t.period_back(t.period), sig_now, p.span);
    let cols = [
        lift,
        drag_abs,
        lift_to_drag,
        yaw,
        phi_pp,
        (a.phi + b.phi) * inv_w,
        a.psi_max.max(b.psi_max),
        psi_abs_mean,
        (a.power + b.power) * inv_w,
        (a.power_aero + b.power_aero) * inv_w,
        per,
        lift_err,
        drag_abs_err,
        lift_to_drag_err,
        yaw_err,
        phi_pp_err,
        psi_abs_mean_err,
        t.settle_distance,
    ];
    let mut finite = !dead;
    for c in &cols {
        finite = finite & c.is_finite();
    }
    let ok = per.le(L::c(num.periodic_tol)) & !t.period.eq(L::c(0.0));
    let (period, age) = (t.period, t.age);
    move |i| {
        if !finite.lane(i) {
            return Summary::diverged_after(age.lane(i));
        }
        let f = |k: usize| cols[k].lane(i);
        Summary {
            lift: f(0),
            drag_abs: f(1),
            lift_to_drag: f(2),
            yaw: f(3),
            phi_pp: f(4),
            phi_mean: f(5),
            psi_max: f(6),
            psi_abs_mean: f(7),
            power: f(8),
            power_aero: f(9),
            periodicity: f(10),
            lift_err: f(11),
            drag_abs_err: f(12),
            lift_to_drag_err: f(13),
            yaw_err: f(14),
            phi_pp_err: f(15),
            psi_abs_mean_err: f(16),
            settle_distance: f(17),
            period: period.lane(i),
            cycles: age.lane(i),
            status: if ok.lane(i) {
                Status::Ok
            } else {
                Status::NotPeriodic
            },
        }
    }
}

/// One simulation's outcome: its summary and final state (φ, ψ, φ̇, ψ̇).
#[derive(Clone, Copy, Debug)]
pub struct Outcome {
    pub summary: Summary,
    pub state: State<f64>,
}

/// Integrate one validated parameter set in scalar precision `T` (f64 or
/// f32).
pub fn simulate<T: Lane<Mask = bool>>(p: &Params, num: &Numerics) -> Outcome {
    let sims = [SimParams::new(p, num.steps)];
    let mut out = Outcome {
        summary: Summary::diverged(),
        state: [f64::NAN; 4],
    };
    integrate::<T>(
        &sims,
        p.aero,
        num,
        |_, summary, state| out = Outcome { summary, state },
        |_| {},
    );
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
/// sample of the averaged cycles to `observe`; returns the summary.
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
        let sims = [SimParams::new(p, num.steps)];
        let f = |x: T| x.lane(0);
        let mut summary = Summary::diverged();
        integrate::<T>(
            &sims,
            p.aero,
            num,
            |_, s, _| summary = s,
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
    if f32 {
        run::<f32>(p, num, &mut observe)
    } else {
        run::<f64>(p, num, &mut observe)
    }
}

/// Every simulation of the paper's coefficient fits can run in SIMD lanes;
/// the Dickinson fits run in the scalar f32 kernel.
pub fn vectorisable(p: &Params) -> bool {
    p.aero == AeroModel::Paper
}
