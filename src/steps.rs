//! Accuracy-controlled steps per cycle (`steps: "auto"`, issue 20).
//!
//! Every simulation picks its own number of RK4 steps per cycle from a
//! small fixed [`LADDER`] (each count keeps the drive's kink on a step
//! boundary: `model::drive` puts n₁ = round(κN) steps in the first part
//! whatever N is). The choice is driven by a measured estimate of the
//! integration error of the summary's means, by Richardson extrapolation
//! between the rungs a simulation has run at:
//!
//! 1. every simulation runs from rest (or the caller's states) at the
//!    ladder's [`FIRST`] rung, 32 (the auto or fixed transient as the
//!    numerics say, then its window): the cheap transient;
//! 2. a simulation that ended `ok` runs again at [`PROBE`] (64), started
//!    from the state it ended in (a warm start: its transient is a couple
//!    of cycles, the orbits of neighbouring rungs being close), averaging
//!    at most [`PROBE_AVERAGE`] (2) cycles: the probe is a partner for the
//!    estimate, never an ok result. With S_f the new summary at N_f and
//!    S_c each earlier one at N_c, r = N_f/N_c, the integration error of
//!    S_f is estimated field by field as the largest e = s·|S_f − S_c| /
//!    (r^p − 1) over the earlier rungs ([`estimate`], [`richardson_from`]),
//!    with the order p = [`ORDER`] and a safety factor s = [`SAFETY`]
//!    (drag_abs and L/D add the trapezoid's kink error, `drag_kink`);
//! 3. after the probe, where e of every [`DECIDING`] field (lift,
//!    drag_abs, L/D, yaw) is within `step_tol` of its scale
//!    ([`crate::compare::error_scale`]: forces relative to drag_abs, yaw
//!    to drag_abs·R, L/D absolute), that run is the result: its `steps` is
//!    N_f and the estimate is added to each error bar (`*_err`; phi_pp's
//!    and psi_abs_mean's are bounds, see [`estimate`]), a deciding field's
//!    at least the allowance it met ([`at_least_allowed`]: the estimate
//!    decides, the tolerance is what auto guarantees); else (and always
//!    after the probe) the simulation jumps, warm, to the rung the estimate
//!    predicts ([`predict`]: its Richardson part falling as N^−p, its kink
//!    part as N⁻²; at most [`MAX_JUMP`] × N) and is judged again;
//! 4. past the ladder's top the simulation is `not_periodic` (its bars
//!    hold the estimate, which exceeds `step_tol`, and `steps` is the top:
//!    [`ladder_exhausted`] tells it apart);
//! 5. a simulation that diverged at the first rung runs once more from
//!    rest at [`FALLBACK`] (256) (a divergence that is a step-size
//!    artefact is gone there): not ok there, that result is final; ok, it
//!    climbs on from 384 as in steps 3–4, the 256-step run its estimate's
//!    first partner (so that its bars, too, hold the integration error);
//!    one that was not
//!    periodic at the first rung (never settled, or gave up) is final as it
//!    is: a chaotic or quasi-periodic response is not made periodic by
//!    smaller steps (measured: the status counts at 32 steps equal those
//!    at 256 and at 4096 f64 but for one cell in 2 000, BENCHMARKS.md §9).
//!
//! The summary reported is the last rung's, with `steps` its count and
//! `cycles` the total over every rung the simulation ran.
//!
//! The estimate assumes the error falls as N^−p. Classic RK4 is fourth
//! order on smooth problems, but the aerodynamic q = ½ρφ̇|φ̇| has a
//! discontinuous second derivative at stroke reversal (not on a step
//! boundary), |D| and |ψ| kink where they cross 0 and the stop hinge bends
//! sharply: measured against 4096-step f64 runs on the design map, the
//! means' errors fall at order 3.3–3.6 between 32 and 128 steps (median
//! and 90th percentile), so p = 3. Where a coarser rung's error happens to
//! be small (its two parts' errors cancel) one pair under-estimates; the
//! largest over every earlier rung does not (`tests/steps.rs` holds it
//! against a forced oscillator's closed-form orbit along every sequence of
//! rungs the ladder can visit).
//!
//! The ladder runs above the backends: [`run_auto`] takes a function that
//! runs a batch at per-simulation step counts from given start states, so
//! the CPU (f64, f32, SIMD lanes refilling independently, grouped by step
//! count) and the GPU share it.

use crate::backend::{Outcome, Start};
use crate::compare::Scale;
use crate::model::dynamics::State;
use crate::params::{Numerics, Params, Steps};
use crate::summary::{Field, Status, Summary};
use rayon::prelude::*;
use std::sync::OnceLock;

/// The step counts a simulation may take.
pub const LADDER: [u32; 11] = [32, 48, 64, 96, 128, 192, 256, 384, 512, 1024, 2048];

/// The ladder's top.
pub const LADDER_TOP: u32 = LADDER[LADDER.len() - 1];

/// The rung every simulation starts at (from rest or the caller's states).
pub const FIRST: usize = 0;

/// The rung every simulation that was ok at [`FIRST`] runs next (warm).
pub const PROBE: usize = 2;

/// The most cycles the probe averages (`average` if that is fewer): its
/// summary is only a partner for the estimate of the rungs after it, never
/// an ok result (an estimate that meets `step_tol` there still climbs, to
/// the next rung), so its window need not be `average`'s. Measured: on the
/// design map this takes auto's work from 0.635 to 0.605 of `--steps
/// 256`'s, with the same cells within their bars (BENCHMARKS.md §9).
pub const PROBE_AVERAGE: u32 = 2;

/// The largest ratio between a rung and the one before it that a
/// simulation jumps (see [`predict`]): 4, so that the probe at 64 reaches
/// 256 (at 3, when the kink term still counted on every wing and most of
/// the design map met `step_tol` only at 256, wings stopped at 192 first
/// and 43 % of them climbed again; now most meet it at 128–192).
pub const MAX_JUMP: f64 = 4.0;

/// The rung a simulation that diverged at [`FIRST`] reruns at, from rest.
pub const FALLBACK: usize = 6;

/// The order of convergence the Richardson estimate assumes (see the module docs).
pub const ORDER: f64 = 3.0;

/// The safety factor on the Richardson difference: the error at N is not
/// a smooth function of N (n₁ = round(κN) changes the two parts' step
/// ratio, and their errors partly cancel by different amounts), and the
/// order p is measured, not known.
pub const SAFETY: f64 = 2.0;

/// The summary fields whose integration error is estimated: those with an
/// error bar, and the bar.
pub fn estimated_fields() -> impl Iterator<Item = (&'static str, &'static str)> {
    Summary::FIELDS
        .iter()
        .filter_map(|f| f.error.map(|e| (f.name, e)))
}

/// The fields whose estimate decides the step count: the smooth cycle
/// means (and their ratio). phi_pp, an extremum of step-start samples,
/// and psi_abs_mean, a mean of |ψ| (kinked where ψ crosses 0), converge
/// irregularly in N (where the samples fall against the peak or the
/// crossing), so a Richardson difference neither bounds nor predicts them:
/// their bars get a bound instead ([`estimate`]) and do not drive the
/// choice (measured: at 256 steps phi_pp is off by ~1e-5 of itself).
pub const DECIDING: [&str; 4] = ["lift", "drag_abs", "lift_to_drag", "yaw"];

/// The integration-error estimate of `fine` (at `n_fine` steps) of a
/// drive with split `kappa` from every earlier run of the same simulation
/// (`history`: step count and summary), per field of [`estimated_fields`],
/// in the field's unit: [`richardson_from`] for the smooth means; for
/// phi_pp that plus the sampling bound of its extrema, phi_pp·Δθ²/4 with
/// Δθ the larger phase step (a peak A·cos θ between two samples is missed
/// by at most A·(Δθ/2)²/2 at either end; twice that, as the stroke is not
/// a pure cosine); for psi_abs_mean the largest whole difference
/// |fine − coarse| (not divided by r^p − 1) times [`SAFETY`] (its error is
/// mostly the trapezoid's at the zeros of ψ, where |ψ| kinks: O(N⁻²) times
/// s(1 − s), s where the zero falls in its step, so a coarser rung's can
/// be close to the fine one's; measured: without the factor one random
/// cell in 944 was outside its bar, BENCHMARKS.md §9); for drag_abs that plus the
/// kink error `drag_kink` of the fine run (the trapezoid's leading error on
/// |D| at the zeros of D: O(N⁻²) with a factor that depends on where the
/// zero falls, which no Richardson difference follows), and for
/// lift_to_drag that plus the same error relative to drag_abs.
pub fn estimate(fine: &Summary, n_fine: u32, history: &[(u32, Summary)], kappa: f64) -> Vec<f64> {
    let n1 = crate::model::drive::first_part_steps(kappa, n_fine);
    let dtheta = std::f64::consts::PI / n1.min(n_fine - n1) as f64;
    table()
        .iter()
        .map(|e| {
            let get = e.value.get;
            let f = get(fine);
            let past = history.iter().map(|(n, c)| (*n, get(c)));
            match e.form {
                Form::PhiPp => richardson_from(f, n_fine, past) + f.abs() * dtheta * dtheta / 4.0,
                Form::PsiAbs => SAFETY * past.map(|(_, c)| (f - c).abs()).fold(0.0, f64::max),
                Form::Mean => richardson_from(f, n_fine, past) + e.kink.part(fine),
            }
        })
        .collect()
}

/// One field of [`estimated_fields`] as the ladder reads it, resolved once
/// from the names (the ladder judges every simulation at every rung; by
/// name, the look-ups took a tenth of an auto sweep's CPU time).
struct Estimated {
    value: &'static Field,
    bar: &'static Field,
    form: Form,
    kink: Kink,
    /// One of [`DECIDING`].
    deciding: bool,
    scale: Scale,
}

/// How a field's estimate is formed ([`estimate`]).
#[derive(Clone, Copy)]
enum Form {
    /// A smooth mean: [`richardson_from`] (and its [`Kink`] part).
    Mean,
    /// phi_pp: that plus the sampling bound of its extrema.
    PhiPp,
    /// psi_abs_mean: the largest whole difference × [`SAFETY`].
    PsiAbs,
}

/// The kink error of a field, in its unit (a part of its [`estimate`]):
/// `drag_kink` for drag_abs, the same relative to drag_abs for
/// lift_to_drag, none for the other fields.
#[derive(Clone, Copy)]
enum Kink {
    None,
    Drag,
    LiftToDrag,
}

impl Kink {
    fn of(name: &str) -> Kink {
        match name {
            "drag_abs" => Kink::Drag,
            "lift_to_drag" => Kink::LiftToDrag,
            _ => Kink::None,
        }
    }

    fn part(self, s: &Summary) -> f64 {
        match self {
            Kink::Drag => s.drag_kink,
            Kink::LiftToDrag => s.lift_to_drag.abs() * s.drag_kink / s.drag_abs.abs(),
            Kink::None => 0.0,
        }
    }
}

/// The [`Estimated`] of every field of [`estimated_fields`], in its order.
fn table() -> &'static [Estimated] {
    static TABLE: OnceLock<Vec<Estimated>> = OnceLock::new();
    TABLE.get_or_init(|| {
        estimated_fields()
            .map(|(name, bar)| Estimated {
                value: Summary::field(name).expect("an estimated field is a summary field"),
                bar: Summary::field(bar).expect("its bar is a summary field"),
                form: match name {
                    "phi_pp" => Form::PhiPp,
                    "psi_abs_mean" => Form::PsiAbs,
                    _ => Form::Mean,
                },
                kink: Kink::of(name),
                deciding: DECIDING.contains(&name),
                scale: Scale::of(name),
            })
            .collect()
    })
}

/// The integration error of a value computed at `n_fine` steps per cycle
/// from the same value at coarser counts (`history`: count and value), the
/// largest [`richardson`] over them. One pair alone is no bound where the
/// coarser run's error happens to be small (the two parts' errors cancel
/// at that N: |fine − coarse| is then about the fine error itself, and
/// dividing by r^p − 1 under-estimates it); the largest over every earlier
/// rung is, unless each of them is such a case.
pub fn richardson_from(
    fine: f64,
    n_fine: u32,
    history: impl IntoIterator<Item = (u32, f64)>,
) -> f64 {
    history
        .into_iter()
        .map(|(n, c)| richardson(fine, c, n_fine, n))
        .fold(0.0, f64::max)
}

/// The integration error of a value computed at `n_fine` steps per cycle,
/// from the same value at `n_coarse` (< `n_fine`): |fine − coarse| /
/// (r^p − 1) × [`SAFETY`], r = n_fine/n_coarse, p = [`ORDER`].
pub fn richardson(fine: f64, coarse: f64, n_fine: u32, n_coarse: u32) -> f64 {
    SAFETY * (fine - coarse).abs() / gain_minus_one(n_fine, n_coarse)
}

/// (n_fine/n_coarse)^p − 1 of [`richardson`], p = [`ORDER`]: from a table
/// for two rungs of the [`LADDER`] (a `powf` per field and earlier rung
/// was a hundredth of an auto sweep's CPU time), the same number.
fn gain_minus_one(n_fine: u32, n_coarse: u32) -> f64 {
    let of = |n_fine: u32, n_coarse: u32| (n_fine as f64 / n_coarse as f64).powf(ORDER) - 1.0;
    static TABLE: OnceLock<[[f64; LADDER.len()]; LADDER.len()]> = OnceLock::new();
    let rung = |n: u32| LADDER.iter().position(|&r| r == n);
    match (rung(n_fine), rung(n_coarse)) {
        (Some(f), Some(c)) => TABLE.get_or_init(|| {
            std::array::from_fn(|f| std::array::from_fn(|c| of(LADDER[f], LADDER[c])))
        })[f][c],
        _ => of(n_fine, n_coarse),
    }
}

/// What `step_tol` = `tol` allows field `e` of `s` (span in mm): `tol`
/// of its scale ([`crate::compare::error_scale`]).
fn allowance(e: &Estimated, s: &Summary, span: f64, tol: f64) -> f64 {
    tol * e.scale.value(s, span)
}

/// Whether the estimate of every [`DECIDING`] field is within its
/// [`allowance`].
pub fn meets(est: &[f64], s: &Summary, span: f64, tol: f64) -> bool {
    table()
        .iter()
        .zip(est)
        .filter(|(e, _)| e.deciding)
        .all(|(e, &x)| x <= allowance(e, s, span, tol))
}

/// The integration error an ok result's bars hold: `est`, with each
/// [`DECIDING`] field's at least its [`allowance`] (which the estimate
/// met). The estimate decides the step count, but it is no bound: the
/// error of a mean at N steps is not a smooth function of N (module
/// docs), and where two rungs' errors happen to be alike their difference
/// is small. Measured on the design map and on `validate`'s random domain
/// in f64 (BENCHMARKS.md §9): the estimate alone left 4 and 3 cells of
/// about 1000 each with yaw outside its bar (by up to 1.6×), while every
/// ok cell's error was within its allowance.
pub fn at_least_allowed(est: &[f64], s: &Summary, span: f64, tol: f64) -> Vec<f64> {
    table()
        .iter()
        .zip(est)
        .map(|(e, &x)| match e.deciding {
            true => x.max(allowance(e, s, span, tol)),
            false => x,
        })
        .collect()
}

/// `s` with `est` added to its error bars and `steps` set.
fn with_estimate(mut s: Summary, est: &[f64], steps: u32) -> Summary {
    for (e, &x) in table().iter().zip(est) {
        let v = (e.bar.get)(&s) + x;
        (e.bar.set)(&mut s, v);
    }
    s.steps = steps as f64;
    s
}

/// A not_periodic summary whose `steps` is the ladder's top and whose
/// periodicity passed: the integration error did not meet `step_tol`
/// within the ladder (the reason `simulate` gives).
pub fn ladder_exhausted(s: &Summary, num: &Numerics) -> bool {
    num.steps == Steps::Auto
        && s.status == Status::NotPeriodic
        && s.steps == LADDER_TOP as f64
        && s.periodicity <= num.periodic_tol
        && s.period != 0.0
}

/// Run `params` with `num.steps` (auto or fixed), simulation i from the
/// cycle-start state `init[i]` (`init` empty: every one from rest): a
/// fixed count is one call of `run`, exactly as before (`steps` set); auto
/// walks the ladder (module docs), its first rung and fallback from `init`.
/// `run(params, init, steps, num)` runs simulation i of `params` at
/// `steps[i]` steps per cycle (one call may mix rungs) from the [`Start`]
/// `init[i]` (`init` empty: every one from rest; a warm rung's inherits
/// the contraction of the rung before it), with the other
/// numerics of `num` (whose `steps` is the largest of `steps`, fixed), and
/// returns each one's [`Outcome`] in order; so does `run_auto` (the states
/// of the run reported).
pub fn run_auto<E>(
    params: &[Params],
    init: &[State<f64>],
    num: &Numerics,
    mut run: impl FnMut(&[Params], &[Start], &[u32], &Numerics) -> Result<Vec<Outcome>, E>,
) -> Result<Vec<Outcome>, E> {
    assert!(init.is_empty() || init.len() == params.len());
    let init: Vec<Start> = init.iter().map(|&y| y.into()).collect();
    let init = &init[..];
    if num.steps != Steps::Auto {
        let n = num.steps.most();
        let mut out = run(params, init, &vec![n; params.len()], num)?;
        for o in &mut out {
            o.summary.steps = n as f64;
        }
        return Ok(out);
    }
    let mut out: Vec<Outcome> = vec![Outcome::none(); params.len()];
    let all: Vec<usize> = (0..params.len()).collect();
    let first = run_round(params, &all, init, &vec![FIRST; all.len()], num, &mut run)?;
    let (mut climbing, mut fallback, mut fallback_cycles) = (Vec::new(), Vec::new(), Vec::new());
    for (i, o) in first.into_iter().enumerate() {
        match o.summary.status {
            Status::Ok => climbing.push(Climb::new(i, FIRST, o.summary.cycles, &o)),
            Status::Diverged => {
                fallback.push(i);
                fallback_cycles.push(o.summary.cycles);
            }
            // Not periodic (never settled, or gave up) at the first rung:
            // final. Smaller steps do not make a chaotic or quasi-periodic
            // response periodic (module docs).
            _ => {
                out[i] = Outcome {
                    summary: with_estimate(o.summary, &[], LADDER[FIRST]),
                    ..o
                }
            }
        }
    }
    climb(params, climbing, PROBE, true, num, &mut run, &mut out)?;
    if !fallback.is_empty() {
        let ys: Vec<Start> = fallback
            .iter()
            .filter_map(|&i| init.get(i))
            .copied()
            .collect();
        let rungs = vec![FALLBACK; fallback.len()];
        let rerun = run_round(params, &fallback, &ys, &rungs, num, &mut run)?;
        let mut climbing = Vec::new();
        for ((&i, o), before) in fallback.iter().zip(rerun).zip(fallback_cycles) {
            let cycles = before + o.summary.cycles;
            if o.summary.status == Status::Ok {
                climbing.push(Climb::new(i, FALLBACK, cycles, &o));
            } else {
                let mut summary = with_estimate(o.summary, &[], LADDER[FALLBACK]);
                summary.cycles = cycles;
                out[i] = Outcome { summary, ..o };
            }
        }
        // Ok at the fallback: its run is the first partner of the
        // estimate, which the next rung's run is judged by.
        climb(
            params,
            climbing,
            FALLBACK + 1,
            false,
            num,
            &mut run,
            &mut out,
        )?;
    }
    Ok(out)
}

/// Run the `climbing` simulations up the ladder (module docs, steps 2–4),
/// each next at `first` (then at the rung its estimate predicts) until
/// judged final, into `out`. With `probing`, the run at `first` is the
/// probe (its window at most [`PROBE_AVERAGE`] cycles, never a result).
fn climb<E>(
    params: &[Params],
    mut climbing: Vec<Climb>,
    first: usize,
    mut probing: bool,
    num: &Numerics,
    run: &mut impl FnMut(&[Params], &[Start], &[u32], &Numerics) -> Result<Vec<Outcome>, E>,
    out: &mut [Outcome],
) -> Result<(), E> {
    let mut next: Vec<usize> = vec![first; climbing.len()];
    while !climbing.is_empty() {
        let order = longest_first(&climbing);
        let idx: Vec<usize> = order.iter().map(|&j| climbing[j].i).collect();
        let starts: Vec<Start> = order.iter().map(|&j| climbing[j].start).collect();
        let rungs: Vec<usize> = order.iter().map(|&j| next[j]).collect();
        let round_num = Numerics {
            average: if probing {
                num.average.min(PROBE_AVERAGE)
            } else {
                num.average
            },
            ..*num
        };
        let fine = back_in_order(
            run_round(params, &idx, &starts, &rungs, &round_num, run)?,
            &order,
        );
        // Judged in parallel: a few microseconds a simulation, which in
        // turn took 8 % of auto's wall time on the design map.
        let judged: Vec<Judged> = climbing
            .into_par_iter()
            .zip(fine)
            .zip(next)
            .map(|((c, f), rung)| {
                let p = &params[c.i];
                judge(c, f, rung, p, num, probing)
            })
            .collect();
        let (mut still, mut rungs) = (Vec::new(), Vec::new());
        for j in judged {
            match j {
                Judged::Final(i, o) => out[i] = o,
                Judged::Climb(c, rung) => {
                    still.push(c);
                    rungs.push(rung);
                }
            }
        }
        climbing = still;
        next = rungs;
        probing = false;
    }
    Ok(())
}

/// The order in which a round runs `climbing`: by the cycles its last rung
/// took, most first. The batch runners pack a round in the order they are
/// given (within a step count and kernel class), so simulations of like
/// length share a vector and the lanes of one finish together (a lane whose
/// simulation is done and whose vector has none left idles until the
/// vector's last one ends). The results do not depend on the order.
fn longest_first(climbing: &[Climb]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..climbing.len()).collect();
    order.sort_by(|&a, &b| {
        let cycles = |j: usize| climbing[j].last_cycles;
        cycles(b).total_cmp(&cycles(a))
    });
    order
}

/// A round's outcomes `ran` (in `order`, see [`longest_first`]) back in the
/// order of the climbing simulations.
fn back_in_order(ran: Vec<Outcome>, order: &[usize]) -> Vec<Outcome> {
    let mut out = vec![Outcome::none(); ran.len()];
    for (&j, o) in order.iter().zip(ran) {
        out[j] = o;
    }
    out
}

/// What a rung's run made of a climbing simulation: its result (index and
/// outcome), or the climb with the rung it runs next.
enum Judged {
    Final(usize, Outcome),
    Climb(Climb, usize),
}

/// Judge `c`'s run `f` at `rung` (module docs, steps 2–4): the estimate
/// from every earlier rung, then the result (not ok, or the estimate meets
/// `step_tol` after the probe), `not_periodic` past the ladder's top, or
/// the rung [`predict`] gives.
fn judge(
    mut c: Climb,
    f: Outcome,
    rung: usize,
    p: &Params,
    num: &Numerics,
    probing: bool,
) -> Judged {
    let nf = LADDER[rung];
    c.cycles += f.summary.cycles;
    let est = estimate(&f.summary, nf, &c.history, p.kappa);
    let s = &f.summary;
    let done = s.status != Status::Ok || (!probing && meets(&est, s, p.span, num.step_tol));
    if done || rung + 1 == LADDER.len() {
        let bars = match done && s.status == Status::Ok {
            true => at_least_allowed(&est, s, p.span, num.step_tol),
            false => est,
        };
        let mut summary = with_estimate(f.summary, &bars, nf);
        if !done {
            summary.status = Status::NotPeriodic;
        }
        summary.cycles = c.cycles;
        return Judged::Final(c.i, Outcome { summary, ..f });
    }
    let next = predict(rung, &shortfall(&est, s, p.span, num.step_tol));
    c.history.push((nf, f.summary));
    let c = Climb {
        last_cycles: f.summary.cycles,
        start: f.start(),
        ..c
    };
    Judged::Climb(c, next)
}

/// A simulation on its way up the ladder: its index, and what the next
/// rung needs of the runs so far (the record is moved at every round, so
/// it holds the start state and the cycles, not the whole last outcome).
struct Climb {
    i: usize,
    /// Cycles integrated at every rung so far, this one's included.
    cycles: f64,
    /// Cycles the last rung took (the order of the next round, [`longest_first`]).
    last_cycles: f64,
    /// The state the last rung ended in and its contraction: the next
    /// one's start.
    start: Start,
    /// Every rung's count and summary so far, the last one's included
    /// ([`estimate`] takes the largest over them).
    history: Vec<(u32, Summary)>,
}

impl Climb {
    /// Simulation `i`, ok at `rung` with outcome `o` after `cycles` in all.
    fn new(i: usize, rung: usize, cycles: f64, o: &Outcome) -> Climb {
        Climb {
            i,
            cycles,
            last_cycles: o.summary.cycles,
            start: o.start(),
            history: vec![(LADDER[rung], o.summary)],
        }
    }
}

/// Run the simulations `idx` of `params` at the ladder rungs `rungs`, from
/// `init` (empty: from rest; else one start per simulation of `idx`).
fn run_round<E>(
    params: &[Params],
    idx: &[usize],
    init: &[Start],
    rungs: &[usize],
    num: &Numerics,
    run: &mut impl FnMut(&[Params], &[Start], &[u32], &Numerics) -> Result<Vec<Outcome>, E>,
) -> Result<Vec<Outcome>, E> {
    let ps: Vec<Params> = idx.iter().map(|&i| params[i]).collect();
    let steps: Vec<u32> = rungs.iter().map(|&r| LADDER[r]).collect();
    let most = steps.iter().copied().max().unwrap_or(LADDER[FIRST]);
    run(
        &ps,
        init,
        &steps,
        &Numerics {
            steps: Steps::Fixed(most),
            ..*num
        },
    )
}

/// Each [`DECIDING`] field's estimate as a fraction of its allowance
/// `tol`·scale, in two parts: the kink error ([`Kink`], falling as
/// N⁻²) and the rest (the Richardson estimate, falling as N^−[`ORDER`]).
fn shortfall(est: &[f64], s: &Summary, span: f64, tol: f64) -> Vec<(f64, f64)> {
    table()
        .iter()
        .zip(est)
        .filter(|(e, _)| e.deciding)
        .map(|(e, &x)| {
            let allowed = allowance(e, s, span, tol);
            let kink = e.kink.part(s).min(x);
            ((x - kink) / allowed, kink / allowed)
        })
        .collect()
}

/// The rung after `rung` for estimates `parts` (per field: the Richardson
/// part and the kink part, each a fraction of the field's allowance, see
/// [`shortfall`]): with the first falling as N^−[`ORDER`] and the second
/// as N⁻², the smallest rung N' where every field's r·(N/N')^p +
/// k·(N/N')² ≤ 1, at least the next one and at most [`MAX_JUMP`] × N (the
/// estimate of the jumped-to rung extrapolates from N, and the order is
/// only measured, not known).
pub fn predict(rung: usize, parts: &[(f64, f64)]) -> usize {
    let n = LADDER[rung] as f64;
    let meets_at = |m: u32| {
        let f = n / m as f64;
        parts
            .iter()
            .all(|&(r, k)| r * f.powf(ORDER) + k * f * f <= 1.0)
    };
    let cap = n * MAX_JUMP;
    let mut r = rung + 1;
    while r + 1 < LADDER.len() && !meets_at(LADDER[r]) && (LADDER[r + 1] as f64) <= cap {
        r += 1;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::{predict, LADDER, MAX_JUMP, PROBE};

    fn rung(n: u32) -> usize {
        LADDER.iter().position(|&m| m == n).expect("a rung")
    }

    /// From the probe (64): an estimate that meets goes to the next rung;
    /// a Richardson part 5× its allowance needs N' ≥ 64·5^(1/3) ≈ 109
    /// (128), a kink part 5× needs N' ≥ 64·√5 ≈ 143 (192); both parts
    /// together need more than either; and no jump goes past MAX_JUMP × 64.
    #[test]
    fn predict_follows_each_part_at_its_own_order() {
        assert_eq!(LADDER[PROBE], 64);
        assert_eq!(predict(PROBE, &[(0.5, 0.2)]), rung(96));
        assert_eq!(predict(PROBE, &[(5.0, 0.0)]), rung(128));
        assert_eq!(predict(PROBE, &[(0.0, 5.0)]), rung(192));
        assert_eq!(predict(PROBE, &[(5.0, 0.0), (0.0, 5.0)]), rung(192));
        assert_eq!(predict(PROBE, &[(4.0, 4.0)]), rung(192));
        assert_eq!(
            predict(PROBE, &[(1e6, 1e6)]),
            rung((MAX_JUMP * 64.0) as u32)
        );
        // The top: nothing above it.
        assert_eq!(predict(LADDER.len() - 2, &[(1e6, 0.0)]), LADDER.len() - 1);
    }
}
