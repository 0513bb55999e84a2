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
// One dispatch advances every simulation of a chunk by the cycles
// [job.cycle_begin, job.cycle_end); the state between dispatches lives in
// `states`. The dispatch that reaches the last cycle writes `summaries`.

// Batch-wide settings of one dispatch (host: `Job`).
struct Job {
    // Simulations in this chunk (the guard).
    n: u32,
    // RK4 steps per cycle N.
    steps: u32,
    // Cycles advanced by this dispatch: [cycle_begin, cycle_end).
    cycle_begin: u32,
    cycle_end: u32,
    // Transient cycles n_tr; averaged cycles n_avg.
    transient: u32,
    average: u32,
    // First cycle whose samples are accumulated: min(n_tr, n_tr + n_avg − 2).
    first_stats: u32,
    // Periodicity threshold (dimensionless).
    periodic_tol: f32,
}

// Per-simulation constants: the one record every kernel reads
// (host: `model::sim_params::SimParams<f32>`; n1 and rigid are exact f32).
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
    _pad0: f32,
    _pad1: f32,
}

// What survives between dispatches (host: `SimState`). Zeroed at chunk start.
// The two vec4 come first so the struct has no implicit padding (96 bytes).
struct SimState {
    // (lift, drag_abs, yaw, phi_pp) of the last two accumulated cycles.
    prev_sig: vec4<f32>,
    last_sig: vec4<f32>,
    phi: f32,
    psi: f32,
    dphi: f32,
    dpsi: f32,
    // Sums over averaged cycles of the cycle means.
    lift: f32,
    drag_abs: f32,
    yaw_moment: f32,
    power: f32,
    power_aero: f32,
    phi_sum: f32,
    psi_abs: f32,
    // Extrema over averaged cycles (valid once one cycle was averaged).
    phi_max: f32,
    phi_min: f32,
    psi_max: f32,
    // 0 running / finished, 2 diverged.
    status: u32,
    _pad0: u32,
}

// The MODEL.md §6 record (host: `SimSummary`). Status 0 ok, 1 not_periodic,
// 2 diverged (then the host reports NaN for every field).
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
    status: u32,
}

@group(0) @binding(0) var<uniform> job: Job;
@group(0) @binding(1) var<storage, read> params: array<SimParams>;
@group(0) @binding(2) var<storage, read_write> states: array<SimState>;
@group(0) @binding(3) var<storage, read_write> summaries: array<SimSummary>;

override WG: u32 = 64u;

const PI: f32 = 3.141592653589793;
const STATUS_DIVERGED: u32 = 2u;

// Right-hand side and loads at one state (twin: dynamics::eval).
struct Eval {
    dy: vec4<f32>,
    lift: f32,
    drag: f32,
    yaw_moment: f32,
    power: f32,
    power_aero: f32,
}

// ln(1 + eˣ) without overflow (twin: hinge::softplus).
fn softplus(x: f32) -> f32 {
    return max(x, 0.0) + log(1.0 + exp(-abs(x)));
}

fn eval(p: SimParams, y: vec4<f32>, m_act: f32) -> Eval {
    let phi = y.x;
    let psi = y.y;
    let dphi = y.z;
    let dpsi = y.w;
    let sp = sin(psi);
    let cp = cos(psi);
    // The paper's coefficients (twin: aero::paper).
    let cos2 = cp * cp - sp * sp;
    let cd = 1.9 + 1.5 * cos2;
    let cl_signed = 3.6 * sp * cp;
    let cn = cl_signed * sp + cd * cp;
    let q = dphi * abs(dphi);
    let drag_torque = q * cd * p.c_s3;
    let q_phi = m_act - p.kt * phi - drag_torque;
    let pitch_moment = q * cn * p.c_p2 - p.c_q4 * dpsi * abs(dpsi);
    // Hinge (twin: HingeLaw::torque).
    var tau = p.k0 * psi;
    if (p.stop_coef != 0.0) {
        let a = softplus((psi - p.psi0) * p.inv_width);
        let b = softplus((-psi - p.psi0) * p.inv_width);
        tau += p.stop_coef * (a - b);
    }
    let q_psi = -tau + pitch_moment;
    let ip_sc = p.inertia_pitch * sp * cp;
    let r1 = q_phi - 2.0 * ip_sc * dphi * dpsi - p.inertia_cross * sp * dpsi * dpsi;
    let r2 = q_psi + ip_sc * dphi * dphi;
    let j = p.inertia_stroke + p.inertia_pitch * sp * sp;
    let icc = p.inertia_cross * cp;
    let inv_det = 1.0 / (j * p.inertia_pitch - icc * icc);
    let ddphi_2dof = (p.inertia_pitch * r1 + icc * r2) * inv_det;
    let ddpsi_2dof = (icc * r1 + j * r2) * inv_det;
    let rigid = p.rigid != 0.0;
    let ddphi = select(ddphi_2dof, r1 / j, rigid);
    let ddpsi = select(ddpsi_2dof, 0.0, rigid);
    let drag = q * cd * p.c_s2;
    var yaw_moment = drag_torque;
    if (p.root_offset != 0.0) {
        yaw_moment = drag_torque + p.root_offset * cos(phi) * drag;
    }
    var e: Eval;
    e.dy = vec4<f32>(dphi, dpsi, ddphi, ddpsi);
    e.lift = q * cl_signed * p.c_s2;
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
    let tiny = 1e-30;
    let d = max(abs(last.y), tiny);
    let r_lift = abs(last.x - prev.x) / max(abs(last.x), d);
    let r_drag = abs(last.y - prev.y) / d;
    let r_yaw = abs(last.z - prev.z) / (d * span);
    let r_phi = abs(last.w - prev.w) / max(abs(last.w), tiny);
    return max(max(r_lift, r_drag), max(r_yaw, r_phi));
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * nwg.x * WG;
    if (i >= job.n) {
        return;
    }
    var s = states[i];
    if (s.status == STATUS_DIVERGED) {
        return;
    }
    let p = params[i];
    var y = vec4<f32>(s.phi, s.psi, s.dphi, s.dpsi);
    if (job.cycle_begin == 0u) {
        s.phi_max = -1e30;
        s.phi_min = 1e30;
    }
    for (var cycle = job.cycle_begin; cycle < job.cycle_end; cycle++) {
        let stats = cycle >= job.first_stats;
        let averaged = cycle >= job.transient;
        var a_lift = 0.0;
        var a_drag_abs = 0.0;
        var a_yaw = 0.0;
        var a_power = 0.0;
        var a_power_aero = 0.0;
        var a_phi = 0.0;
        var a_psi_abs = 0.0;
        var a_phi_max = -1e30;
        var a_phi_min = 1e30;
        var a_psi_max = 0.0;
        var m_start = p.mmax;
        for (var jj = 0u; jj < job.steps; jj++) {
            // Step size and phase from the step index (twin: rk4::step_phase).
            let jf = f32(jj);
            let first = jf < p.n1;
            let h = select(p.h2, p.h1, first);
            let dtheta = select(p.dtheta2, p.dtheta1, first);
            let theta0 = select(PI + (jf - p.n1) * p.dtheta2, jf * p.dtheta1, first);
            let m_mid = p.mmax * cos(theta0 + 0.5 * dtheta);
            let m_end = p.mmax * cos(theta0 + dtheta);
            let k1 = eval(p, y, m_start);
            if (stats) {
                // Periodic trapezoid weight (twin: rk4::sample_weight).
                let wt = select(h, 0.5 * (p.h1 + p.h2), jj == 0u || jf == p.n1);
                a_lift += wt * k1.lift;
                a_drag_abs += wt * abs(k1.drag);
                a_yaw += wt * k1.yaw_moment;
                a_power += wt * k1.power;
                a_power_aero += wt * k1.power_aero;
                a_phi += wt * y.x;
                a_psi_abs += wt * abs(y.y);
                a_phi_max = max(a_phi_max, y.x);
                a_phi_min = min(a_phi_min, y.x);
                a_psi_max = max(a_psi_max, abs(y.y));
            }
            let k2 = eval(p, y + (0.5 * h) * k1.dy, m_mid).dy;
            let k3 = eval(p, y + (0.5 * h) * k2, m_mid).dy;
            let k4 = eval(p, y + h * k3, m_end).dy;
            y += ((1.0 / 6.0) * h) * (k1.dy + 2.0 * (k2 + k3) + k4);
            m_start = m_end;
            let ok = finite(y.x) && finite(y.y) && finite(y.z) && finite(y.w) && abs(y.y) <= PI;
            if (!ok) {
                s.status = STATUS_DIVERGED;
                states[i] = s;
                var d: SimSummary;
                d.status = STATUS_DIVERGED;
                summaries[i] = d;
                return;
            }
        }
        if (stats) {
            let ip = p.inv_period;
            s.prev_sig = s.last_sig;
            s.last_sig = vec4<f32>(a_lift * ip, a_drag_abs * ip, 2.0 * a_yaw * ip, a_phi_max - a_phi_min);
            if (averaged) {
                s.lift += a_lift * ip;
                s.drag_abs += a_drag_abs * ip;
                s.yaw_moment += a_yaw * ip;
                s.power += a_power * ip;
                s.power_aero += a_power_aero * ip;
                s.phi_sum += a_phi * ip;
                s.psi_abs += a_psi_abs * ip;
                s.phi_max = max(s.phi_max, a_phi_max);
                s.phi_min = min(s.phi_min, a_phi_min);
                s.psi_max = max(s.psi_max, a_psi_max);
            }
        }
    }
    s.phi = y.x;
    s.psi = y.y;
    s.dphi = y.z;
    s.dpsi = y.w;
    states[i] = s;
    if (job.cycle_end == job.transient + job.average) {
        let inv_avg = 1.0 / f32(job.average);
        let lift = s.lift * inv_avg;
        let drag_abs = s.drag_abs * inv_avg;
        let per = periodicity(s.prev_sig, s.last_sig, p.span);
        var out: SimSummary;
        out.lift = lift;
        out.drag_abs = drag_abs;
        out.lift_to_drag = lift / drag_abs;
        out.yaw = 2.0 * s.yaw_moment * inv_avg;
        out.phi_pp = s.phi_max - s.phi_min;
        out.phi_mean = s.phi_sum * inv_avg;
        out.psi_max = s.psi_max;
        out.psi_abs_mean = s.psi_abs * inv_avg;
        out.power = s.power * inv_avg;
        out.power_aero = s.power_aero * inv_avg;
        out.periodicity = per;
        out.status = select(1u, 0u, per <= job.periodic_tol);
        // A summary with a non-finite field is never ok (twin: rk4::summarize).
        let fin = finite(out.lift) && finite(out.drag_abs) && finite(out.lift_to_drag)
            && finite(out.yaw) && finite(out.phi_pp) && finite(out.phi_mean)
            && finite(out.psi_max) && finite(out.psi_abs_mean) && finite(out.power)
            && finite(out.power_aero) && finite(per);
        if (!fin) {
            out.status = STATUS_DIVERGED;
        }
        summaries[i] = out;
    }
}
