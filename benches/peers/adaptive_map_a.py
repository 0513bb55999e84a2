#!/usr/bin/env python3
"""python-adaptive's Learner2D as the peer of flapscape's refinement on map (a)
of BENCHMARKS.md section 8: the linear hinge's authority ratio over
freq 50-300 Hz x k0 0.3-10 (log), driven by the numpy model of peers.py.

What a researcher would write: a Learner2D over (freq, log10 k0) whose
function is the authority ratio A / A_rigid, A = d(yaw)/d(kappa) at
kappa = 0.5 by the central difference of kappa 0.45 / 0.55 (the rule of
flapscape's reduce), the rigid twins' authority on the truth grid's
frequencies (simulated once, interpolated in freq). Points are asked in
batches (learner.ask(batch)) so each batch is one vectorised numpy call;
not-ok simulations give the value 0 (the level, so the learner looks there),
and a grid point is not ok when its nearest sample is not.

The truth is flapscape's uniform map (refine_bench --export DIR). After every
batch the learner's linear interpolant is read on the truth grid and the
sign classes (ratio < 0, >= 0, not ok) compared as refine_bench does. The
run stops when the class disagreement is at or below --target and no cell
that is ok in both differs more than one cell from the uniform zero contour,
or when --budget-s seconds have passed (scoring included). Prints one JSON
object; each history row splits the time into learner_s (ask/tell) and
model_s (numpy), the rest of wall_s is this script's scoring.

  adaptive_map_a.py TRUTH.json [--target 0.005] [--budget-s 180] [--batch 128]

The numpy model has no symmetry_broken status (a reduction of flapscape's
over kappa): those cells of the truth (status 4) stay a floor it cannot
reach, counted in the output as symmetry_broken_floor.

Numerics: 256 steps per cycle, 12 transient + 4 averaging cycles (MODEL.md
section 6's fixed defaults; flapscape's default settles each simulation
instead, so a few cells right at the contour may differ for that alone).
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peers  # noqa: E402

import adaptive  # noqa: E402
from scipy.interpolate import NearestNDInterpolator  # noqa: E402

KAPPA = (0.45, 0.55)
STEPS, TRANSIENT, AVERAGE = 256, 12, 4


def yaw_authority(cases):
    """d(yaw)/d(kappa) at 0.5 for each case dict (freq_hz, k0, hinge), and ok."""
    sims = [dict(c, kappa=k) for c in cases for k in KAPPA]
    const = peers.constants(sims, STEPS)
    out = peers.run_numpy(const, STEPS, TRANSIENT, AVERAGE, np.float32)
    yaw = np.asarray(out["yaw"], dtype=np.float64).reshape(len(cases), 2)
    ok = (np.asarray(out["status"]) == 0).reshape(len(cases), 2).all(axis=1)
    return (yaw[:, 1] - yaw[:, 0]) / (KAPPA[1] - KAPPA[0]), ok, len(sims)


def classes(values, ok):
    """0: ratio < 0, 1: ratio >= 0, 2: not ok (as refine_bench)."""
    c = np.where(values >= 0.0, 1, 0)
    return np.where(ok & np.isfinite(values), c, 2)


def compare(cu, cr):
    """Class disagreement, and cells ok in both that differ more than one cell
    from the uniform zero contour."""
    differ = int((cu != cr).sum())
    n0, n1 = cu.shape
    far = 0
    for a, b in zip(*np.nonzero((cu != cr) & (cu < 2) & (cr < 2))):
        nb = cu[max(a - 1, 0):a + 2, max(b - 1, 0):b + 2]
        if not ((nb < 2) & (nb != cu[a, b])).any():
            far += 1
    return differ, far


def status_of(learner, not_ok, grid, scale):
    """ok at each grid point: the nearest sample's (in the learner's scaled
    coordinates), as a researcher would mask a map from scattered samples."""
    pts = np.array(list(learner.data.keys())) / scale
    bad = {tuple(p) for p in not_ok}
    flags = np.array([tuple(p) not in bad for p in learner.data.keys()], dtype=float)
    near = NearestNDInterpolator(pts, flags)
    return near(grid / scale) > 0.5


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("truth")
    ap.add_argument("--target", type=float, default=0.005)
    ap.add_argument("--budget-s", type=float, default=180.0)
    ap.add_argument("--batch", type=int, default=128)
    args = ap.parse_args()
    with open(args.truth) as f:
        t = json.load(f)
    freq, k0 = np.array(t["freq"]), np.array(t["k0"])
    shape = (len(freq), len(k0))
    ratio_u = np.array([np.nan if x is None else x for x in t["authority_ratio"]]).reshape(shape)
    status_u = np.array(t["status"]).reshape(shape)
    cu = classes(ratio_u, status_u == 0)
    floor = int((status_u == 4).sum())

    t0 = time.perf_counter()
    model_s = 0.0
    rigid, rigid_ok, sims = yaw_authority([dict(freq_hz=f, hinge="rigid") for f in freq])
    model_s += time.perf_counter() - t0

    def ratio_of(points):
        fr = np.array([p[0] for p in points])
        a, ok, n = yaw_authority([dict(freq_hz=f, k0=10.0 ** y, hinge="linear") for f, y in points])
        ar = np.interp(fr, freq, rigid)
        rok = np.interp(fr, freq, rigid_ok.astype(float)) == 1.0
        r = a / ar
        good = ok & rok & np.isfinite(r)
        return np.where(good, np.clip(r, -3.0, 3.0), 0.0), good, n

    bounds = [(freq[0], freq[-1]), (math.log10(k0[0]), math.log10(k0[-1]))]
    learner = adaptive.Learner2D(lambda xy: 0.0, bounds=bounds)
    grid = np.array([(f, math.log10(k)) for f in freq for k in k0])
    scale = np.array([b[1] - b[0] for b in bounds])
    not_ok = []
    history = []
    learner_s = 0.0
    done = False
    while not done:
        ta = time.perf_counter()
        points, _ = learner.ask(args.batch)
        learner_s += time.perf_counter() - ta
        tm = time.perf_counter()
        values, good, n = ratio_of(points)
        model_s += time.perf_counter() - tm
        sims += n
        ta = time.perf_counter()
        learner.tell_many(points, values.tolist())
        learner_s += time.perf_counter() - ta
        not_ok.extend(p for p, g in zip(points, good) if not g)
        # Score on the truth grid: the linear interpolant's sign; a grid
        # point that is a not-ok sample's nearest node is not ok.
        ip = learner.interpolator()
        vr = np.asarray(ip(grid)).reshape(shape)
        ok_r = status_of(learner, not_ok, grid, scale).reshape(shape)
        differ, far = compare(cu, classes(vr, ok_r))
        wall = time.perf_counter() - t0
        history.append(dict(points=learner.npoints, simulations=sims, wall_s=wall,
                            learner_s=learner_s, model_s=model_s,
                            class_differs=differ, class_differs_fraction=differ / cu.size,
                            ok_both_differ_beyond_one_cell=far))
        print(f"{learner.npoints} points, {sims} sims, {wall:.1f} s: "
              f"differs {differ} ({differ / cu.size:.4f}), far {far}", file=sys.stderr)
        done = (differ / cu.size <= args.target and far == 0) or wall > args.budget_s
    last = history[-1]
    json.dump(dict(learner="adaptive.Learner2D (default loss)", adaptive=adaptive.__version__,
                   numpy=np.__version__, batch=args.batch, target=args.target,
                   reached=last["class_differs_fraction"] <= args.target
                   and last["ok_both_differ_beyond_one_cell"] == 0,
                   finest_cells=int(cu.size), symmetry_broken_floor=floor,
                   last=last, history=history), sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
