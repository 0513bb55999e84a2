"""flapscape.sweep / open / reduce against the CLI's store and reductions."""

import shutil

import numpy as np
import pytest
import xarray as xr

import flapscape
from conftest import NUMERICS, cli, cli_store

SPEC = {
    "freq": [90, 120, 150],
    "kappa": [0.45, 0.5, 0.55],
    "hinge": ["linear", "stop"],
    "stop": 40,
    **NUMERICS,
    "authority_ratio": True,
}
# Attributes that differ between any two runs of the same sweep.
RUN_ATTRS = {"timings"}


def open_zarr(path, group=None):
    """xarray's own reader: the independent view of the store (pytest runs
    with -W error, so a warning about the store fails the test)."""
    return xr.open_zarr(path, group=group, consolidated=False).load()


def assert_same(got, want, skip_attrs=RUN_ATTRS):
    """Every variable, coordinate and attribute equal (NaN equal to NaN)."""
    assert sorted(got.data_vars) == sorted(want.data_vars)
    if "flapscape_variables" in want.attrs:  # the store's order
        assert list(got.data_vars) == [*want.attrs["flapscape_variables"], "status"]
    assert list(got.dims) == list(want.dims)
    for name in list(want.data_vars) + list(want.coords):
        np.testing.assert_array_equal(got[name].values, want[name].values, err_msg=name)
        assert got[name].dtype == want[name].dtype, name
        assert got[name].dims == want[name].dims, name
        assert got[name].attrs == want[name].attrs, name
    keys = set(want.attrs) - skip_attrs - {"flapscape_format", "flapscape_finished", "flapscape_variables"}
    assert set(got.attrs) - skip_attrs == keys
    for k in keys:
        assert got.attrs[k] == want.attrs[k], k


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory, bin_path):
    tmp = tmp_path_factory.mktemp("sweep")
    store = cli_store(tmp, SPEC)
    cli("reduce", store, "--operating-point", "max-lift-to-drag")
    return store


@pytest.fixture(scope="module")
def memory():
    return flapscape.sweep(SPEC, backend="cpu", precision="f64", progress=False)


def test_in_memory_sweep_equals_the_cli_store(cli_run, memory):
    want = open_zarr(cli_run)
    assert_same(memory, want, RUN_ATTRS | {"backend", "backends"})
    assert memory.attrs["identity"] == want.attrs["identity"]
    assert memory["hinge"].attrs["flag_meanings"] == "linear stop"
    assert memory["yaw"].attrs["units"] == "uN m"
    assert int((memory["status"] == 0).sum()) > 0


def test_open_equals_xarray_open_zarr(cli_run):
    for group in ["", "rigid", "reduced", "reduced/operating_point"]:
        got = flapscape.open(cli_run, group)
        assert_same(got, open_zarr(cli_run, group or None), set())


def test_open_keeps_an_f32_stores_types(tmp_path):
    """A sweep in f32 stores its summary fields as float32 (the lanes'
    values exactly); open gives them back as float32, as xarray does."""
    store = cli_store(tmp_path, SPEC, "f32", precision="f32")
    for group in ["", "rigid"]:
        got = flapscape.open(store, group)
        assert got["yaw"].dtype == np.float32, group
        assert_same(got, open_zarr(store, group or None), set())


def test_an_in_memory_f32_sweep_has_the_stores_types(tmp_path):
    """In memory, an f32 sweep (and its rigid twins) gives back what its
    store would: the summary fields as float32, the same values."""
    store = cli_store(tmp_path, SPEC, "f32", precision="f32")
    ds = flapscape.sweep(SPEC, backend="cpu", precision="f32", progress=False)
    assert ds["yaw"].dtype == np.float32
    assert_same(ds, open_zarr(store), RUN_ATTRS | {"backend", "backends"})
    rigid = flapscape._RIGID[ds.attrs["identity"]]
    assert_same(rigid, open_zarr(store, "rigid"), RUN_ATTRS | {"backend", "backends"})


def test_open_tree_has_every_group(cli_run):
    tree = flapscape.open(cli_run, None)
    assert set(tree.groups) >= {"/", "/rigid", "/reduced", "/reduced/operating_point"}


def test_sweep_into_a_store_equals_the_cli_store(cli_run, tmp_path):
    out = tmp_path / "py"
    ds = flapscape.sweep(SPEC, out=out, backend="cpu", progress=False)
    assert_same(ds, open_zarr(cli_run), RUN_ATTRS | {"backend", "backends"})
    # A second call finds the finished store and returns it.
    again = flapscape.sweep(SPEC, out=out, backend="cpu", progress=False)
    np.testing.assert_array_equal(again["yaw"].values, ds["yaw"].values)
    # A different spec is refused, naming the difference.
    with pytest.raises(ValueError, match="freq"):
        flapscape.sweep({**SPEC, "freq": [90, 120]}, out=out, backend="cpu", progress=False)


def test_reduce_in_memory_and_on_a_store_equal_the_cli(cli_run, memory, tmp_path):
    want = open_zarr(cli_run, "reduced")
    assert_same(flapscape.reduce(memory), want, {"sweep_identity"} | RUN_ATTRS)
    op_want = open_zarr(cli_run, "reduced/operating_point")
    assert_same(flapscape.reduce(memory, "max-lift-to-drag"), op_want, {"sweep_identity"})
    copy = tmp_path / "copy"
    shutil.copytree(cli_run, copy)
    shutil.rmtree(copy / "reduced")
    assert_same(flapscape.reduce(copy), want, set())
    assert_same(flapscape.reduce(copy, "max-lift-to-drag"), op_want, set())
    # A Dataset opened from the store finds its rigid twins there.
    assert_same(flapscape.reduce(flapscape.open(copy)), want, set())
    assert "authority_ratio" in want


def test_progress_bar_and_its_silence(capfd):
    spec = {"freq": [100, 120], "kappa": [0.45, 0.55], **NUMERICS}
    flapscape.sweep(spec, backend="cpu", progress=True)
    err = capfd.readouterr().err
    assert "sweep [" in err and "4/4 sims" in err
    flapscape.sweep(spec, backend="cpu", progress=False)
    assert capfd.readouterr().err == ""
