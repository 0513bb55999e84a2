// flapscape wing kernel: one invocation integrates one simulation of
// MODEL.md (2-DOF stroke + passive pitch, torque-driven, quasi-steady
// aerodynamics) with fixed-step RK4, all invocations in lockstep.
//
// A transcription of the one Rust kernel, src/reference/rk4.rs
// (`integrate`, `summarize`) and src/model/dynamics.rs (`eval`), in the same
// operation order. Host mirrors of the structs
// below live in src/gpu/layout.rs; a test parses this file with naga and
// checks every size and offset against them.
//
// One dispatch advances every running simulation of a chunk by at most
// `job.cycles` cycles; the state between dispatches lives in `states`. A
// simulation that finishes (settled and averaged, capped, or diverged)
// writes its summary and end states, counts itself in `control.finished`
// and idles; the host dispatches until every simulation of the chunk has
// finished. Each simulation runs its own steps per cycle (`SimParams.steps`),
// so one dispatch may hold several counts; a state not yet started holds
// its start in `y` (zeroed by the host: rest; else a warm start).

// Batch-wide settings (host: `Job`).
struct Job {
    // Simulations in this chunk (the guard).
    n: u32,
    // Unused (each simulation's N is `SimParams.steps`).
    _pad0: u32,
    // Cycles each running simulation advances in this dispatch.
    cycles: u32,
    // 1: auto transient (settling test), 0: fixed `transient` cycles.
    auto_transient: u32,
    transient: u32,
    // Auto: the most transient cycles (then not_periodic).
    max_transient: u32,
    // Settling tolerance (twin: Numerics::settle_tol).
    settle_tol: f32,
    // Periodicity threshold (dimensionless).
    periodic_tol: f32,
    // Window length and its first half (cycles) for period k = 1..4
    // (twin: Numerics::window); period 0 (capped) uses k = 1's.
    wins: vec4<f32>,
    halves: vec4<f32>,
}

// Per-simulation constants: the one record every kernel reads
// (host: `model::sim_params::SimParams<f32>`; n1, rigid and steps are exact f32).
struct SimParams {
    h1: f32,            // ms
    h2: f32,            // ms
    dtheta1: f32,       // rad per step, first part
    dtheta2: f32,       // rad per step, second part
    inv_period: f32,    // 1/ms
    mmax: f32,          // µN·m
    kt: f32,            // µN·m/rad
    inertia_stroke: f32,// mg·mm²
    inertia_pitch: f32, // mg·mm²
    inertia_cross: f32, // mg·mm²
    c_s2: f32,          // ½ρS₂
    c_s3: f32,          // ½ρS₃
    c_p2: f32,          // ½ρP₂
    c_q4: f32,          // ½ρ·C_rd·Q₄
    root_offset: f32,   // mm
    k0: f32,            // µN·m/rad
    stop_coef: f32,     // (k₂ − k₀)·w, 0 for a linear hinge
    psi0: f32,          // rad
    inv_width: f32,     // 1/rad
    span: f32,          // mm
    n1: f32,            // steps in the first part (an integer)
    rigid: f32,         // 1: ψ ≡ 0 (1-DOF model), else 0
    // Model options (docs/model-options.md).
    aero: f32,          // 1: Dickinson 1999 fits, 0: the paper's
    cop_moving: f32,    // 1: moving centre of pressure, 0: c/4
    c_cs2: f32,         // ½ρ·c·S₂
    am_v2: f32,         // ρV₂ (mg·mm²), 0 without added mass
    am_v1: f32,         // ρV₁ (mg·mm)
    am_w1: f32,         // ρW₁ (mg·mm²)
    am_w0: f32,         // ρW₀ (mg·mm)
    am_wp: f32,         // ρW_p (mg·mm²)
    steps: f32,         // RK4 steps per cycle N (an integer)
    _pad1: f32,
}

// Sums over one cycle's samples, or over cycles of their means, and
// extrema (twin: rk4::CycleAcc).
struct Acc {
    lift: f32,
    drag_abs: f32,
    yaw_moment: f32,
    power: f32,
    power_aero: f32,
    phi: f32,
    psi_abs: f32,
    phi_max: f32,
    phi_min: f32,
    psi_max: f32,
    drag_kink: f32,
}

// What survives between dispatches (host: `SimState`, which is
// rk4::Track<f32> and the status; twin: rk4::Track). Zeroed at chunk start
// (status 0 = not started). The vec4 come first so the struct has no
// implicit padding (432 bytes).
struct SimState {
    // (φ, ψ, φ̇, ψ̇).
    y: vec4<f32>,
    // Cycle-start states of the last 4 boundaries, newest first.
    hist: array<vec4<f32>, 4>,
    // dist[k − 1][j]: D_k at boundary n − 1 − j.
    dist: array<vec4<f32>, 4>,
    // Signatures (lift, drag_abs, yaw, phi_pp) of the last cycles, newest first.
    sig: array<vec4<f32>, 4>,
    // States at the window's start and middle.
    y_start: vec4<f32>,
    y_mid: vec4<f32>,
    // What settling left of (lift, drag_abs, yaw, phi_pp) (twin: Track::tail).
    tail: vec4<f32>,
    // Sums of cycle means over the window's halves.
    a: Acc,
    b: Acc,
    // 0 transient, 1 averaging.
    mode: f32,
    // Cycles integrated.
    age: f32,
    // Period (cycles), 0 none.
    period: f32,
    win: f32,
    half: f32,
    cnt: f32,
    settle_distance: f32,
    // The smallest D_k at the last give-up mark, and cycles since it.
    mark_d: f32,
    since_mark: f32,
    // D of the last cycle's last sample (twin: Track::drag_end).
    drag_end: f32,
    // The contraction per cycle: inherited by a warm start until the
    // transient ends (0: none), measured then (twin: Track::contraction).
    contraction: f32,
    // Largest and smallest cycle means in the window of (lift, drag_abs,
    // yaw, psi_abs, phi_pp).
    hi: array<f32, 5>,
    lo: array<f32, 5>,
    // 0 not started, 1 running, 2 finished (GPU only).
    status: u32,
}

// The MODEL.md §6 record (host: `SimSummary`, in `Summary::FIELDS` order),
// then the end states a warm start needs (host: `backend::Outcome`).
// Status 0 ok, 1 not_periodic, 2 diverged (then the host reports NaN for
// every field but cycles).
struct SimSummary {
    lift: f32,
    drag_abs: f32,
    lift_to_drag: f32,
    yaw: f32,
    phi_pp: f32,
    phi_mean: f32,
    psi_max: f32,
    psi_abs_mean: f32,
    power: f32,
    power_aero: f32,
    periodicity: f32,
    lift_err: f32,
    drag_abs_err: f32,
    lift_to_drag_err: f32,
    yaw_err: f32,
    phi_pp_err: f32,
    psi_abs_mean_err: f32,
    settle_distance: f32,
    period: f32,
    cycles: f32,
    asymmetry: f32,
    // RK4 steps per cycle (twin: rk4::summarize).
    steps: f32,
    // Kink error of drag_abs (twin: rk4::kink).
    drag_kink: f32,
    status: u32,
    // The state at the end of the last cycle and at its half phase θ = π
    // (arrays, not vec4: no padding after `status`).
    y_end: array<f32, 4>,
    y_half: array<f32, 4>,
    // The settling contraction per cycle (host: `Outcome::contraction`).
    contraction: f32,
}

// Simulations of the chunk that have finished (host: `Control`).
struct Control {
    finished: atomic<u32>,
}

@group(0) @binding(0) var<uniform> job: Job;
@group(0) @binding(1) var<storage, read> params: array<SimParams>;
@group(0) @binding(2) var<storage, read_write> states: array<SimState>;
@group(0) @binding(3) var<storage, read_write> summaries: array<SimSummary>;
@group(0) @binding(4) var<storage, read_write> control: Control;

override WG: u32 = 64u;

// Constants of the model and of settling. Each one is its Rust twin's value
// rounded to f32 (`gpu::layout`'s naga test compares them, name by name,
// with `KERNEL_CONSTANTS`); the status codes are `Status`'s.
const PI: f32 = 3.141592653589793;
const STATUS_DIVERGED: u32 = 2u;
const STARTED: u32 = 1u;
const FINISHED: u32 = 2u;
const NO_HISTORY: f32 = 1e30;
const TINY: f32 = 1e-30;
const UNSET: f32 = 1e30;
const FLOOR: f32 = 7.62939453125e-6;
const ERR_FLOOR: f32 = 3.0517578125e-5;
const Q_MAX: f32 = 0.9;
const MARK: f32 = 32.0;
const GIVE_UP_FROM: f32 = 64.0;
const PERIOD_SPLIT: f32 = 1e-3;
// The paper's fits: C_D = CD_MEAN + CD_AMP cos 2ψ, s·C_L = 2·CL_AMP sin ψ cos ψ.
const CD_MEAN: f32 = 1.9;
const CD_AMP: f32 = 1.5;
const CL_AMP2: f32 = 3.6;
// Dickinson 1999 (twin: aero::DK_CL0 and its neighbours), α and phases in degrees.
const DK_CL0: f32 = 0.225;
const DK_CL_AMP: f32 = 1.58;
const DK_CL_FREQ: f32 = 2.13;
const DK_CL_PHASE: f32 = 7.2;
const DK_CD0: f32 = 1.92;
const DK_CD_AMP: f32 = 1.55;
const DK_CD_FREQ: f32 = 2.04;
const DK_CD_PHASE: f32 = 9.82;
const DEG: f32 = 57.29577951308232;
const RAD: f32 = 0.017453292519943295;
// Whitney & Wood's centre of pressure (twin: aero::COP_SLOPE, COP_OFFSET).
const COP_SLOPE: f32 = 0.26101410667070835;
const COP_OFFSET: f32 = 0.05;
// The stop's softplus pair: the exps' argument floor (twin: hinge::exp_floor at f32's ε).
const STOP_EXP_FLOOR: f32 = 18.0;

// Right-hand side and loads at one state (twin: dynamics::eval).
struct Eval {
    dy: vec4<f32>,
    lift: f32,
    drag: f32,
    yaw_moment: f32,
    power: f32,
    power_aero: f32,
}

// E² = e^−2ψ₀/w, the softplus pair's constant, once per invocation (twin:
// hinge::StopPair::new).
fn stop_e2(p: SimParams) -> f32 {
    let e = exp(max(-(p.psi0 * p.inv_width), -STOP_EXP_FLOOR));
    return e * e;
}

// softplus(u) − softplus(v) at u = (|ψ| − ψ₀)/w, v = (−|ψ| − ψ₀)/w, signed
// with ψ: one exp, one division, one log (twin: hinge::torque, which
// derives it).
fn stop_pair(p: SimParams, e2: f32, psi: f32) -> f32 {
    let u = (abs(psi) - p.psi0) * p.inv_width;
    let e = exp(max(-abs(u), -STOP_EXP_FLOOR));
    let beyond = 0.0 <= u;
    let num = select(e * e - e2, e * (1.0 - e2), beyond);
    let den = select(e + e2, e * e2 + 1.0, beyond);
    let d = max(u, 0.0) + log(1.0 + num / den);
    return select(d, -d, psi < 0.0);
}

fn eval(p: SimParams, e2: f32, y: vec4<f32>, m_act: f32) -> Eval {
    let phi = y.x;
    let psi = y.y;
    let dphi = y.z;
    let dpsi = y.w;
    let sp = sin(psi);
    let cp = cos(psi);
    // The paper's coefficients (twin: aero::paper).
    let cos2 = cp * cp - sp * sp;
    var cd = CD_MEAN + CD_AMP * cos2;
    var cl_signed = CL_AMP2 * sp * cp;
    var cn = cl_signed * sp + cd * cp;
    let s = select(1.0, -1.0, dphi < 0.0);
    if (p.aero != 0.0) {
        // Dickinson 1999 (twin: aero::dickinson).
        let alpha_deg = (0.5 * PI - s * psi) * DEG;
        let cl = DK_CL0 + DK_CL_AMP * sin((DK_CL_FREQ * alpha_deg - DK_CL_PHASE) * RAD);
        cd = DK_CD0 - DK_CD_AMP * cos((DK_CD_FREQ * alpha_deg - DK_CD_PHASE) * RAD);
        cn = cl * s * sp + cd * cp;
        cl_signed = s * cl;
    }
    // ½ρP₂, or x̂_cp(α)·½ρ·c·S₂ (twin: aero::cop_moving).
    var c_p2 = p.c_p2;
    if (p.cop_moving != 0.0) {
        c_p2 = (abs(-s * psi + 0.5 * PI) * COP_SLOPE + COP_OFFSET) * p.c_cs2;
    }
    let q = dphi * abs(dphi);
    let drag_torque = q * cd * p.c_s3;
    let q_phi = m_act - p.kt * phi - drag_torque;
    let pitch_moment = q * cn * c_p2 - p.c_q4 * dpsi * abs(dpsi);
    // Hinge (twin: hinge::torque).
    var tau = p.k0 * psi;
    if (p.stop_coef != 0.0) {
        tau += p.stop_coef * stop_pair(p, e2, psi);
    }
    let q_psi = -tau + pitch_moment;
    let ip_sc = p.inertia_pitch * sp * cp;
    var r1 = q_phi - 2.0 * ip_sc * dphi * dpsi - p.inertia_cross * sp * dpsi * dpsi;
    var r2 = q_psi + ip_sc * dphi * dphi;
    var j = p.inertia_stroke + p.inertia_pitch * sp * sp;
    var ic = p.inertia_cross;
    var ip = p.inertia_pitch;
    let added_mass = p.am_v2 != 0.0;
    if (added_mass) {
        // Thin-plate added mass (twin: dynamics::added_mass_matrix).
        let dphi_dpsi = dphi * dpsi;
        r1 = p.am_v2 * sp * cp * dphi_dpsi + r1;
        r2 = -(p.am_w1 * sp) * dphi_dpsi + r2;
        j = p.am_v2 * cp * cp + j;
        ic = ic + p.am_w1;
        ip = ip + p.am_wp;
    }
    let icc = ic * cp;
    let inv_det = 1.0 / (j * ip - icc * icc);
    let ddphi_2dof = (ip * r1 + icc * r2) * inv_det;
    let ddpsi_2dof = (icc * r1 + j * r2) * inv_det;
    let rigid = p.rigid != 0.0;
    let ddphi = select(ddphi_2dof, r1 / j, rigid);
    let ddpsi = select(ddpsi_2dof, 0.0, rigid);
    var lift = q * cl_signed * p.c_s2;
    var drag = q * cd * p.c_s2;
    var stroke_moment = drag_torque;
    if (added_mass) {
        // The added-mass loads (twin: dynamics::eval).
        let a_s = ddphi * cp - dphi * dpsi * sp;
        let force = p.am_v1 * a_s - p.am_w0 * ddpsi;
        let moment = p.am_v2 * a_s - p.am_w1 * ddpsi;
        lift = sp * force + lift;
        drag = cp * force + drag;
        stroke_moment = cp * moment + drag_torque;
    }
    var yaw_moment = stroke_moment;
    if (p.root_offset != 0.0) {
        yaw_moment = stroke_moment + p.root_offset * cos(phi) * drag;
    }
    var e: Eval;
    e.dy = vec4<f32>(dphi, dpsi, ddphi, ddpsi);
    e.lift = lift;
    e.drag = drag;
    e.yaw_moment = yaw_moment;
    e.power = m_act * dphi;
    e.power_aero = -drag_torque * dphi + pitch_moment * dpsi;
    return e;
}

// Finite without trusting NaN comparisons (WGSL may assume no NaN).
fn finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

// Twin: rk4::periodicity.
fn periodicity(prev: vec4<f32>, last: vec4<f32>, span: f32) -> f32 {
    let tiny = TINY;
    let d = max(abs(last.y), tiny);
    let r_lift = abs(last.x - prev.x) / max(abs(last.x), d);
    let r_drag = abs(last.y - prev.y) / d;
    let r_yaw = abs(last.z - prev.z) / (d * span);
    let r_phi = abs(last.w - prev.w) / max(abs(last.w), tiny);
    return max(max(r_lift, r_drag), max(r_yaw, r_phi));
}

// Twin: settle::distance.
fn distance(a: vec4<f32>, b: vec4<f32>, inv_omega: f32) -> f32 {
    let d0 = abs(a.x - b.x);
    let d1 = abs(a.y - b.y);
    let d2 = abs(a.z - b.z) * inv_omega;
    let d3 = abs(a.w - b.w) * inv_omega;
    return max(max(d0, d1), max(d2, d3));
}

// Distance of `y0` from the half-period symmetry: `y0` against the negated
// state half a period later (twin: settle::asymmetry).
fn asymmetry(y0: vec4<f32>, y_half: vec4<f32>, inv_omega: f32) -> f32 {
    return distance(y0, -y_half, inv_omega);
}

struct Check {
    settled: bool,
    period: f32,
    distance: f32,
    gain: f32,
}

// Twin: settle::check.
fn settle_check(d: vec4<f32>, back: vec4<f32>, tol: f32) -> Check {
    var c: Check;
    c.settled = false;
    c.period = 0.0;
    var dist = NO_HISTORY;
    var least = NO_HISTORY;
    c.gain = 0.0;
    // Which k may be a period (twin: settle::PERIOD_SPLIT).
    let apart1 = PERIOD_SPLIT < d.x;
    let apart = vec4<bool>(true, apart1, apart1, apart1 && PERIOD_SPLIT < d.y);
    for (var kk = 0; kk < 4; kk++) {
        let k = 3 - kk;
        let dk = d[k];
        let q = dk / max(back[k], TINY);
        let contracting = back[k] < NO_HISTORY && q < 1.0;
        let g = select(0.0, q / (1.0 - q), contracting);
        let tail = select(NO_HISTORY, dk * g, contracting);
        let fits = ((dk <= tol && tail <= tol) || dk <= FLOOR) && apart[k];
        c.settled = c.settled || fits;
        c.period = select(c.period, f32(k + 1), fits);
        dist = select(dist, dk, fits);
        c.gain = select(c.gain, g, fits);
        least = min(least, dk);
    }
    c.distance = select(least, dist, c.settled);
    return c;
}

// Twin: settle::hopeless.
fn hopeless(d: f32, d_mark: f32, age: f32, cap: f32, tol: f32) -> bool {
    let r = d / max(d_mark, TINY);
    let marks_left = (cap - age) / MARK;
    var reach = d;
    let marks = u32(ceil(cap / MARK));
    for (var j = 0u; j < marks; j++) {
        reach = select(reach, reach * r, f32(j) < marks_left);
    }
    return d_mark < NO_HISTORY && tol < reach;
}

// Twin: settle::error_gain: (window gain, round-off gain).
fn error_gain(late: f32, early: f32) -> vec2<f32> {
    let q = min(late / max(early, TINY), Q_MAX);
    let inv = 1.0 / (1.0 - q);
    return vec2<f32>((1.0 + q) * inv, inv);
}

// Twin: settle::error_bar.
fn error_bar(a: f32, b: f32, gain: vec2<f32>, spread: f32, scale: f32) -> f32 {
    return max(abs(b - a) * gain.x, spread) + ERR_FLOOR * abs(scale) * gain.y;
}

// The trapezoid's error on ∫|D| over a step whose end samples a, b do not
// have one sign, over the step's length (twin: rk4::kink).
fn kink(a: f32, b: f32) -> f32 {
    let x = abs(a);
    let y = abs(b);
    let sum = x + y;
    let e = abs(x * y / max(sum, TINY) - (1.0 / 6.0) * sum);
    // A zero on a sample counts once, on the step that ends there.
    return select(0.0, e, a * b < 0.0 || b == 0.0);
}

fn acc_new() -> Acc {
    var a: Acc;
    a.lift = 0.0;
    a.drag_abs = 0.0;
    a.yaw_moment = 0.0;
    a.power = 0.0;
    a.power_aero = 0.0;
    a.phi = 0.0;
    a.psi_abs = 0.0;
    a.phi_max = -UNSET;
    a.phi_min = UNSET;
    a.psi_max = 0.0;
    a.drag_kink = 0.0;
    return a;
}

// Twin: CycleAcc::add (in the lanes that add).
fn acc_add(s: Acc, c: Acc) -> Acc {
    var o = s;
    o.lift = s.lift + c.lift;
    o.drag_abs = s.drag_abs + c.drag_abs;
    o.yaw_moment = s.yaw_moment + c.yaw_moment;
    o.power = s.power + c.power;
    o.power_aero = s.power_aero + c.power_aero;
    o.phi = s.phi + c.phi;
    o.psi_abs = s.psi_abs + c.psi_abs;
    o.phi_max = max(s.phi_max, c.phi_max);
    o.phi_min = min(s.phi_min, c.phi_min);
    o.psi_max = max(s.psi_max, c.psi_max);
    o.drag_kink = s.drag_kink + c.drag_kink;
    return o;
}

// A simulation before its first cycle, from the cycle-start state `y0`
// with the inherited contraction `q0` (0: rest, none; twin: Track::start,
// and Track::warm for its state, boundary 0, window start and contraction).
fn fresh_state(y0: vec4<f32>, q0: f32) -> SimState {
    var s: SimState;
    let none = vec4<f32>(NO_HISTORY);
    s.y = y0;
    s.hist[0] = y0;
    for (var k = 1; k < 4; k++) {
        s.hist[k] = none;
    }
    for (var k = 0; k < 4; k++) {
        s.dist[k] = none;
        s.sig[k] = vec4<f32>(0.0);
    }
    let averaging = job.auto_transient == 0u && job.transient == 0u;
    s.mode = select(0.0, 1.0, averaging);
    s.age = 0.0;
    s.period = select(0.0, 1.0, averaging);
    s.win = job.wins.x;
    s.half = job.halves.x;
    s.cnt = 0.0;
    s.y_start = y0;
    s.y_mid = y0;
    s.tail = vec4<f32>(0.0);
    s.a = acc_new();
    s.b = acc_new();
    s.settle_distance = 0.0;
    s.status = STARTED;
    s.mark_d = NO_HISTORY;
    s.since_mark = 0.0;
    s.drag_end = 0.0;
    s.contraction = q0;
    for (var k = 0; k < 5; k++) {
        s.hi[k] = -UNSET;
        s.lo[k] = UNSET;
    }
    return s;
}

// The signature one period (1 where `period` is 0) before the cycle just
// completed (twin: Track::period_back).
fn period_back(sig: array<vec4<f32>, 4>, period: f32) -> vec4<f32> {
    var back = sig[0];
    for (var k = 1; k < 4; k++) {
        back = select(back, sig[k], period == f32(k + 1));
    }
    return back;
}

// The summary (twin: rk4::summarize).
fn summarize(s: SimState, sig_now: vec4<f32>, y_half: vec4<f32>, dead: bool, p: SimParams) -> SimSummary {
    let a = s.a;
    let b = s.b;
    let inv_w = 1.0 / s.win;
    let inv_a = 1.0 / s.half;
    let inv_b = 1.0 / (s.win - s.half);
    var out: SimSummary;
    out.lift = (a.lift + b.lift) * inv_w;
    out.drag_abs = (a.drag_abs + b.drag_abs) * inv_w;
    out.lift_to_drag = out.lift / out.drag_abs;
    out.yaw = 2.0 * (a.yaw_moment + b.yaw_moment) * inv_w;
    out.phi_pp = max(a.phi_max, b.phi_max) - min(a.phi_min, b.phi_min);
    out.psi_abs_mean = (a.psi_abs + b.psi_abs) * inv_w;
    let inv_omega = 1.0 / (2.0 * PI * p.inv_period);
    let gain = error_gain(distance(s.y, s.y_mid, inv_omega), distance(s.y_mid, s.y_start, inv_omega));
    // The spread of cycle means counts where the period is 1 (or none).
    // ...and what settling left of the signature fields counts always.
    let tail = array<f32, 5>(s.tail.x, s.tail.y, s.tail.z, 0.0, s.tail.w);
    var spread: array<f32, 5>;
    for (var k = 0; k < 5; k++) {
        spread[k] = max(select(0.0, s.hi[k] - s.lo[k], s.period < 1.5), tail[k]);
    }
    out.lift_err = error_bar(a.lift * inv_a, b.lift * inv_b, gain, spread[0], max(abs(out.lift), out.drag_abs));
    out.drag_abs_err = error_bar(a.drag_abs * inv_a, b.drag_abs * inv_b, gain, spread[1], out.drag_abs);
    out.yaw_err = error_bar(2.0 * a.yaw_moment * inv_a, 2.0 * b.yaw_moment * inv_b, gain, spread[2], out.drag_abs * p.span);
    out.lift_to_drag_err = (abs(out.lift_to_drag) * out.drag_abs_err + out.lift_err) / out.drag_abs;
    out.phi_pp_err = error_bar(a.phi_max - a.phi_min, b.phi_max - b.phi_min, gain, spread[4], out.phi_pp);
    out.psi_abs_mean_err = error_bar(a.psi_abs * inv_a, b.psi_abs * inv_b, gain, spread[3], out.psi_abs_mean);
    let per = periodicity(period_back(s.sig, s.period), sig_now, p.span);
    out.phi_mean = (a.phi + b.phi) * inv_w;
    out.psi_max = max(a.psi_max, b.psi_max);
    out.power = (a.power + b.power) * inv_w;
    out.power_aero = (a.power_aero + b.power_aero) * inv_w;
    out.periodicity = per;
    out.settle_distance = s.settle_distance;
    // The last cycle's start (not yet pushed) against its half phase.
    out.asymmetry = asymmetry(s.hist[0], y_half, inv_omega);
    out.period = s.period;
    out.cycles = s.age;
    out.steps = p.steps;
    out.drag_kink = (a.drag_kink + b.drag_kink) * inv_w;
    out.status = select(1u, 0u, per <= job.periodic_tol && s.period != 0.0);
    // A summary with a non-finite field is never ok (every field, in
    // `Summary::FIELDS` order; twin: rk4::summarize).
    let fin = finite(out.lift) && finite(out.drag_abs) && finite(out.lift_to_drag)
        && finite(out.yaw) && finite(out.phi_pp) && finite(out.phi_mean)
        && finite(out.psi_max) && finite(out.psi_abs_mean) && finite(out.power)
        && finite(out.power_aero) && finite(out.periodicity) && finite(out.lift_err)
        && finite(out.drag_abs_err) && finite(out.lift_to_drag_err) && finite(out.yaw_err)
        && finite(out.phi_pp_err) && finite(out.psi_abs_mean_err) && finite(out.settle_distance)
        && finite(out.asymmetry) && finite(out.period) && finite(out.cycles) && finite(out.steps)
        && finite(out.drag_kink);
    if (dead || !fin) {
        out.status = STATUS_DIVERGED;
    }
    return out;
}

// What a cycle boundary hands back to `main` (twin: rk4::Boundary).
struct Boundary {
    sig_now: vec4<f32>,
    finish: bool,
    d: vec4<f32>,
}

// The cycle boundary after a cycle whose sums are `acc` (`s.y` is the state
// at its end): window halves and spread, settling and the give-up marks,
// and where the transient ends the period, window and tail
// (twin: rk4::Track::boundary, statement by statement).
fn boundary(s: ptr<function, SimState>, acc: Acc, dead: bool, p: SimParams) -> Boundary {
    let y = s.y;
    let ip = p.inv_period;
    var cyc = acc;
    cyc.lift = acc.lift * ip;
    cyc.drag_abs = acc.drag_abs * ip;
    cyc.yaw_moment = acc.yaw_moment * ip;
    cyc.power = acc.power * ip;
    cyc.power_aero = acc.power_aero * ip;
    cyc.phi = acc.phi * ip;
    cyc.psi_abs = acc.psi_abs * ip;
    cyc.drag_kink = acc.drag_kink * ip;
    let sig_now = vec4<f32>(cyc.lift, cyc.drag_abs, 2.0 * cyc.yaw_moment, cyc.phi_max - cyc.phi_min);
    let avg = s.mode == 1.0 && !dead;
    if (avg) {
        let v = array<f32, 5>(cyc.lift, cyc.drag_abs, sig_now.z, cyc.psi_abs, sig_now.w);
        for (var k = 0; k < 5; k++) {
            s.hi[k] = max(s.hi[k], v[k]);
            s.lo[k] = min(s.lo[k], v[k]);
        }
        if (s.cnt < s.half) {
            s.a = acc_add(s.a, cyc);
        } else {
            s.b = acc_add(s.b, cyc);
        }
        s.cnt += 1.0;
        if (s.cnt == s.half) {
            s.y_mid = y;
        }
        // The tail of a transient that ended on an inherited contraction,
        // from the window's first cycle (twin: Track::boundary).
        if (s.tail.x < 0.0) {
            s.tail = abs(sig_now - s.sig[0]) * (s.contraction / (1.0 - s.contraction));
        }
    }
    s.age += 1.0;
    let finish = (avg && s.cnt >= s.win) || dead;

    let transient = s.mode == 0.0 && !dead;
    let inv_omega = 1.0 / (2.0 * PI * p.inv_period);
    var d = vec4<f32>(NO_HISTORY);
    for (var k = 0; k < 4; k++) {
        d[k] = select(distance(y, s.hist[k], inv_omega), NO_HISTORY, s.age < f32(k + 1));
    }
    var back = vec4<f32>(s.dist[0].x, s.dist[1].y, s.dist[2].z, s.dist[3].w);
    // A warm start's inherited contraction stands in for the first
    // boundary's missing D_1 history (twin: Track::boundary).
    let inherited = s.age == 1.0 && s.contraction > 0.0;
    if (inherited) {
        back.x = d.x / max(s.contraction, TINY);
    }
    let c = settle_check(d, back, job.settle_tol);
    var start = false;
    var period = 1.0;
    if (job.auto_transient != 0u) {
        // Every MARK cycles: give up on a simulation that cannot make it.
        var gave_up = false;
        if (transient) {
            s.since_mark += 1.0;
            if (s.since_mark >= MARK) {
                gave_up = s.age >= GIVE_UP_FROM && !c.settled
                    && hopeless(c.distance, s.mark_d, s.age, f32(job.max_transient), job.settle_tol);
                s.mark_d = c.distance;
                s.since_mark = 0.0;
            }
        }
        start = transient && (c.settled || gave_up || s.age >= f32(job.max_transient));
        period = select(0.0, c.period, c.settled);
    } else {
        start = transient && s.age >= f32(job.transient);
    }
    if (start) {
        let k = u32(max(period, 1.0)) - 1u;
        s.period = period;
        s.win = job.wins[k];
        s.half = job.halves[k];
        s.mode = 1.0;
        s.y_start = y;
        s.settle_distance = c.distance;
        s.contraction = select(0.0, c.gain / (1.0 + c.gain), period == 1.0);
        // The change of each cycle mean over the detected period, as far
        // as the contraction says is still to come.
        s.tail = abs(sig_now - period_back(s.sig, c.period)) * c.gain;
        if (inherited) {
            s.tail = vec4<f32>(-1.0);
        }
    }
    var b: Boundary;
    b.sig_now = sig_now;
    b.finish = finish;
    b.d = d;
    return b;
}

// The boundary's distances, state and signature into the histories,
// newest first (twin: rk4::Track::push_history).
fn push_history(s: ptr<function, SimState>, b: Boundary) {
    for (var k = 0; k < 4; k++) {
        s.dist[k] = vec4<f32>(b.d[k], s.dist[k].x, s.dist[k].y, s.dist[k].z);
    }
    s.hist[3] = s.hist[2];
    s.hist[2] = s.hist[1];
    s.hist[1] = s.hist[0];
    s.hist[0] = s.y;
    s.sig[3] = s.sig[2];
    s.sig[2] = s.sig[1];
    s.sig[1] = s.sig[0];
    s.sig[0] = b.sig_now;
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * WG;
    if (i >= job.n) {
        return;
    }
    var s = states[i];
    if (s.status == FINISHED) {
        return;
    }
    if (s.status != STARTED) {
        s = fresh_state(s.y, s.contraction);
    }
    let p = params[i];
    let e2 = stop_e2(p);
    let steps = u32(p.steps);
    for (var cycle = 0u; cycle < job.cycles; cycle++) {
        var acc = acc_new();
        var y = s.y;
        var m_start = p.mmax;
        var dead = false;
        // The state at the drive's half phase θ = π (twin: rk4::cycle).
        var y_half = y;
        // The drag of the last sample (twin: rk4::cycle_with).
        var d_last = s.drag_end;
        for (var jj = 0u; jj < steps; jj++) {
            // Step size and phase from the step index (twin: rk4::step_table).
            let jf = f32(jj);
            let first = jf < p.n1;
            let h = select(p.h2, p.h1, first);
            let dtheta = select(p.dtheta2, p.dtheta1, first);
            let theta0 = select(PI + (jf - p.n1) * p.dtheta2, jf * p.dtheta1, first);
            let m_mid = p.mmax * cos(theta0 + 0.5 * dtheta);
            let m_end = p.mmax * cos(theta0 + dtheta);
            if (jf == p.n1) {
                y_half = y;
            }
            let k1 = eval(p, e2, y, m_start);
            // Periodic trapezoid weight (twin: rk4::step_table).
            let wt = select(h, 0.5 * (p.h1 + p.h2), jj == 0u || jf == p.n1);
            acc.lift += wt * k1.lift;
            acc.drag_abs += wt * abs(k1.drag);
            acc.yaw_moment += wt * k1.yaw_moment;
            acc.power += wt * k1.power;
            acc.power_aero += wt * k1.power_aero;
            acc.phi += wt * y.x;
            acc.psi_abs += wt * abs(y.y);
            acc.phi_max = max(acc.phi_max, y.x);
            acc.phi_min = min(acc.phi_min, y.x);
            acc.psi_max = max(acc.psi_max, abs(y.y));
            // The step that ends at this sample (at jj = 0 the last cycle's
            // last); only added mass makes D cross zero with a slope (twin:
            // rk4::cycle_with).
            if (p.am_v2 != 0.0) {
                acc.drag_kink += wt * kink(d_last, k1.drag);
            }
            d_last = k1.drag;
            let k2 = eval(p, e2, y + (0.5 * h) * k1.dy, m_mid).dy;
            let k3 = eval(p, e2, y + (0.5 * h) * k2, m_mid).dy;
            let k4 = eval(p, e2, y + h * k3, m_end).dy;
            y += ((1.0 / 6.0) * h) * (k1.dy + 2.0 * (k2 + k3) + k4);
            m_start = m_end;
            if (!(finite(y.x) && finite(y.y) && finite(y.z) && finite(y.w) && abs(y.y) <= PI)) {
                dead = true;
                break;
            }
        }
        s.y = y;
        s.drag_end = d_last;

        let b = boundary(&s, acc, dead, p);
        if (b.finish) {
            var out = summarize(s, b.sig_now, y_half, dead, p);
            out.y_end = array<f32, 4>(y.x, y.y, y.z, y.w);
            out.y_half = array<f32, 4>(y_half.x, y_half.y, y_half.z, y_half.w);
            out.contraction = s.contraction;
            summaries[i] = out;
            s.status = FINISHED;
            atomicAdd(&control.finished, 1u);
            break;
        }
        push_history(&s, b);
    }
    states[i] = s;
}
