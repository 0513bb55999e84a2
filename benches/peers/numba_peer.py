#!/usr/bin/env python3
"""The flapscape wing model as a numba peer: one simulation written with
float32 scalars, `@njit(parallel=True, fastmath=True)` with `prange` over
simulations (the way a researcher would make the numpy version fast).

Same model, step grid, cycle means and summary fields as peers.py (whose
`constants`, `sweep_cases`, `summarise` and helpers it uses): the check
(`run.sh`) compares it with flapscape's f64 reference like the other peers.

Usage:
  numba_peer.py check CASES.json        {"numba_f32": [summaries]}, JSON
  numba_peer.py time --n 65536 --hinge stop --transient 8 --average 4
                                        simulation-steps/s (best of --repeat), JSON
  numba_peer.py ratio NUMBA.json BENCH.json
                                        markdown: flapscape (`bench --json`) / numba
"""

import argparse
import json
import math
import os
import sys
import time

import numba
import numpy as np
from numba import njit, prange

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peers  # noqa: E402

T = np.float32
COLS = [
    "mmax", "kt", "inertia_stroke", "inertia_pitch", "inertia_cross", "c_s2",
    "c_s3", "c_p2", "c_q4", "root_offset", "k0", "stop_coef", "psi0",
    "inv_width", "rigid", "span", "dickinson", "cop_moving", "c_cs2", "am_v2",
    "am_v1", "am_w1", "am_w0", "am_wp", "n1", "h1", "h2", "dtheta1", "dtheta2",
    "inv_period",
]
# Column indices, as compile-time constants.
(MMAX, KT, IS, IP, IC, CS2, CS3, CP2, CQ4, D, K0, SC, PSI0, IW, RIGID, SPAN,
 DK, COP, CCS2, V2, V1, W1, W0, WP, N1, H1, H2, DT1, DT2, INV_P) = range(len(COLS))
# Accumulated fields (per simulation): lift, drag_abs, yaw, power,
# power_aero, phi, psi_abs, phi_max, phi_min, psi_max.
NACC = 10
PI = T(math.pi)


@njit(fastmath=True, inline="always", cache=True)
def softplus(x):
    return max(x, T(0.0)) + math.log(T(1.0) + math.exp(-abs(x)))


@njit(fastmath=True, inline="always", cache=True)
def rhs(c, fl, phi, psi, dphi, dpsi, m_act):
    """dy/dt (4) and the loads (5) at one state, peers.rhs in scalars."""
    sp = math.sin(psi)
    cp = math.cos(psi)
    cd = T(1.9) + T(1.5) * (cp * cp - sp * sp)
    cl_signed = T(3.6) * sp * cp
    cn = cl_signed * sp + cd * cp
    s = T(-1.0) if dphi < T(0.0) else T(1.0)
    alpha = T(0.5) * PI - s * psi
    if fl[2] and c[DK] != 0.0:
        a_deg = alpha * T(180.0 / math.pi)
        cl_d = T(0.225) + T(1.58) * math.sin((T(2.13) * a_deg - T(7.2)) * T(math.pi / 180.0))
        cd_d = T(1.92) - T(1.55) * math.cos((T(2.04) * a_deg - T(9.82)) * T(math.pi / 180.0))
        cn = cl_d * math.cos(alpha) + cd_d * math.sin(alpha)
        cl_signed = s * cl_d
        cd = cd_d
    p2 = c[CP2]
    if fl[3] and c[COP] != 0.0:
        p2 = c[CCS2] * (T(0.82) * abs(alpha) / PI + T(0.05))
    q = dphi * abs(dphi)
    drag_torque = q * cd * c[CS3]
    q_phi = m_act - c[KT] * phi - drag_torque
    pitch_moment = q * cn * p2 - c[CQ4] * dpsi * abs(dpsi)
    tau = c[K0] * psi
    if fl[0]:
        w = c[IW]
        tau += c[SC] * (softplus((psi - c[PSI0]) * w) - softplus((-psi - c[PSI0]) * w))
    q_psi = -tau + pitch_moment
    ip = c[IP]
    ic = c[IC]
    ip_sc = ip * sp * cp
    r1 = q_phi - T(2.0) * ip_sc * dphi * dpsi - ic * sp * dpsi * dpsi
    r2 = q_psi + ip_sc * dphi * dphi
    j = c[IS] + ip * sp * sp
    am = fl[4] and c[V2] != 0.0
    if am:
        r1 = r1 + c[V2] * sp * cp * dphi * dpsi
        r2 = r2 - c[W1] * sp * dphi * dpsi
        j = j + c[V2] * cp * cp
        ic = ic + c[W1]
        ip = ip + c[WP]
    icc = ic * cp
    if c[RIGID] != 0.0:
        ddphi = r1 / j
        ddpsi = T(0.0)
    else:
        inv_det = T(1.0) / (j * ip - icc * icc)
        ddphi = (ip * r1 + icc * r2) * inv_det
        ddpsi = (icc * r1 + j * r2) * inv_det
    drag = q * cd * c[CS2]
    lift = q * cl_signed * c[CS2]
    stroke_moment = drag_torque
    if am:
        a_s = ddphi * cp - dphi * dpsi * sp
        force = c[V1] * a_s - c[W0] * ddpsi
        lift = lift + sp * force
        drag = drag + cp * force
        stroke_moment = drag_torque + cp * (c[V2] * a_s - c[W1] * ddpsi)
    yaw = stroke_moment
    if fl[1] and c[D] != 0.0:
        yaw = stroke_moment + c[D] * math.cos(phi) * drag
    return (dphi, dpsi, ddphi, ddpsi,
            lift, drag, yaw, m_act * dphi, -drag_torque * dphi + pitch_moment * dpsi)


@njit(fastmath=True, inline="always", cache=True)
def one(c, fl, steps, transient, average, total, sig):
    """Integrate one simulation; `total` gets the averaged cycles' means,
    `sig` the last two stats cycles' (lift, drag_abs, yaw, phi_pp) means;
    returns whether it diverged."""
    cycles = transient + average
    first_stats = min(transient, max(cycles - 2, 0))
    phi = psi = dphi = dpsi = T(0.0)
    acc = np.empty(NACC, np.float32)
    diverged = False
    n1 = int(c[N1])
    for k in range(NACC):
        total[k] = T(0.0)
    total[7] = T(-1e30)
    total[8] = T(1e30)
    for k in range(8):
        sig[k] = T(0.0)
    for cycle in range(cycles):
        stats = cycle >= first_stats
        for k in range(NACC):
            acc[k] = T(0.0)
        acc[7] = T(-1e30)
        acc[8] = T(1e30)
        m_start = c[MMAX]
        for jj in range(steps):
            first = jj < n1
            h = c[H1] if first else c[H2]
            dth = c[DT1] if first else c[DT2]
            jf = T(jj)
            th0 = jf * c[DT1] if first else PI + (jf - c[N1]) * c[DT2]
            wt = T(0.5) * (c[H1] + c[H2]) if (jj == 0 or jj == n1) else h
            m_mid = c[MMAX] * math.cos(th0 + T(0.5) * dth)
            m_end = c[MMAX] * math.cos(th0 + dth)
            a1, b1, c1, d1, lift, drag, yaw, power, power_aero = rhs(
                c, fl, phi, psi, dphi, dpsi, m_start)
            hh = T(0.5) * h
            a2, b2, c2, d2, _, _, _, _, _ = rhs(
                c, fl, phi + hh * a1, psi + hh * b1, dphi + hh * c1, dpsi + hh * d1, m_mid)
            a3, b3, c3, d3, _, _, _, _, _ = rhs(
                c, fl, phi + hh * a2, psi + hh * b2, dphi + hh * c2, dpsi + hh * d2, m_mid)
            a4, b4, c4, d4, _, _, _, _, _ = rhs(
                c, fl, phi + h * a3, psi + h * b3, dphi + h * c3, dpsi + h * d3, m_end)
            if stats:
                acc[0] += wt * lift
                acc[1] += wt * abs(drag)
                acc[2] += wt * yaw
                acc[3] += wt * power
                acc[4] += wt * power_aero
                acc[5] += wt * phi
                acc[6] += wt * abs(psi)
                acc[7] = max(acc[7], phi)
                acc[8] = min(acc[8], phi)
                acc[9] = max(acc[9], abs(psi))
            s6 = h / T(6.0)
            phi = phi + s6 * (a1 + T(2.0) * (a2 + a3) + a4)
            psi = psi + s6 * (b1 + T(2.0) * (b2 + b3) + b4)
            dphi = dphi + s6 * (c1 + T(2.0) * (c2 + c3) + c4)
            dpsi = dpsi + s6 * (d1 + T(2.0) * (d2 + d3) + d4)
            m_start = m_end
            # fastmath assumes finite values: test the bits, not isfinite.
            if not (abs(psi) <= PI and abs(phi) < T(3e38) and abs(dphi) < T(3e38)
                    and abs(dpsi) < T(3e38)):
                diverged = True
        if stats:
            ip = c[INV_P]
            for k in range(4):
                sig[k] = sig[4 + k]
            sig[4] = acc[0] * ip
            sig[5] = acc[1] * ip
            sig[6] = T(2.0) * acc[2] * ip
            sig[7] = acc[7] - acc[8]
            if cycle >= transient:
                for k in range(7):
                    total[k] += acc[k] * ip
                total[7] = max(total[7], acc[7])
                total[8] = min(total[8], acc[8])
                total[9] = max(total[9], acc[9])
    return diverged


@njit(parallel=True, fastmath=True, cache=True)
def run_all(consts, fl, steps, transient, average, total, sig, diverged):
    for i in prange(consts.shape[0]):
        diverged[i] = one(consts[i], fl, steps, transient, average, total[i], sig[i])


def run_numba(const, steps, transient, average, tol=1e-3):
    """Every simulation of `const` (peers.constants); peers.summarise's dict."""
    n = const["mmax"].shape[0]
    consts = np.empty((n, len(COLS)), np.float32)
    for k, name in enumerate(COLS):
        consts[:, k] = const[name].astype(np.float32)
    f = peers.batch_flags(const)
    fl = np.array([f["stop"], f["offset"], f["dickinson"], f["cop"], f["added_mass"]],
                  np.bool_)
    total = np.zeros((n, NACC), np.float32)
    sig = np.zeros((n, 8), np.float32)
    diverged = np.zeros(n, np.bool_)
    run_all(consts, fl, steps, transient, average, total, sig, diverged)
    tot = {k: total[:, i] for i, k in enumerate(peers.ACC)}
    tot.update(phi_max=total[:, 7], phi_min=total[:, 8], psi_max=total[:, 9])
    prev_sig = tuple(sig[:, k] for k in range(4))
    last_sig = tuple(sig[:, 4 + k] for k in range(4))
    c32 = peers.cast(const, np.float32)
    with np.errstate(all="ignore"):
        return peers.summarise(np, c32, tot, prev_sig, last_sig, T(average), diverged, tol)


def cmd_check(args):
    spec = json.load(open(args.cases))
    st, tr, av = spec["steps"], spec["transient"], spec["average"]
    const = peers.constants(spec["cases"], st)
    json.dump({"numba_f32": peers.to_records(run_numba(const, st, tr, av))}, sys.stdout, indent=1)
    print()


def cmd_time(args):
    st, tr, av = args.steps, args.transient, args.average
    rows = []
    for n in args.n:
        cases = [{**c, "hinge": args.hinge} for c in peers.sweep_cases(n)]
        const = peers.constants(cases, st)
        run_numba(peers.constants(cases[:64], st), st, 1, 1)  # compile
        best, best_cpu = math.inf, math.inf
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            run_numba(const, st, tr, av)
            best = min(best, time.perf_counter() - t0)
            best_cpu = min(best_cpu, time.process_time() - c0)
        work = n * st * (tr + av)
        cores = os.cpu_count() or 1
        rows.append(dict(n=n, peer="numba_f32", case=args.hinge, seconds=best,
                         sim_steps_per_s=work / best, cpu_seconds=best_cpu,
                         cpu_rate=work / best_cpu * cores))
        print(f"numba_f32 {args.hinge} n={n}: {best:.2f} s wall, {best_cpu:.2f} s CPU",
              file=sys.stderr)
    json.dump(dict(steps=st, transient=tr, average=av, numba=numba.__version__,
                   numpy=np.__version__, threads=numba.get_num_threads(), rows=rows),
              sys.stdout, indent=1)
    print()


def cmd_ratio(args):
    nb = json.load(open(args.numba))
    fs = json.load(open(args.flapscape))
    print(f"numba {nb['numba']} ({nb['threads']} threads), steps {nb['steps']}, cycles "
          f"{nb['transient']} + {nb['average']}; flapscape SIMD level {fs.get('simd_level')}")
    print()
    print("| N | path | wall s | steps/s (wall) | steps/s (CPU time x cores) | / numba (wall) | / numba (CPU time) |")
    print("|---|---|---|---|---|---|---|")
    for r in nb["rows"]:
        print(f"| {r['n']} | numba_f32 | {r['seconds']:.2f} | {r['sim_steps_per_s']:.3g} | "
              f"{r['cpu_rate']:.3g} | 1 | 1 |")
        for b in fs["rows"]:
            if b["n"] == r["n"] and b["case"] == r["case"]:
                print(f"| {b['n']} | {b['backend']} | {b['seconds']:.2f} | {b['sim_steps_per_s']:.3g} | "
                      f"{b['cpu_rate']:.3g} | {b['sim_steps_per_s'] / r['sim_steps_per_s']:.3g} | "
                      f"{b['cpu_rate'] / r['cpu_rate']:.3g} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("check", help="summaries of the cases in a JSON file")
    a.add_argument("cases")
    a.set_defaults(func=cmd_check)
    b = sub.add_parser("time", help="time the numba peer (float32)")
    b.add_argument("--n", type=int, nargs="+", default=[65536])
    b.add_argument("--hinge", default="stop", choices=["linear", "stop", "rigid"])
    b.add_argument("--steps", type=int, default=256)
    b.add_argument("--transient", type=int, default=8)
    b.add_argument("--average", type=int, default=4)
    b.add_argument("--repeat", type=int, default=3)
    b.set_defaults(func=cmd_time)
    r = sub.add_parser("ratio", help="flapscape bench rows against the numba timing")
    r.add_argument("numba", help="output of `numba_peer.py time`")
    r.add_argument("flapscape", help="output of `flapscape bench --json`")
    r.set_defaults(func=cmd_ratio)
    args = ap.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
