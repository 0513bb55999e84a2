#!/usr/bin/env python3
"""The flapscape wing model written the way a researcher would: numpy
vectorised over simulations, and JAX (jit + vmap + lax.fori_loop).

Same model as MODEL.md and flapscape's CPU reference (src/reference/rk4.rs,
src/model/dynamics.rs): a 2-DOF wing (stroke phi, passive pitch psi), driven
by the split-cycle torque M_max cos(theta(t)), quasi-steady aerodynamics,
classic RK4 with N fixed steps per cycle.

Units (MODEL.md section 0): mg, mm, ms. Force mN, torque uN*m, inertia
mg*mm^2, stiffness uN*m/rad, frequency kHz, power mW. Angles in radians.
The command line takes Hz and degrees, as flapscape's does.

  * Step grid: the drive's kink sits on a step boundary. n1 = clamp(round(kN),
    1, N-1) steps of kT/n1, then N-n1 steps of (1-k)T/(N-n1). The phase is
    computed from the step index, never from accumulated time.
  * Cycle means: periodic trapezoid rule on the step starts (sample j has
    weight (h_{j-1} + h_j)/2), over the n_avg cycles after n_tr transient ones.
  * Summary fields: MODEL.md section 6.

Usage:
  peers.py check CASES.json           summaries of the cases (numpy f64/f32, JAX f32), JSON
  peers.py compare REF.json PEERS.json assert agreement with flapscape's f64 reference
  peers.py time --n 4096 65536 ...    simulation-steps/s of numpy f32 and JAX f32, JSON
  peers.py table PEERS.json BENCH.json markdown table against `flapscape bench --json`
"""

import argparse
import json
import math
import sys
import time

import numpy as np

RHO = 1.2e-3  # air density, mg/mm^3

FIELDS = [
    "lift", "drag_abs", "lift_to_drag", "yaw", "phi_pp", "phi_mean",
    "psi_max", "psi_abs_mean", "power", "power_aero", "periodicity",
]


# --------------------------------------------------------------------------
# Parameters (MODEL.md section 1) -> per-simulation constants, in float64.
# --------------------------------------------------------------------------

def default_case():
    """MODEL.md section 1 defaults, in user units (Hz, degrees)."""
    return dict(
        freq_hz=120.0, kappa=0.5, mmax=18.0, kt=36.0, k0=1.5, hinge="linear",
        stop_deg=40.0, stop_ratio=20.0, stop_width_deg=1.0,
        inertia_stroke=13.73, inertia_pitch=0.889, inertia_cross=0.069,
        span=15.0, area=54.0, root_offset=0.0, crd=2.0,
        # Model options (docs/model-options.md), off by default.
        aero="paper", cop="fixed", added_mass=False,
    )


def constants(cases, steps):
    """Per-simulation constants as float64 arrays of shape (n,).

    Mirrors WingConstants::new and StepGrid::new: the 1/2 rho factors are
    folded into the blade-element integrals of a rectangular wing.
    """
    full = [{**default_case(), **c} for c in cases]
    col = lambda k: np.array([c[k] for c in full], dtype=np.float64)
    span, area = col("span"), col("area")
    chord = area / span
    s2 = chord * span**3 / 3.0          # int c r^2 dr
    s3 = chord * span**4 / 4.0          # int c r^3 dr
    p2 = chord**2 * span**3 / 12.0      # int (c/4) c r^2 dr
    q4 = span * chord**4 / 4.0          # int int x^3 dx dr
    hinge = [c["hinge"] for c in full]
    stop = np.radians(col("stop_deg"))
    width = np.radians(col("stop_width_deg"))
    is_stop = np.array([h == "stop" for h in hinge])
    k0 = col("k0")
    kappa = col("kappa")
    freq = col("freq_hz") * 1e-3        # kHz
    period = 1.0 / freq                 # ms
    # n1 = clamp(round(kappa N), 1, N - 1); round half away from zero as Rust does.
    n1 = np.clip(np.floor(kappa * steps + 0.5), 1, steps - 1).astype(np.int64)
    n2 = steps - n1
    return dict(
        mmax=col("mmax"), kt=col("kt"),
        inertia_stroke=col("inertia_stroke"), inertia_pitch=col("inertia_pitch"),
        inertia_cross=col("inertia_cross"),
        c_s2=0.5 * RHO * s2, c_s3=0.5 * RHO * s3, c_p2=0.5 * RHO * p2,
        c_q4=0.5 * RHO * col("crd") * q4,
        root_offset=col("root_offset"),
        k0=k0,
        stop_coef=np.where(is_stop, (col("stop_ratio") - 1.0) * k0 * width, 0.0),
        psi0=stop, inv_width=1.0 / width,
        rigid=np.array([h == "rigid" for h in hinge]),
        span=span,
        **option_constants(full, span, chord, s2),
        # Step grid.
        n1=n1,
        h1=kappa * period / n1, h2=(1.0 - kappa) * period / n2,
        dtheta1=math.pi / n1, dtheta2=math.pi / n2,
        inv_period=freq,
    )


def option_constants(full, span, chord, s2):
    """The model options' constants (docs/model-options.md), written from
    that document, not from the Rust code: switches as booleans, the moving
    centre of pressure's factor 1/2 rho c S_2, and rho times the thin-plate
    added-mass integrals of the rectangle (0 where added mass is off)."""
    for c in full:
        if c["aero"] not in ("paper", "dickinson1999") or c["cop"] not in ("fixed", "moving"):
            raise ValueError(f"unknown option in {c}")
    on = np.array([bool(c["added_mass"]) for c in full])
    am = lambda v: np.where(on, RHO * v, 0.0)
    pi = math.pi
    return dict(
        dickinson=np.array([c["aero"] == "dickinson1999" for c in full]),
        cop_moving=np.array([c["cop"] == "moving" for c in full]),
        c_cs2=0.5 * RHO * chord * s2,
        # int (pi/4) c^2 r^2 dr, int (pi/4) c^2 r dr: stroke acceleration.
        am_v2=am(pi * chord**2 * span**3 / 12.0),
        am_v1=am(pi * chord**2 * span**2 / 8.0),
        # int (pi/4) c^2 (c/2) r dr, int (pi/4) c^2 (c/2) dr: the mid-chord arm.
        am_w1=am(pi * chord**3 * span**2 / 16.0),
        am_w0=am(pi * chord**3 * span / 8.0),
        # added pitch inertia about the leading edge, 9 pi c^4 / 128 per span.
        am_wp=am(9.0 * pi * chord**4 * span / 128.0),
    )


def cast(const, dtype):
    """Round the float constants to dtype (as WingConstants::cast does)."""
    out = {}
    for k, v in const.items():
        out[k] = v.astype(dtype) if v.dtype == np.float64 else v
    return out


# --------------------------------------------------------------------------
# The right-hand side (MODEL.md sections 2, 3, 5), written once for any
# array module `xp` (numpy or jax.numpy), elementwise.
# --------------------------------------------------------------------------

def softplus(xp, x):
    """ln(1 + e^x) without overflow."""
    return xp.maximum(x, 0.0) + xp.log(1.0 + xp.exp(-xp.abs(x)))


def rhs(xp, c, flags, phi, psi, dphi, dpsi, m_act):
    """dy/dt and the loads at state (phi, psi, dphi, dpsi) under torque m_act.

    `flags` (see batch_flags) skips the two-slope hinge, the root-offset
    terms and each model option when no simulation of the batch has them,
    as the kernel does.

    Returns (dphi, dpsi, ddphi, ddpsi), (lift, drag, yaw_moment, power, power_aero).
    """
    sp = xp.sin(psi)
    cp = xp.cos(psi)
    # Paper's coefficients: C_D = 1.9 + 1.5 cos 2psi, s C_L = 1.8 sin 2psi.
    cos2 = cp * cp - sp * sp
    cd = 1.9 + 1.5 * cos2
    cl_signed = 3.6 * sp * cp
    cn = cl_signed * sp + cd * cp
    if flags["dickinson"] or flags["cop"]:
        one = xp.ones_like(dphi)
        s = xp.where(dphi < 0.0, -one, one)         # sign of the stroke
        alpha = 0.5 * math.pi - s * psi             # angle of attack (rad)
    if flags["dickinson"]:
        # Dickinson 1999: alpha in degrees inside the sine and cosine.
        a_deg = xp.degrees(alpha)
        cl_d = 0.225 + 1.58 * xp.sin(xp.radians(2.13 * a_deg - 7.2))
        cd_d = 1.92 - 1.55 * xp.cos(xp.radians(2.04 * a_deg - 9.82))
        d = c["dickinson"]
        cn = xp.where(d, cl_d * xp.cos(alpha) + cd_d * xp.sin(alpha), cn)
        cl_signed = xp.where(d, s * cl_d, cl_signed)
        cd = xp.where(d, cd_d, cd)
    p2 = c["c_p2"]
    if flags["cop"]:
        # Whitney & Wood: x_cp / c = 0.82 |alpha| / pi + 0.05.
        p2 = xp.where(c["cop_moving"],
                      c["c_cs2"] * (0.82 * xp.abs(alpha) / math.pi + 0.05), p2)
    q = dphi * xp.abs(dphi)                         # phi' |phi'|, 1/2 rho in c_*
    drag_torque = q * cd * c["c_s3"]
    q_phi = m_act - c["kt"] * phi - drag_torque
    pitch_moment = q * cn * p2 - c["c_q4"] * dpsi * xp.abs(dpsi)
    # Hinge: linear, or two-slope soft stop (stop_coef = 0 for linear/rigid).
    tau = c["k0"] * psi
    if flags["stop"]:
        w = c["inv_width"]
        stop = c["stop_coef"] * (softplus(xp, (psi - c["psi0"]) * w)
                                 - softplus(xp, (-psi - c["psi0"]) * w))
        tau = xp.where(c["stop_coef"] != 0.0, tau + stop, tau)
    q_psi = -tau + pitch_moment
    # Lagrange's equations, the 2x2 mass matrix solved explicitly.
    ip, ic = c["inertia_pitch"], c["inertia_cross"]
    ip_sc = ip * sp * cp
    r1 = q_phi - 2.0 * ip_sc * dphi * dpsi - ic * sp * dpsi * dpsi
    r2 = q_psi + ip_sc * dphi * dphi
    j = c["inertia_stroke"] + ip * sp * sp
    if flags["added_mass"]:
        # Thin-plate added mass (docs/model-options.md 3.3): the mass matrix
        # gains rho [[V2 cos^2, -W1 cos], [-W1 cos, Wp]], the right sides the
        # normal acceleration's velocity terms.
        r1 = r1 + c["am_v2"] * sp * cp * dphi * dpsi
        r2 = r2 - c["am_w1"] * sp * dphi * dpsi
        j = j + c["am_v2"] * cp * cp
        ic = ic + c["am_w1"]
        ip = ip + c["am_wp"]
    icc = ic * cp
    inv_det = 1.0 / (j * ip - icc * icc)
    ddphi = xp.where(c["rigid"], r1 / j, (ip * r1 + icc * r2) * inv_det)
    ddpsi = xp.where(c["rigid"], 0.0, (icc * r1 + j * r2) * inv_det)
    drag = q * cd * c["c_s2"]
    lift = q * cl_signed * c["c_s2"]
    stroke_moment = drag_torque
    if flags["added_mass"]:
        a_s = ddphi * cp - dphi * dpsi * sp         # normal acceleration / r
        force = c["am_v1"] * a_s - c["am_w0"] * ddpsi
        lift = lift + sp * force
        drag = drag + cp * force
        stroke_moment = drag_torque + cp * (c["am_v2"] * a_s - c["am_w1"] * ddpsi)
    yaw_moment = stroke_moment
    if flags["offset"]:
        yaw_moment = xp.where(c["root_offset"] != 0.0,
                              stroke_moment + c["root_offset"] * xp.cos(phi) * drag,
                              stroke_moment)
    loads = (lift, drag, yaw_moment, m_act * dphi,
             -drag_torque * dphi + pitch_moment * dpsi)
    return (dphi, dpsi, ddphi, ddpsi), loads


def step_phase(xp, c, j, pi):
    """Step size, phase at the step start, phase advance and periodic-trapezoid
    weight of step j (rk4.rs: step_phase, sample_weight). The phase comes from
    the step index (j and j - n1 are exact in float), never from summed time."""
    first = j < c["n1"]
    h = xp.where(first, c["h1"], c["h2"])
    dtheta = xp.where(first, c["dtheta1"], c["dtheta2"])
    dt = c["dtheta1"].dtype
    jf = xp.asarray(j, dtype=dt)
    theta0 = xp.where(first, jf * c["dtheta1"],
                      pi + (jf - c["n1"].astype(dt)) * c["dtheta2"])
    weight = xp.where((j == 0) | (j == c["n1"]), 0.5 * (c["h1"] + c["h2"]), h)
    return h, theta0, dtheta, weight


def batch_flags(const):
    """Which optional terms any simulation of the batch needs (Python bools)."""
    return dict(stop=bool(np.any(const["stop_coef"] != 0.0)),
                offset=bool(np.any(const["root_offset"] != 0.0)),
                dickinson=bool(np.any(const["dickinson"])),
                cop=bool(np.any(const["cop_moving"])),
                added_mass=bool(np.any(const["am_v2"] != 0.0)))


def rk4_step(xp, c, flags, y, h, m_start, m_mid, m_end):
    """One classic RK4 step; returns the new state and k1's loads."""
    k1, loads = rhs(xp, c, flags, *y, m_start)
    hh = 0.5 * h
    k2, _ = rhs(xp, c, flags, *(yi + hh * ki for yi, ki in zip(y, k1)), m_mid)
    k3, _ = rhs(xp, c, flags, *(yi + hh * ki for yi, ki in zip(y, k2)), m_mid)
    k4, _ = rhs(xp, c, flags, *(yi + h * ki for yi, ki in zip(y, k3)), m_end)
    s = (1.0 / 6.0) * h
    y = tuple(yi + s * (a + 2.0 * (b + cc) + d)
              for yi, a, b, cc, d in zip(y, k1, k2, k3, k4))
    return y, loads


def summarise(xp, c, total, prev_sig, last_sig, average, diverged, tol):
    """The MODEL.md section 6 record from the accumulated cycle means."""
    inv_avg = 1.0 / average
    lift = total["lift"] * inv_avg
    drag_abs = total["drag_abs"] * inv_avg
    tiny = 1e-30
    d = xp.maximum(xp.abs(last_sig[1]), tiny)
    r_lift = xp.abs(last_sig[0] - prev_sig[0]) / xp.maximum(xp.abs(last_sig[0]), d)
    r_drag = xp.abs(last_sig[1] - prev_sig[1]) / d
    r_yaw = xp.abs(last_sig[2] - prev_sig[2]) / (d * c["span"])
    r_phi = xp.abs(last_sig[3] - prev_sig[3]) / xp.maximum(xp.abs(last_sig[3]), tiny)
    per = xp.maximum(xp.maximum(r_lift, r_drag), xp.maximum(r_yaw, r_phi))
    out = dict(
        lift=lift, drag_abs=drag_abs, lift_to_drag=lift / drag_abs,
        yaw=2.0 * total["yaw"] * inv_avg,
        phi_pp=total["phi_max"] - total["phi_min"],
        phi_mean=total["phi"] * inv_avg,
        psi_max=total["psi_max"], psi_abs_mean=total["psi_abs"] * inv_avg,
        power=total["power"] * inv_avg, power_aero=total["power_aero"] * inv_avg,
        periodicity=per,
    )
    out = {k: xp.where(diverged, xp.nan, v) for k, v in out.items()}
    # 0 ok, 1 not_periodic, 2 diverged.
    out["status"] = xp.where(diverged, 2, xp.where(per <= tol, 0, 1))
    return out


ACC = ["lift", "drag_abs", "yaw", "power", "power_aero", "phi", "psi_abs"]


# --------------------------------------------------------------------------
# (a) numpy, vectorised over simulations: arrays of shape (n,), one Python
# loop over the steps.
# --------------------------------------------------------------------------

def run_numpy(const, steps, transient, average, dtype=np.float32, tol=1e-3):
    """Integrate every simulation of `const`; returns a dict of (n,) arrays."""
    xp = np
    flags = batch_flags(const)
    c = cast(const, dtype)
    n = c["mmax"].shape[0]
    zero = np.zeros(n, dtype)
    pi = dtype(math.pi)
    y = (zero, zero, zero, zero)
    cycles = transient + average
    first_stats = min(transient, max(cycles - 2, 0))
    total = {k: zero for k in ACC}
    total.update(phi_max=np.full(n, -1e30, dtype), phi_min=np.full(n, 1e30, dtype),
                 psi_max=zero)
    prev_sig = last_sig = (zero,) * 4
    diverged = np.zeros(n, bool)
    # The step grid is the same every cycle: precompute it per step index.
    grid = [step_phase(xp, c, j, pi) for j in range(steps)]
    m_table = [(c["mmax"] * np.cos(t0 + dtype(0.5) * dt), c["mmax"] * np.cos(t0 + dt))
               for (_, t0, dt, _) in grid]
    with np.errstate(all="ignore"):
        for cycle in range(cycles):
            stats = cycle >= first_stats
            m_start = c["mmax"]
            acc = {k: zero for k in ACC}
            acc.update(phi_max=np.full(n, -1e30, dtype), phi_min=np.full(n, 1e30, dtype),
                       psi_max=zero)
            for j in range(steps):
                h, _, _, wt = grid[j]
                m_mid, m_end = m_table[j]
                y_old = y
                y, loads = rk4_step(xp, c, flags, y, h, m_start, m_mid, m_end)
                m_start = m_end
                if stats:
                    lift, drag, yaw, power, power_aero = loads
                    acc["lift"] = acc["lift"] + wt * lift
                    acc["drag_abs"] = acc["drag_abs"] + wt * np.abs(drag)
                    acc["yaw"] = acc["yaw"] + wt * yaw
                    acc["power"] = acc["power"] + wt * power
                    acc["power_aero"] = acc["power_aero"] + wt * power_aero
                    acc["phi"] = acc["phi"] + wt * y_old[0]
                    acc["psi_abs"] = acc["psi_abs"] + wt * np.abs(y_old[1])
                    acc["phi_max"] = np.maximum(acc["phi_max"], y_old[0])
                    acc["phi_min"] = np.minimum(acc["phi_min"], y_old[0])
                    acc["psi_max"] = np.maximum(acc["psi_max"], np.abs(y_old[1]))
                # Divergence: non-finite state or |psi| > pi (NaN compares False).
                diverged |= ~(np.isfinite(y[0]) & np.isfinite(y[1]) & np.isfinite(y[2])
                              & np.isfinite(y[3]) & (np.abs(y[1]) <= pi))
            if stats:
                ip = c["inv_period"]
                prev_sig = last_sig
                last_sig = (acc["lift"] * ip, acc["drag_abs"] * ip,
                            2.0 * acc["yaw"] * ip, acc["phi_max"] - acc["phi_min"])
                if cycle >= transient:
                    for k in ACC:
                        total[k] = total[k] + acc[k] * ip
                    total["phi_max"] = np.maximum(total["phi_max"], acc["phi_max"])
                    total["phi_min"] = np.minimum(total["phi_min"], acc["phi_min"])
                    total["psi_max"] = np.maximum(total["psi_max"], acc["psi_max"])
        return summarise(xp, c, total, prev_sig, last_sig, dtype(average), diverged, tol)


# --------------------------------------------------------------------------
# (b) JAX: one simulation written as scalars, jax.vmap over simulations,
# lax.fori_loop over the steps of a cycle and over cycles, jax.jit.
# --------------------------------------------------------------------------

def make_jax(steps, transient, average, flags, tol=1e-3):
    """A jitted function: dict of (n,) float32 constants -> dict of summaries.
    `flags` (batch_flags) are fixed at trace time."""
    import jax
    import jax.numpy as jnp
    from jax import lax

    dtype = jnp.float32
    cycles = transient + average
    first_stats = min(transient, max(cycles - 2, 0))
    pi = dtype(math.pi)

    def one(c):
        def step(j, carry):
            y, m_start, acc, stats, div = carry
            h, theta0, dtheta, wt = step_phase(jnp, c, j, pi)
            m_mid = c["mmax"] * jnp.cos(theta0 + 0.5 * dtheta)
            m_end = c["mmax"] * jnp.cos(theta0 + dtheta)
            y_new, loads = rk4_step(jnp, c, flags, y, h, m_start, m_mid, m_end)
            lift, drag, yaw, power, power_aero = loads
            w = jnp.where(stats, wt, 0.0)
            acc = dict(
                lift=acc["lift"] + w * lift,
                drag_abs=acc["drag_abs"] + w * jnp.abs(drag),
                yaw=acc["yaw"] + w * yaw,
                power=acc["power"] + w * power,
                power_aero=acc["power_aero"] + w * power_aero,
                phi=acc["phi"] + w * y[0],
                psi_abs=acc["psi_abs"] + w * jnp.abs(y[1]),
                phi_max=jnp.maximum(acc["phi_max"], y[0]),
                phi_min=jnp.minimum(acc["phi_min"], y[0]),
                psi_max=jnp.maximum(acc["psi_max"], jnp.abs(y[1])),
            )
            ok = (jnp.isfinite(y_new[0]) & jnp.isfinite(y_new[1]) & jnp.isfinite(y_new[2])
                  & jnp.isfinite(y_new[3]) & (jnp.abs(y_new[1]) <= pi))
            return y_new, m_end, acc, stats, div | ~ok

        def fresh():
            z = dtype(0.0)
            a = {k: z for k in ACC}
            a.update(phi_max=dtype(-1e30), phi_min=dtype(1e30), psi_max=z)
            return a

        def cycle(k, carry):
            y, total, prev_sig, last_sig, div = carry
            stats = k >= first_stats
            y, _, acc, _, div = lax.fori_loop(0, steps, step, (y, c["mmax"], fresh(), stats, div))
            ip = c["inv_period"]
            sig = (acc["lift"] * ip, acc["drag_abs"] * ip, 2.0 * acc["yaw"] * ip,
                   acc["phi_max"] - acc["phi_min"])
            prev_sig = tuple(jnp.where(stats, l, p) for l, p in zip(last_sig, prev_sig))
            last_sig = tuple(jnp.where(stats, s, l) for s, l in zip(sig, last_sig))
            avg = k >= transient
            new_total = {kk: total[kk] + acc[kk] * ip for kk in ACC}
            new_total.update(phi_max=jnp.maximum(total["phi_max"], acc["phi_max"]),
                             phi_min=jnp.minimum(total["phi_min"], acc["phi_min"]),
                             psi_max=jnp.maximum(total["psi_max"], acc["psi_max"]))
            total = {kk: jnp.where(avg, new_total[kk], total[kk]) for kk in total}
            return y, total, prev_sig, last_sig, div

        z = dtype(0.0)
        init = ((z, z, z, z), fresh(), (z,) * 4, (z,) * 4, jnp.array(False))
        _, total, prev_sig, last_sig, div = lax.fori_loop(0, cycles, cycle, init)
        return summarise(jnp, c, total, prev_sig, last_sig, dtype(average), div, tol)

    return jax.jit(jax.vmap(one))


def jax_constants(const):
    import jax.numpy as jnp
    c = cast(const, np.float32)
    return {k: jnp.asarray(v) for k, v in c.items()}


def run_jax(const, steps, transient, average):
    import jax
    f = make_jax(steps, transient, average, batch_flags(const))
    out = f(jax_constants(const))
    return {k: np.asarray(v) for k, v in out.items()}


# --------------------------------------------------------------------------
# Command line.
# --------------------------------------------------------------------------

def to_records(out):
    names = ["ok", "not_periodic", "diverged"]
    n = out["lift"].shape[0]
    recs = []
    for i in range(n):
        r = {k: float(out[k][i]) for k in FIELDS}
        r = {k: (None if math.isnan(v) else v) for k, v in r.items()}
        r["status"] = names[int(out["status"][i])]
        recs.append(r)
    return recs


def cmd_check(args):
    spec = json.load(open(args.cases))
    cases = spec["cases"]
    st, tr, av = spec["steps"], spec["transient"], spec["average"]
    const = constants(cases, st)
    result = {
        "numpy_f64": to_records(run_numpy(const, st, tr, av, np.float64)),
        "numpy_f32": to_records(run_numpy(const, st, tr, av, np.float32)),
        "jax_f32": to_records(run_jax(const, st, tr, av)),
    }
    json.dump(result, sys.stdout, indent=1)
    print()


# Tolerances of the agreement check: errors are scaled per field (below);
# f64 must match the reference to round-off, f32 to single-precision drift.
TOL = {"numpy_f64": 1e-10, "numpy_f32": 1e-4, "jax_f32": 1e-4, "numba_f32": 1e-4, "cpu_f32": 1e-4,
       "cpu_f32x8": 1e-4, "gpu": 1e-3}
CHECKED = FIELDS[:-1]  # periodicity is a round-off-sized number: not compared


def error_scale(r, k, span=15.0):
    """The scale a field's error is measured against, from the reference r."""
    d = r["drag_abs"]
    return {
        "lift": d, "drag_abs": d, "yaw": d * span,
        "lift_to_drag": max(abs(r["lift_to_drag"]), 1.0),
        "phi_pp": r["phi_pp"], "phi_mean": r["phi_pp"],
        "psi_max": max(r["psi_max"], 1e-2), "psi_abs_mean": max(r["psi_max"], 1e-2),
        "power": abs(r["power"]), "power_aero": abs(r["power"]),
    }[k]


def cmd_compare(args):
    """Assert that every peer agrees with the f64 reference; print the worst errors."""
    ref = json.load(open(args.reference))
    ref = ref["cpu_f64"] if isinstance(ref, dict) else ref
    peers = json.load(open(args.peers))
    bad = 0
    for name, recs in peers.items():
        if name not in TOL:
            continue
        worst, where = 0.0, None
        for i, (r, p) in enumerate(zip(ref, recs, strict=True)):
            if p["status"] != r["status"]:
                print(f"  {name} case {i}: status {p['status']} != {r['status']}")
                bad += 1
            if r["status"] == "diverged":
                continue
            for k in CHECKED:
                e = abs(p[k] - r[k]) / error_scale(r, k)
                if not e <= worst:
                    worst, where = e, (i, k, r[k], p[k])
        ok = worst <= TOL[name]
        bad += not ok
        print(f"  {name:10s} worst scaled error {worst:.2e} (tolerance {TOL[name]:.0e})"
              f" {'ok' if ok else 'FAIL'}  [case {where[0]} {where[1]}: ref {where[2]:.9g}, got {where[3]:.9g}]")
    if bad:
        sys.exit(f"peers.py compare: {bad} disagreement(s) with the reference")


def cmd_table(args):
    """Markdown table: simulation-steps/s per batch size, and flapscape/peer ratios."""
    peers = json.load(open(args.peers))
    fs = json.load(open(args.flapscape))
    rate = {}
    for r in peers["rows"]:
        rate[(r["n"], r["peer"])] = r["sim_steps_per_s"]
    for r in fs["rows"]:
        rate[(r["n"], r["backend"])] = r["sim_steps_per_s"]
    cols = ["numpy_f32", "jax_f32", "gpu", "cpu_f32x8", "cpu_f32", "cpu_f64"]
    ratios = [("gpu", "numpy_f32"), ("gpu", "jax_f32"), ("cpu_f32x8", "numpy_f32"),
              ("cpu_f32x8", "jax_f32")]
    fmt = lambda v: "—" if v is None else f"{v / 1e6:.3g}"
    print(f"flapscape adapter: {fs.get('adapter')}; peers: numpy {peers['numpy']}, "
          f"jax {peers['jax']} (CPU); steps {peers['steps']}, cycles "
          f"{peers['transient']} + {peers['average']}")
    print()
    print("| N | " + " | ".join(cols) + " | " + " | ".join(f"{a}/{b}" for a, b in ratios) + " |")
    print("|---" * (1 + len(cols) + len(ratios)) + "|")
    for n in sorted({k[0] for k in rate}):
        vals = [rate.get((n, c)) for c in cols]
        rs = []
        for a, b in ratios:
            x, y = rate.get((n, a)), rate.get((n, b))
            rs.append("—" if x is None or y is None else f"{x / y:.3g}")
        print(f"| {n} | " + " | ".join(fmt(v) for v in vals) + " | " + " | ".join(rs) + " |")
    print()
    print("Rates in millions of simulation-steps per second (one RK4 step of one simulation).")


def sweep_cases(n):
    """n distinct, well-behaved simulations: kappa and frequency varied."""
    i = np.arange(n)
    kappa = 0.3 + 0.4 * ((i * 0.6180339887) % 1.0)
    freq = 80.0 + 160.0 * ((i * 0.7548776662) % 1.0)
    return [dict(kappa=float(k), freq_hz=float(f)) for k, f in zip(kappa, freq)]


def cmd_time(args):
    import jax
    st, tr, av = args.steps, args.transient, args.average
    sim_steps = st * (tr + av)
    rows = []
    for n in args.n:
        const = constants(sweep_cases(n), st)
        if "numpy" in args.peers and n <= args.numpy_max_n:
            t0 = time.perf_counter()
            run_numpy(const, st, tr, av, np.float32)
            dt = time.perf_counter() - t0
            rows.append(dict(n=n, peer="numpy_f32", seconds=dt, sim_steps_per_s=n * sim_steps / dt))
            print(f"numpy_f32 n={n}: {dt:.2f} s", file=sys.stderr)
        if "jax" in args.peers:
            f = make_jax(st, tr, av, batch_flags(const))
            cj = jax_constants(const)
            t0 = time.perf_counter()
            jax.block_until_ready(f(cj))  # compile + first run
            compile_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            jax.block_until_ready(f(cj))
            dt = time.perf_counter() - t0
            rows.append(dict(n=n, peer="jax_f32", seconds=dt, compile_seconds=compile_s,
                             sim_steps_per_s=n * sim_steps / dt))
            print(f"jax_f32 n={n}: {dt:.2f} s (+{compile_s:.1f} s compile)", file=sys.stderr)
    json.dump(dict(steps=st, transient=tr, average=av, numpy=np.__version__,
                   jax=jax.__version__, rows=rows), sys.stdout, indent=1)
    print()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("check", help="summaries of the cases in a JSON file")
    a.add_argument("cases")
    a.set_defaults(func=cmd_check)
    c = sub.add_parser("compare", help="assert peers agree with the reference")
    c.add_argument("reference", help="reference summaries: a list, or {'cpu_f64': list}")
    c.add_argument("peers", help="output of `peers.py check`")
    c.set_defaults(func=cmd_compare)
    t = sub.add_parser("table", help="markdown table of peer and flapscape rates")
    t.add_argument("peers", help="output of `peers.py time`")
    t.add_argument("flapscape", help="output of `flapscape bench --json`")
    t.set_defaults(func=cmd_table)
    b = sub.add_parser("time", help="time numpy and JAX (float32)")
    b.add_argument("--n", type=int, nargs="+", default=[4096, 16384, 65536])
    b.add_argument("--steps", type=int, default=256)
    b.add_argument("--transient", type=int, default=1)
    b.add_argument("--average", type=int, default=1)
    b.add_argument("--peers", nargs="+", default=["numpy", "jax"])
    b.add_argument("--numpy-max-n", type=int, default=1 << 30)
    b.set_defaults(func=cmd_time)
    args = ap.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
