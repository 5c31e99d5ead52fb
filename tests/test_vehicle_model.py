"""The vehicle through the public doors (issue 28): a ``vehicle:`` config, the rolling model's vehicle branch and
``pdm-sim run``. The core layer (dynamics, loads, inertia against oracles) is tests/test_vehicle.py; here each
check is against an independent number: the paper's object run as the object, a symmetry of the body, the
refusals' one line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import CONFIGS

import pdm
from pdm.cli import main
from pdm.core.errors import ConfigError
from pdm.runner.single import run_one

BASIC_OBJECT = (
    "{r_small: 30 mm, r_big: 37.5 mm, wheel_width: 28 mm, axle_length: 213 mm, axle_radius: 1.5 mm, material: steel}"
)
TAIL = "platform: {slope: 2.7 deg}\ncontact: {mu_static: 0.6, mu_dynamic: 0.4}\nsimulation: {duration: 6 s}\n"


def _write(tmp_path, body: str, name="v.yaml"):
    path = tmp_path / name
    path.write_text(body + TAIL)
    return path


def test_one_axle_vehicle_config_is_the_object(tmp_path):
    """The basic object (Sec. 5.1) written as a one-axle vehicle reads, runs and reports as the object: R (eq. 7),
    t_quarter, a0 and R_max of the rolling model, in one compiled batch each. Tolerance: 8 ulp of R and 1e-12
    relative elsewhere -- the two programs are the same sums in the same order (test_vehicle's coefficient test
    is bit-exact eagerly), XLA compiles them as different programs."""
    veh = pdm.load_config(_write(tmp_path, f"vehicle:\n  axles:\n    - angle: 0 deg\n      object: {BASIC_OBJECT}\n"))
    obj = pdm.load_config(_write(tmp_path, f"object: {BASIC_OBJECT}\n", "o.yaml"))
    assert veh.vehicle is not None and obj.vehicle is None
    rv = run_one(veh, "rolling")
    ro = run_one(obj, "rolling")
    assert rv.status.text == ro.status.text == "ok"
    for k in ("R", "t_quarter", "a0", "R_max", "d_max"):
        np.testing.assert_allclose(float(getattr(rv.metrics, k)), float(getattr(ro.metrics, k)), rtol=1e-12)
    np.testing.assert_allclose(float(rv.metrics.R), 0.852, atol=5e-4)  # the paper's Table 1 value, 852 mm
    np.testing.assert_allclose(rv.mass, ro.mass, rtol=1e-12)
    assert math.isclose(float(rv.vehicle.theta_max), math.pi, rel_tol=1e-9)  # the object turns a half turn


def test_symmetric_two_axle_vehicle_turns_by_pi_minus_its_spread(tmp_path, capsys):
    """Two equal axles 2*a apart with a payload on their bisector: the body is symmetric about the bisector, so
    it swings from one axle's contour-line position to the mirror one and the reference axle turns pi - 2a
    (energy integral's turning point). From the command line, --json, a = 10 deg: 160 deg."""
    a = 10.0
    u = 955.0  # mm from A along the bisector
    cx, cy = u * math.cos(math.radians(a)), u * math.sin(math.radians(a))
    body = (
        "vehicle:\n  axles:\n"
        f"    - angle: 0 deg\n      object: {BASIC_OBJECT}\n"
        f"    - angle: {2 * a} deg\n      object: {BASIC_OBJECT}\n"
        f"  payloads:\n    - {{size: [120 mm, 120 mm, 40 mm], center: [{cx!r} mm, {cy!r} mm, 100 mm], mass: 1 kg}}\n"
    )
    assert main(["run", str(_write(tmp_path, body)), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "ok"
    np.testing.assert_allclose(doc["vehicle"]["theta_max"], math.pi - math.radians(2 * a), atol=1e-6)
    assert doc["vehicle"]["tips"] is False and len(doc["vehicle"]["wheels"]) == 4


def test_example_vehicles_run(capsys):
    """The shipped examples run from the command line with status ok and a positive tipping margin."""
    for name in ("vehicle_two_axles", "vehicle_tricycle", "object_with_payload"):
        assert main(["run", str(CONFIGS / f"{name}.yaml"), "--json"]) == 0
        doc = json.loads(capsys.readouterr().out)
        assert doc["status"] == "ok" and doc["vehicle"]["tip_margin"] > 0, name


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--model", "paper"], "model: 'paper': does not run a vehicle"),
        (["--set", "object.r_small=31 mm"], "object.r_small"),
        (["--set", "release.heading=5 deg"], "release.heading"),
        (["--plot", "x.png"], "--plot: not drawn for a vehicle"),
    ],
)
def test_what_a_vehicle_does_not_read_is_refused_in_one_line(args, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(CONFIGS / "vehicle_two_axles.yaml"), *args]) == 2
    err = capsys.readouterr()
    assert err.out == "" and words in err.err and len(err.err.strip().splitlines()) == 1, err.err
    assert not (tmp_path / "x.png").exists()


def test_object_beside_a_vehicle_is_refused(tmp_path):
    body = f"object: {BASIC_OBJECT}\nvehicle:\n  axles:\n    - angle: 0 deg\n      object: {BASIC_OBJECT}\n"
    with pytest.raises(ConfigError, match="put the object on an axle"):
        pdm.load_config(_write(tmp_path, body))


def test_vehicle_sweep_rows_are_the_runs(tmp_path, capsys):
    """sweeps/vehicle_slope.yaml (the two-axle example over Table 1's slopes): every row ok, the 2.7 deg row is
    ``pdm-sim run configs/vehicle_two_axles.yaml`` (same compiled metrics: 1e-12), a0 grows as sin(slope) to the
    cos(slope) of the normal load (1e-3 over 0.9-4.5 deg), a second run reports the folder complete, and sweeping a
    parameter a vehicle does not read is refused before any work."""
    import pandas as pd

    spec = CONFIGS.parent / "sweeps" / "vehicle_slope.yaml"
    out = tmp_path / "vs"
    assert main(["sweep", str(spec), "--out", str(out), "--no-progress"]) == 0
    df = pd.read_parquet(out / "summary.parquet")
    assert len(df) == 5 and (df["status"] == "ok").all()
    capsys.readouterr()
    assert main(["run", str(CONFIGS / "vehicle_two_axles.yaml"), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    row = df.iloc[2]
    assert math.isclose(float(row["platform.slope"]), math.radians(2.7), rel_tol=1e-15)
    for k in ("R", "t_quarter", "a0", "mu_required_max"):
        np.testing.assert_allclose(float(row[k]), run[k], rtol=1e-12)
    ratio = df["a0"] / np.sin(df["platform.slope"])
    np.testing.assert_allclose(ratio, ratio.iloc[0], rtol=1e-3)
    assert main(["sweep", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert "already complete" in capsys.readouterr().out
    bad = tmp_path / "bad.yaml"
    text = spec.read_text().replace("../configs/", f"{CONFIGS}/")
    text = text.replace("platform.slope:", "object.r_small:").replace(
        "[0.9 deg, 1.8 deg, 2.7 deg, 3.6 deg, 4.5 deg]", "[29 mm, 31 mm]"
    )
    bad.write_text(text)
    assert main(["sweep", str(bad), "--out", str(tmp_path / "b"), "--no-progress"]) == 2
    assert "is not read with a vehicle" in capsys.readouterr().err and not (tmp_path / "b").exists()
