"""Bad input raises SpecError (a ValueError) naming field, value and range,
as the CLI does; missing stores raise FileNotFoundError."""

import pytest

import flapscape
from conftest import cli


def test_spec_error_is_a_value_error():
    assert issubclass(flapscape.SpecError, ValueError)


@pytest.mark.parametrize(
    "kw, words",
    [
        ({"freq": 1e9}, ["freq", "1000000000", "[0.1, 10000]"]),
        ({"kappa": 0}, ["kappa", "0", "[0.01, 0.99]"]),
        ({"frq": 100}, ["unknown key", "frq"]),
        ({"steps": 2.5}, ["steps", "2.5"]),
        ({"hinge": "soft"}, ["hinge", "soft"]),
        ({"backend": "tpu"}, ["backend", "tpu"]),
    ],
)
def test_simulate_names_field_value_range(kw, words, bin_path):
    with pytest.raises(flapscape.SpecError) as e:
        flapscape.simulate(**kw)
    for w in words:
        assert w in str(e.value), str(e.value)
    # The CLI refuses the same input with exit status 2.
    flags = [f"--{k}" for k in kw][:1] + [str(v) for v in kw.values()][:1]
    if "frq" not in kw and "backend" not in kw:
        assert cli("simulate", *flags, ok=False).returncode == 2


def test_sweep_errors(tmp_path):
    with pytest.raises(flapscape.SpecError, match="kappa"):
        flapscape.sweep({"kappa": []}, progress=False)
    with pytest.raises(flapscape.SpecError, match="linspace"):
        flapscape.sweep({"k0": {"linspace": [1, 2]}}, progress=False)
    with pytest.raises(flapscape.SpecError, match="precision"):
        flapscape.sweep({"kappa": [0.5]}, precision="f16", progress=False)
    with pytest.raises(FileNotFoundError):
        flapscape.sweep(tmp_path / "nope.json", progress=False)
    bad = tmp_path / "bad.json"
    bad.write_text('{"freq": [100, 1e999]}')
    with pytest.raises(flapscape.SpecError, match="freq"):
        flapscape.sweep(bad, progress=False)


def test_open_and_reduce_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        flapscape.open(tmp_path / "nope")
    with pytest.raises(flapscape.SpecError, match="criterion"):
        flapscape.reduce(tmp_path, "max-fun")
    ds = flapscape.sweep({"freq": [100, 120], "kappa": 0.5, "steps": 48, "average": 2}, progress=False)
    with pytest.raises(ValueError, match="kappa"):
        flapscape.reduce(ds)


def test_parameters_are_the_cli_flags(bin_path):
    rows = flapscape.parameters()
    names = [r["name"] for r in rows]
    help_text = cli("simulate", "--help").stdout
    for n in names:
        assert f"--{n.replace('_', '-')} " in help_text, n
    freq = rows[names.index("freq")]
    assert freq["unit"] == "Hz" and freq["default"] == 120 and freq["bounds"]["min"] == 0.1
    assert "Hz" in freq["range"] and freq["doc"]


def test_unit_slips_warn_as_the_cli_does(bin_path):
    # 0.12 meant as kHz: the same words as the CLI's stderr warning.
    with pytest.warns(flapscape.PlausibilityWarning, match="did you mean 120 Hz") as w:
        s = flapscape.simulate(freq=0.12, steps=32, transient=2, average=2)
    assert s["status"] in ("ok", "not_periodic", "diverged")
    cli_err = cli("simulate", "--freq", "0.12", "--steps", "32", "--transient", "2",
                  "--average", "2", ok=None).stderr
    assert str(w[0].message) in cli_err, cli_err
    # 0.7 meant as radians: a stop narrower than its smoothing width.
    with pytest.warns(flapscape.PlausibilityWarning, match="degrees, not radians"):
        flapscape.sweep({"stop": [0.7, 40], "steps": 32, "transient": 2, "average": 2},
                        progress=False)
    # A plausible wing warns nothing (this suite runs with -W error).
    flapscape.simulate(freq=120, steps=32, transient=2, average=2)
