"""flapscape: passively pitching flapping wings, from Python.

The same library as the ``flapscape`` command line, called directly: every
function here parses with the CLI's spec parser and runs the CLI's
backends, sweeps, store and reductions (the Rust extension
``flapscape._core``); this module only turns their results into ``dict``\\ s
and :class:`xarray.Dataset`\\ s.

Names and units are those of the CLI and of :func:`parameters`: ``freq`` in
Hz, angles (``stop``, ``phi_pp`` inputs) in degrees, torques in µN·m,
stiffnesses in µN·m/rad, lengths in mm; results in MODEL.md units (mN,
µN·m, rad, mW).

Long calls release the GIL, ``Ctrl-C`` stops them (``KeyboardInterrupt``)
within about a second, and bad input raises :class:`SpecError` (a
``ValueError``) naming the field, the value and the allowed range.
"""

from __future__ import annotations

import json
import os
import sys
import time
import warnings
from typing import Any, Dict, List, Mapping, Optional, Union, overload

import numpy as np
import xarray as xr

from . import _core
from ._core import SpecError

__all__ = ["SpecError", "PlausibilityWarning", "simulate", "sweep", "open", "reduce", "parameters", "DEFAULT_CHUNK"]
__version__: str = _core.__version__

#: Simulations per chunk of a sweep (the CLI's ``--chunk`` default).
DEFAULT_CHUNK = 32768

PathLike = Union[str, "os.PathLike[str]"]

# The rigid twins of in-memory sweeps, by sweep identity, for reduce(ds).
_RIGID: Dict[str, xr.Dataset] = {}
_RIGID_KEEP = 16


def _json_default(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, tuple):
        return list(x)
    raise TypeError(f"{type(x).__name__} is not a number, string, list or dict")


def _spec_text(spec: Mapping[str, Any]) -> str:
    try:
        return json.dumps(dict(spec), default=_json_default)
    except (TypeError, ValueError) as e:
        raise SpecError(f"the spec cannot be written as JSON: {e}") from None


def _to_xarray(rec: Dict[str, Any]) -> xr.Dataset:
    """A record of ``_core`` as the Dataset xarray.open_zarr gives for the store."""
    coords = {}
    dims = []
    for d in rec["dims"]:
        attrs = json.loads(d["attrs"])
        if "labels" in d:
            values = np.arange(len(d["labels"]), dtype=np.uint8)
        else:
            values = d["values"]
        coords[d["name"]] = xr.Variable((d["name"],), values, attrs)
        dims.append(d["name"])
    data_vars = {}
    for v in rec["vars"]:
        attrs = json.loads(v["attrs"])
        data = v["data"]
        if "flag_values" in attrs:  # a coded variable (edge): int8, as stored
            data = np.where(np.isnan(data), -128, data).astype(np.int8)
        elif v.get("dtype") == "float32":  # an f32 sweep's summary field, as stored
            data = data.astype(np.float32)
        data_vars[v["name"]] = xr.Variable(dims, data, attrs)
    data_vars["status"] = xr.Variable(dims, rec["status"], json.loads(rec["status_attrs"]))
    return xr.Dataset(data_vars, coords=coords, attrs=json.loads(rec["attrs"]))


def _to_record(ds: xr.Dataset) -> Dict[str, Any]:
    """The inverse of :func:`_to_xarray`."""
    if "status" not in ds:
        raise ValueError("not a flapscape dataset: it has no `status` variable")
    dims = []
    for name in ds["status"].dims:
        c = ds[name]
        attrs = dict(c.attrs)
        d: Dict[str, Any] = {"name": str(name), "attrs": json.dumps(attrs, default=_json_default)}
        if "flag_meanings" in attrs:
            meanings = str(attrs["flag_meanings"]).split(" ")
            d["labels"] = [meanings[int(k)] for k in c.values]
        else:
            d["values"] = np.ascontiguousarray(c.values, dtype=np.float64)
        dims.append(d)
    order = list(ds["status"].dims)
    vars_ = []
    for name, v in ds.data_vars.items():
        if name == "status":
            continue
        data = np.ascontiguousarray(v.transpose(*order).values, dtype=np.float64)
        vars_.append(
            {"name": str(name), "attrs": json.dumps(dict(v.attrs), default=_json_default), "data": data}
        )
    return {
        "dims": dims,
        "vars": vars_,
        "status": np.ascontiguousarray(ds["status"].transpose(*order).values, dtype=np.uint8),
        "attrs": json.dumps(dict(ds.attrs), default=_json_default),
    }


class _Progress:
    """A one-line progress bar on stderr (terminals and notebooks both
    honour the carriage return): simulations done, rate, time left."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.t0 = time.monotonic()
        self.shown = False

    def __call__(self, done: int, total: int) -> None:
        elapsed = time.monotonic() - self.t0
        frac = done / total if total else 1.0
        width = 30
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        rate = done / elapsed if elapsed > 0 else 0.0
        left = (total - done) / rate if rate > 0 else float("nan")
        eta = f"{left:.0f} s" if left == left else "?"
        sys.stderr.write(
            f"\r{self.label} [{bar}] {done}/{total} sims {frac:6.1%} {rate:,.0f}/s ETA {eta}  "
        )
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


def simulate(
    *,
    precision: str = "f64",
    trace: bool = False,
    **spec: Any,
) -> Dict[str, Any]:
    """Integrate one wing and return its summary, as ``flapscape simulate --json``.

    Keywords are the spec keys (see :func:`parameters`) in the CLI's units:
    ``freq`` (Hz), ``kappa`` (1), ``k0`` (µN·m/rad), ``stop`` (degree; giving
    it selects the stop hinge), ``hinge`` ("linear", "stop", "rigid"),
    numerics such as ``steps``, ``transient`` ("auto" or cycles),
    ``average`` (cycles), and ``backend`` ("auto", "gpu", "cpu"; default
    auto). ``precision`` is the CPU arithmetic: "f64" (the reference),
    "f32" or "f32x8" (SIMD lanes).

    Returns a dict with the ``simulate --json`` fields and values (bit for
    bit): ``lift``, ``drag_abs`` (mN), ``lift_to_drag`` (1), ``yaw``
    (µN·m, the wing pair), ``phi_pp``, ``phi_mean``, ``psi_max``,
    ``psi_abs_mean`` (rad), ``power``, ``power_aero`` (mW), the error bars
    ``*_err``, ``periodicity``, ``settle_distance``, ``period``, ``cycles``
    and ``status`` ("ok", "not_periodic", "diverged"). A diverged run's
    fields are NaN (``null`` in the JSON). With ``trace=True`` the dict also
    holds ``trace``: an :class:`xarray.Dataset` over ``t`` (ms since the
    start of the averaging window) of the averaged cycles from the CPU
    reference: ``phi``, ``psi`` (rad), ``dphi``, ``dpsi`` (rad/ms),
    ``m_act``, ``yaw_moment`` (µN·m), ``lift``, ``drag`` (mN) — the
    ``--trace`` CSV columns.

    Raises :class:`SpecError` for an unknown key or a value out of range,
    and warns with :class:`PlausibilityWarning` on a likely unit slip
    (``freq=0.12``: did you mean 120 Hz?).
    """
    text = _spec_text(spec)
    _warn_implausible(text)
    summary, cols, backend = _core.simulate(text, precision, bool(trace))
    if cols is not None:
        (tname, tunits, tlong, t), *rest = cols
        summary["trace"] = xr.Dataset(
            {name: xr.Variable(("t",), v, {"units": u, "long_name": ln}) for name, u, ln, v in rest},
            coords={"t": xr.Variable(("t",), t, {"units": tunits, "long_name": tlong})},
            attrs={"backend": backend},
        )
    return summary


def _load_spec(spec: Union[Mapping[str, Any], PathLike]) -> str:
    if isinstance(spec, Mapping):
        return _spec_text(spec)
    path = os.fspath(spec)
    with open_file(path, "rb") as f:
        raw = f.read()
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SpecError(f"{path}: not UTF-8 text: invalid byte at offset {e.start}") from None


open_file = open  # the builtin, before `open` below shadows it


class PlausibilityWarning(UserWarning):
    """A value inside its range that is probably a unit slip (``freq`` below
    1 Hz, a stop angle under 3° or not wider than its smoothing width); the
    message names the field and the likely meant value, as the CLI's
    stderr warning does."""


def _warn_implausible(text: str) -> None:
    for message in _core.plausibility(text):
        warnings.warn(message, PlausibilityWarning, stacklevel=3)


def sweep(
    spec: Union[Mapping[str, Any], PathLike],
    out: Optional[PathLike] = None,
    backend: Optional[str] = None,
    precision: Optional[str] = None,
    progress: bool = True,
    *,
    chunk: int = DEFAULT_CHUNK,
) -> xr.Dataset:
    """Run a sweep spec and return it as an :class:`xarray.Dataset`.

    ``spec`` is a dict of spec keys (as a spec file's JSON: a scalar fixes a
    parameter; a list, ``{"linspace": [a, b, n]}`` or ``{"logspace": [a, b,
    n]}`` makes an axis, in user units: ``freq`` Hz, angles degrees, torques
    µN·m, stiffnesses µN·m/rad) or the path of a JSON spec file.

    With ``out``, the store is written exactly as ``flapscape sweep SPEC
    --out OUT`` does (chunk by chunk, identity-checked); a store that
    holds the same sweep, interrupted or finished, is resumed (a different
    spec is refused), and the result is ``open(out)``. Without ``out`` the
    sweep runs in memory and the Dataset has the variables, coordinates,
    attributes and values the store would give; with ``authority_ratio``
    its rigid twins are kept for :func:`reduce`.

    ``backend`` ("auto", "gpu", "cpu") overrides the spec's; ``precision``
    ("f64" default, "f32", "f32x8") is the CPU arithmetic. ``progress``
    shows a bar on stderr. ``chunk`` is the simulations per chunk (a store
    keeps the size it was made with). ``KeyboardInterrupt`` stops the run
    within about a second (a store at a chunk boundary: call again to
    resume).

    Variables (over the spec's axes, in file order): ``lift``,
    ``drag_abs`` (mN), ``lift_to_drag``, ``yaw`` (µN·m), ``phi_pp``,
    ``phi_mean``, ``psi_max``, ``psi_abs_mean`` (rad), ``power``,
    ``power_aero`` (mW), their error bars, ``periodicity``,
    ``settle_distance``, ``period``, ``cycles`` and ``status`` (0 ok, 1
    not_periodic, 2 diverged). A ``hinge`` axis holds codes 0…n−1 named by
    its ``flag_meanings``.
    """
    text = _load_spec(spec)
    _warn_implausible(text)
    bar = _Progress("sweep") if progress else None
    try:
        got = _core.sweep(
            text,
            None if out is None else os.fspath(out),
            backend,
            precision or "f64",
            int(chunk),
            bar,
        )
    finally:
        if bar is not None:
            bar.close()
    if out is not None:
        return _open_group(os.fspath(out), "")
    assert got is not None
    rec, rigid = got
    ds = _to_xarray(rec)
    if rigid is not None:
        _RIGID[ds.attrs["identity"]] = _to_xarray(rigid)
        while len(_RIGID) > _RIGID_KEEP:
            del _RIGID[next(iter(_RIGID))]
    return ds


def _open_group(path: str, group: str) -> xr.Dataset:
    ds = _to_xarray(_core.read(path, group))
    ds.encoding["source"] = path
    ds.encoding["group"] = group
    return ds


@overload
def open(path: PathLike, group: str = "") -> xr.Dataset: ...
@overload
def open(path: PathLike, group: None) -> "xr.DataTree": ...
def open(path: PathLike, group: Optional[str] = "") -> Union[xr.Dataset, "xr.DataTree"]:
    """Open group ``group`` of the finished store ``path`` as an
    :class:`xarray.Dataset`: ``""`` the sweep, ``"rigid"`` its rigid twins,
    ``"reduced"``, ``"reduced/operating_point"``. ``group=None`` gives an
    :class:`xarray.DataTree` of every finished group. Every chunk is read
    and checksum-verified; no warnings. The values are in memory (numpy).
    """
    p = os.fspath(path)
    if group is None:
        tree = {}
        for g in _core.groups(p):
            try:
                tree["/" + g] = _to_xarray(_core.read(p, g))
            except ValueError:
                if g == "":
                    raise
        return xr.DataTree.from_dict(tree)
    return _open_group(p, group)


def reduce(
    ds_or_path: Union[xr.Dataset, PathLike],
    operating_point: Optional[str] = None,
    *,
    rigid: Optional[xr.Dataset] = None,
) -> xr.Dataset:
    """The reductions of ``flapscape reduce``: ``authority`` (µN·m per unit
    κ, ∂τ_yaw/∂κ at κ = 0.5), ``lift_to_drag`` at κ = 0.5, and with rigid
    twins ``authority_ratio`` and ``rigid_authority``, each with its error
    bar ``*_err``, and ``status``, over the sweep's axes without ``kappa``.

    ``ds_or_path`` is a store path (its groups ``reduced/`` and, with
    ``operating_point``, ``reduced/operating_point/`` are written, as the
    CLI does) or a sweep Dataset (from :func:`sweep` or :func:`open`; its
    rigid twins are found in its store or its in-memory run, or given as
    ``rigid``). ``operating_point`` ("max-lift-to-drag", "max-stroke")
    returns the operating-point reduction instead: per design the ``freq``
    (Hz) of the criterion's maximum at κ = 0.5 and the values there.
    """
    if isinstance(ds_or_path, xr.Dataset):
        ds = ds_or_path
        source = ds.encoding.get("source")
        if rigid is None and source is not None and ds.encoding.get("group") == "":
            if "rigid" in _core.groups(source):
                rigid = _open_group(source, "rigid")
        if rigid is None:
            rigid = _RIGID.get(ds.attrs.get("identity", ""))
        red, op = _core.reduce_records(
            _to_record(ds), None if rigid is None else _to_record(rigid), operating_point
        )
        if op is not None:
            return _to_xarray(op)
        return _to_xarray(red)
    p = os.fspath(ds_or_path)
    _core.reduce_store(p, operating_point)
    return _open_group(p, "reduced/operating_point" if operating_point else "reduced")


def parameters() -> List[Dict[str, Any]]:
    """The parameter table: one dict per spec key (physical parameters,
    then numerics) with ``name``, ``kind``, ``symbol``, ``unit`` (UDUNITS),
    ``unit_text``, ``default`` (in that unit), ``range`` (in words),
    ``bounds`` (``min``, ``max``, ``min_open``, ``max_open``), ``doc``, ``why`` (why
    the range ends there) and ``rigid`` (whether a rigid twin depends on it).
    """
    rows: List[Dict[str, Any]] = json.loads(_core.parameters())
    return rows
