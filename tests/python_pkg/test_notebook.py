"""examples/notebook.ipynb runs top to bottom (nbclient, a fresh kernel of
this venv), draws its figure, and names the most reversed design that the
CLI's own store and reduction give for the notebook's spec."""

import ast
import re
from pathlib import Path

import nbformat
import numpy as np
import pytest
import xarray as xr
from nbclient import NotebookClient

from conftest import ROOT, cli, cli_store

NOTEBOOK = ROOT / "examples" / "notebook.ipynb"


def notebook_spec(nb):
    """The dict the notebook assigns to `spec` (its source, not its run)."""
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for node in ast.parse(cell.source).body:
            if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == ["spec"]:
                return ast.literal_eval(node.value)
    raise AssertionError("the notebook assigns no `spec`")


def outputs(nb):
    text = []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream":
                text.append(out["text"])
    return "".join(text)


# jupyter_client and ipykernel's own deprecation notices are not about
# flapscape; everything else stays an error.
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_the_notebook_runs_and_finds_the_clis_most_reversed_design(tmp_path, bin_path, monkeypatch):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    figure = tmp_path / "notebook.png"
    monkeypatch.setenv("FLAPSCAPE_NOTEBOOK_FIGURE", str(figure))
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()

    # The figure: a PNG of the two panels.
    data = figure.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (width, height) == (1210, 462)

    # The CLI on the same spec: its reduced group's most negative ok ratio.
    store = cli_store(tmp_path, notebook_spec(nb))
    cli("reduce", store)
    red = xr.open_zarr(store, group="reduced")
    ratio = red.authority_ratio.where(red.status == 0)
    assert int((ratio < 0).sum()) > 0, "the notebook's spec must cross the zero contour"
    worst = ratio.where(ratio == ratio.min(), drop=True)
    want = (float(worst.freq[0]), float(worst.k0[0]), float(ratio.min()))

    text = outputs(nb)
    m = re.search(r"most reversed: freq = ([\d.]+) Hz, k0 = ([\d.e+-]+) µN·m/rad, authority ratio = (-[\d.]+)", text)
    assert m, text
    got = tuple(float(g) for g in m.groups())
    np.testing.assert_allclose(got, want, rtol=2e-3, atol=5e-4)
    n_rev = re.search(r"(\d+) of (\d+) ok designs reversed", text)
    assert n_rev and int(n_rev.group(1)) == int((ratio < 0).sum())
    # The notebook runs f32 and the CLI store f64: under auto steps a
    # borderline cell (an estimate near step_tol, a 32-step transient at the
    # edge of chaos) may end with another status on one side.
    assert abs(int(n_rev.group(2)) - int(ratio.notnull().sum())) <= max(1, int(ratio.notnull().sum()) // 100)
