"""Inverse design (``pdm-sim design``): three different targets met in the rolling model (0.5%) and confirmed by
the twin (2%); an infeasible target reported as such with the closest design; constraints; CLI and errors.

Every design here frees the same two parameters (small-wheel radius and slope), so the augmented-Lagrangian
objective is compiled once for the whole file."""

import importlib.util
import json
import math

import jax
import numpy as np
import pytest
from conftest import CONFIGS

import pdm
from pdm.cli import main
from pdm.inverse import design as _design
from pdm.io import specs as _specs

HAVE_TWIN = importlib.util.find_spec("mujoco") is not None
FREE = {"object.r_small": {"bounds": ["25 mm", "36 mm"]}, "platform.slope": {"bounds": ["0.5 deg", "10 deg"]}}
_metrics = jax.jit(lambda p: pdm.metrics(p, "rolling"))
_state = jax.jit(lambda p, t: pdm.state_at(p, t, "rolling"))
TARGETS = [
    ["t_quarter=3.0 s"],
    ["point@2 s=-100 mm,500 mm"],
    ["heading@2.5 s=60 deg"],
]


@pytest.mark.parametrize(
    "targets",
    [pytest.param(t, marks=pytest.mark.slow) for t in TARGETS],  # each runs the twin check: full suite only
    ids=["t_quarter", "point", "heading"],
)
def test_targets_met_in_rolling_model_and_twin(basic, targets):
    prob = _design.build_design(basic, targets, FREE, constraints={"safety": 1.5}, twin_check=HAVE_TWIN)
    d = _design.design(prob)
    assert d.feasible, d.message
    for t in d.targets:
        assert t["met"] and t["error"] < 0.005, t
    # the design really has these metrics: recompute independently of the optimiser
    p = d.params
    m = _metrics(p)
    assert float(m.mu_required_max) <= 0.6 / 1.5 + 1e-9
    for t in prob.targets:
        if t.name == "t_quarter":
            assert float(m.t_quarter) == pytest.approx(t.value, rel=0.005)
        else:
            h, xyz = _state(pdm.replace(p, {"simulation.duration": t.time + 0.5}), np.array([t.time]))
            if t.name == "heading":
                assert float(h[0]) == pytest.approx(t.value, rel=0.005)
            else:
                err = np.hypot(*(np.asarray(xyz)[0, :2] - t.value)) / np.hypot(*t.value)
                assert err < 0.005
    if HAVE_TWIN:
        tc = d.twin_check
        assert tc["available"] and tc["ok"], tc
        assert all(t["error"] < 0.02 for t in tc["targets"])
    out = d.to_json()
    assert set(out) >= {"params", "metrics", "twin_check", "feasible", "targets", "constraints"}
    assert out["params"]["object.r_small"] == pytest.approx(d.values["object.r_small"])


@pytest.mark.slow  # ~12 s of compiles; test_cli_design_spec_json_and_plot keeps the design command in the fast subset
def test_radius_target_and_underdetermined_design_stays_near_start(basic):
    d = _design.design(_design.build_design(basic, ["R=1000 mm"], FREE, twin_check=False))
    assert d.feasible
    assert float(pdm.path_radius(d.params.object)) == pytest.approx(1.0, rel=1e-6)
    # R does not depend on the slope: the regulariser keeps it where it started
    assert d.values["platform.slope"] == pytest.approx(float(basic.platform.slope), rel=1e-6)


@pytest.mark.slow
def test_infeasible_target_reported_with_closest_design(basic):
    """A quarter turn in 0.8 s needs a slope the available friction (0.6 / safety 1.5) cannot hold: infeasible; the
    closest design sits on the friction limit and at the smallest radius allowed."""
    d = _design.design(
        _design.build_design(basic, ["t_quarter=0.8 s"], FREE, constraints={"safety": 1.5}, twin_check=False)
    )
    assert not d.feasible
    assert d.message.startswith("infeasible")
    assert "t_quarter" in d.message and "mu_required_max" in d.message
    mu = next(c for c in d.constraints if c["name"] == "mu_required_max")
    assert mu["ok"] and mu["active"]
    assert mu["value"] == pytest.approx(0.4, rel=1e-4)
    assert "object.r_small" in d.at_bound
    # closest: a slightly steeper slope would break the friction limit
    steeper = pdm.replace(d.params, {"platform.slope": d.values["platform.slope"] * 1.01})
    assert float(_metrics(steeper).mu_required_max) > 0.4


@pytest.mark.slow
def test_mass_constraint(basic):
    """R = 1.2 m with L0 free: a heavier-than-allowed design is pushed onto the mass limit."""
    free = {"object.r_small": {"bounds": ["25 mm", "36 mm"]}, "platform.slope": {"bounds": ["0.5 deg", "10 deg"]}}
    d = _design.design(
        _design.build_design(basic, ["R=1100 mm"], free, constraints={"mass": [None, "1.65 kg"]}, twin_check=False)
    )
    assert not d.feasible  # R = 1.1 m needs r_small ~ 31.3 mm, 1.69 kg
    mass = next(c for c in d.constraints if c["name"] == "mass_max")
    assert mass["ok"] and mass["active"] and d.metrics["mass"] == pytest.approx(1.65, rel=1e-4)


def test_cli_design_spec_json_and_plot(tmp_path, capsys):
    png = tmp_path / "design.png"
    argv = ["design", str(CONFIGS / "design_timing.yaml"), "--json", "--plot", str(png)]
    if not HAVE_TWIN:
        argv.append("--no-twin")
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] is True
    assert out["metrics"]["t_quarter"] == pytest.approx(3.0, rel=1e-3)
    assert out["metrics"]["R"] == pytest.approx(0.9, rel=1e-3)
    assert set(out["params"]) >= {"object.r_small", "platform.slope", "contact.mu_static"}
    if HAVE_TWIN:
        assert out["twin_check"]["available"] and out["twin_check"]["ok"]
    assert png.is_file() and png.stat().st_size > 1000
    assert main(["design", str(CONFIGS / "design_timing.yaml"), "--json", "--no-twin"]) == 0  # compiled above
    assert json.loads(capsys.readouterr().out)["twin_check"]["available"] is False  # --no-twin beside a spec


def test_cli_design_from_flags(capsys):
    argv = [
        "design",
        "--base",
        str(CONFIGS / "paper_basic.yaml"),
        "--target",
        "R=950 mm",
        "--free",
        "object.r_small",
        "--free",
        "platform.slope",
        "--bounds",
        "object.r_small=25 mm,36 mm",
        "--bounds",
        "platform.slope=0.5 deg,10 deg",
        "--mu-safety",
        "1.5",
        "--no-twin",
        "--json",
    ]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["targets"][0]["achieved"] == pytest.approx(0.95, rel=1e-3)
    assert out["twin_check"] == {"available": False, "reason": "not requested"}


@pytest.mark.parametrize(
    ("target", "message"),
    [
        ("Rx=1 m", "is not a target"),
        ("R=1 s", "has the wrong dimension"),
        ("heading=60 deg", "a heading target needs 'time'"),
        ("point@2s=100 mm", "a point target is X,Y"),
        ("t_quarter", "must be NAME=VALUE"),
        ("heading@-1s=60 deg", "must be positive"),
    ],
)
def test_cli_design_bad_targets_one_line_exit_2(capsys, target, message):
    argv = ["design", "--base", str(CONFIGS / "paper_basic.yaml"), "--target", target, "--free", "object.r_small"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_design_spec_errors(tmp_path):
    spec = tmp_path / "d.yaml"
    spec.write_text("targets: [{name: R, value: 1 m}]\nfree: {object.r_small: null}\nconstraints: {mu: 0.5}\n")
    with pytest.raises(pdm.ConfigError, match="is not a constraint"):
        _specs.load_design_spec(spec)
    spec.write_text("targets: [{name: R, value: 1 m}]\nfree: {twin.cone: null}\n")
    with pytest.raises(pdm.ConfigError, match="static setting"):
        _specs.load_design_spec(spec)
    spec.write_text("targets: [{name: R, value: 1 m}]\nfree: {object.r_small: null}\nconstraints: {safety: 0.5}\n")
    with pytest.raises(pdm.ConfigError, match="must be >= 1"):
        _specs.load_design_spec(spec)
    assert math.isfinite(_specs.load_design_spec(CONFIGS / "design_point.yaml").mass_range[1])
