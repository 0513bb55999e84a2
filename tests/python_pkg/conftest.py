"""Shared helpers of the tests of the installed `flapscape` package: the
CLI binary (FLAPSCAPE_BIN, else target/release/flapscape) is the
independent truth the package is checked against."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = os.environ.get("FLAPSCAPE_BIN", str(ROOT / "target" / "release" / "flapscape"))

# Small numerics so every test runs in seconds on the CPU reference.
NUMERICS = {"steps": 48, "transient": "auto", "average": 2}


def cli(*args, ok=True):
    done = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True)
    if ok:
        assert done.returncode == 0, f"flapscape {' '.join(map(str, args))}: {done.stderr}"
    return done


def cli_store(tmp, spec, name="cli", precision="f64"):
    """`flapscape sweep SPEC --out DIR --backend cpu --precision PRECISION`."""
    path = tmp / f"{name}.json"
    path.write_text(json.dumps(spec))
    store = tmp / name
    cli("sweep", path, "--out", store, "--backend", "cpu", "--precision", precision)
    return store


@pytest.fixture(scope="session")
def bin_path():
    assert Path(BIN).exists(), f"{BIN}: build it with `cargo build --release`"
    return BIN
