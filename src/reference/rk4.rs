//! The one integrator: fixed-step classic RK4 over whole drive cycles, the
//! §6 cycle means, the periodicity test and the summary, generic over the
//! [`Lane`] type (f64 reference, f32 twin, SIMD packs). `shaders/wing.wgsl`
//! (`main`, `periodicity`) is its transcription, in the same operation order.
//!
//! * The kink of the drive sits on a step boundary (MODEL.md §6): n₁ steps of
//!   h₁ = κT/n₁, then N − n₁ steps of h₂ = (1 − κ)T/(N − n₁).
//! * Time never accumulates: the phase at stage c ∈ {0, ½, 1} of step j is
//!   θ = j·π/n₁ + c·π/n₁ in the first part and π + (j − n₁ + c)·π/(N − n₁) in
//!   the second. Per-lane n₁ differ, so the part is a select on j < n₁. The
//!   CPU computes each step's h, M_act and weight once per integration (a
//!   table over j), the WGSL at every step; the numbers are the same.
//! * M_act at the end of a step is M_act at the start of the next, so a step
//!   costs two cosines of the drive, not four.
//! * Cycle means use the periodic trapezoid rule on the step starts: sample j
//!   has weight (h_{j−1} + h_j)/2 (h₋₁ = h_{N−1}); the weights sum to T, and
//!   in a periodic state this is the trapezoid rule on step ends exactly. The
//!   samples come free with the first RK stage.
//! * A lane that diverges (non-finite state or |ψ| > π) is masked dead and
//!   keeps computing garbage; the loop ends when every lane is dead. A lane
//!   whose summary has a non-finite field is reported diverged too.

use crate::lane::{Lane, LaneMask};
use crate::model::dynamics::{eval, Loads, State, Wing};
use crate::model::sim_params::SimParams;
use crate::params::{AeroModel, Numerics, Params};
use crate::summary::{Status, Summary};

/// The first cycle whose samples are accumulated: the averaged ones, and
/// the one before them when a single cycle is averaged (periodicity needs
/// two). The GPU's `Job::first_stats` is this.
pub fn first_stats(num: &Numerics) -> u32 {
    let cycles = num.transient + num.average;
    num.transient.min(cycles.saturating_sub(2))
}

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

/// Sums over one cycle's samples (weights × values), and extrema.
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

/// The outcome of one integration: a summary per lane and the final state.
#[derive(Clone, Debug)]
pub struct Run<T> {
    pub summaries: Vec<Summary>,
    pub state: State<T>,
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

/// Largest relative change between the last two cycles (MODEL.md §6), in the
/// kernel's operation order. Signatures are (lift, drag_abs, yaw, phi_pp).
/// Lift is scaled by max(|lift|, drag_abs) because a rigid or stiff wing has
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

/// Integrate `n` simulations (lanes 0..n of `w`) from rest through
/// n_tr + n_avg cycles and reduce the averaged cycles to a [`Summary`] each.
/// `observe` sees every sample of the averaged cycles (pass `|_| {}` when
/// no trace is wanted).
#[inline(always)]
pub fn integrate<L: Lane>(
    w: &Wing<L>,
    n: usize,
    num: &Numerics,
    mut observe: impl FnMut(&Sample<L>),
) -> Run<L> {
    debug_assert!(n >= 1 && n <= L::LANES);
    let p = &w.p;
    let zero = L::c(0.0);
    let half = L::c(0.5);
    let sixth = L::c(1.0 / 6.0);
    let two = L::c(2.0);
    let pi = L::c(std::f64::consts::PI);
    let half_h12 = half * (p.h1 + p.h2);
    let mut y: State<L> = [zero; 4];
    let cycles = num.transient + num.average;
    let first_stats = first_stats(num);
    let mut dead = L::Mask::splat(false);
    let mut total = CycleAcc::<L>::new();
    let mut prev_sig = [zero; 4];
    let mut last_sig = [zero; 4];
    // Step sizes, trapezoid weights and drive torques depend on the step
    // index alone (never on accumulated time): computed once, read every
    // cycle — the same numbers the loop would compute, two cosines per step
    // fewer.
    let grid: Vec<StepConsts<L>> = (0..num.steps)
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
        .collect();
    'cycles: for cycle in 0..cycles {
        let mut m_start = p.mmax; // cos θ(0) = 1, exactly, at every cycle start
        let stats = cycle >= first_stats;
        let averaged = cycle >= num.transient;
        let mut acc = CycleAcc::<L>::new();
        for j in 0..num.steps {
            let StepConsts {
                h,
                m_mid,
                m_end,
                wt,
            } = grid[j as usize];
            let k1 = eval(w, &y, m_start);
            if stats {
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
                if averaged {
                    let t = (cycle - num.transient) as f64 / p.inv_period.lane(0)
                        + p.step_start_time(j);
                    observe(&Sample {
                        t,
                        state: y,
                        m_act: m_start,
                        loads: k1.loads,
                    });
                }
            }
            let hh = half * h;
            let k2 = eval(w, &axpy(&y, hh, &k1.dy), m_mid).dy;
            let k3 = eval(w, &axpy(&y, hh, &k2), m_mid).dy;
            let k4 = eval(w, &axpy(&y, h, &k3), m_end).dy;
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
                break 'cycles;
            }
        }
        if stats {
            let ip = p.inv_period;
            prev_sig = last_sig;
            last_sig = [
                acc.lift * ip,
                acc.drag_abs * ip,
                two * acc.yaw_moment * ip,
                acc.phi_max - acc.phi_min,
            ];
            if averaged {
                total.lift += acc.lift * ip;
                total.drag_abs += acc.drag_abs * ip;
                total.yaw_moment += acc.yaw_moment * ip;
                total.power += acc.power * ip;
                total.power_aero += acc.power_aero * ip;
                total.phi += acc.phi * ip;
                total.psi_abs += acc.psi_abs * ip;
                total.phi_max = total.phi_max.max(acc.phi_max);
                total.phi_min = total.phi_min.min(acc.phi_min);
                total.psi_max = total.psi_max.max(acc.psi_max);
            }
        }
    }
    let summaries = summarize(&total, prev_sig, last_sig, dead, p.span, n, num);
    Run {
        summaries,
        state: y,
    }
}

/// The summary of lanes 0..n from the averaged cycles' totals. A dead lane,
/// or one with any non-finite field (e.g. L/D = 0/0 without drive, or an
/// overflow that stayed finite in the state), is [`Summary::diverged`];
/// otherwise ok when periodicity ≤ the threshold.
#[inline(always)]
fn summarize<L: Lane>(
    total: &CycleAcc<L>,
    prev_sig: [L; 4],
    last_sig: [L; 4],
    dead: L::Mask,
    span: L,
    n: usize,
    num: &Numerics,
) -> Vec<Summary> {
    let inv_avg = L::c(1.0 / num.average as f64);
    let lift = total.lift * inv_avg;
    let drag_abs = total.drag_abs * inv_avg;
    let per = periodicity(prev_sig, last_sig, span);
    let cols = [
        lift,
        drag_abs,
        lift / drag_abs,
        L::c(2.0) * total.yaw_moment * inv_avg,
        total.phi_max - total.phi_min,
        total.phi * inv_avg,
        total.psi_max,
        total.psi_abs * inv_avg,
        total.power * inv_avg,
        total.power_aero * inv_avg,
        per,
    ];
    let mut finite = !dead;
    for c in &cols {
        finite = finite & c.is_finite();
    }
    let ok = per.le(L::c(num.periodic_tol));
    (0..n)
        .map(|i| {
            if !finite.lane(i) {
                return Summary::diverged();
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
                status: if ok.lane(i) {
                    Status::Ok
                } else {
                    Status::NotPeriodic
                },
            }
        })
        .collect()
}

/// One simulation's outcome: its summary and final state.
#[derive(Clone, Copy, Debug)]
pub struct Outcome<T> {
    pub summary: Summary,
    pub state: State<T>,
}

/// Integrate one validated parameter set in scalar precision `T` (f64 or
/// f32).
pub fn simulate<T: Lane<Mask = bool>>(p: &Params, num: &Numerics) -> Outcome<T> {
    let w = Wing::new(SimParams::new(p, num.steps).cast::<T>(), p.aero);
    let run = integrate(&w, 1, num, |_| {});
    Outcome {
        summary: run.summaries[0],
        state: run.state,
    }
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
        let w = Wing::new(SimParams::new(p, num.steps).cast::<T>(), p.aero);
        let f = |x: T| x.lane(0);
        integrate(&w, 1, num, |s: &Sample<T>| {
            observe(&TraceSample {
                t: s.t,
                state: s.state.map(f),
                m_act: f(s.m_act),
                lift: f(s.loads.lift),
                drag: f(s.loads.drag),
                yaw_moment: f(s.loads.yaw_moment),
            })
        })
        .summaries[0]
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
