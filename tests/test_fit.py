"""Calibration (``pdm-sim fit``): synthetic recovery within the reported uncertainty, twin-made data fitted with the
rolling model, a fit with the twin itself (forward mode), the paper's Table 1, bounds, non-convergence and errors.

The tracked-run tests share one problem structure (100 frames at 30 fps, heading, slope + r_small + time offset
with bounds of the same kinds) with ``configs/fit_tracked_basic.yaml``, so the fit is compiled once."""

import importlib.util
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import CONFIGS

import pdm
from pdm import runner as _runner
from pdm.cli import main
from pdm.inverse import fit as _fit
from pdm.io import specs as _specs

TIMES = np.arange(0.0, 3.3 + 1e-9, 1 / 30)  # the frames of configs/data/tracked_basic.csv
HAVE_TWIN = importlib.util.find_spec("mujoco") is not None
needs_twin = pytest.mark.skipif(not HAVE_TWIN, reason="mujoco cannot be imported")

FREE = {
    "platform.slope": {"initial": "2.5 deg", "bounds": ["1 deg", "5 deg"]},
    "object.r_small": {"initial": "29.5 mm", "bounds": ["25 mm", "35 mm"]},
}


def _track_file(tmp_path, name, t, xy, heading):
    f = tmp_path / name
    rows = [f"{a:.6f},{b * 1e3:.5f},{c * 1e3:.5f},{math.degrees(d):.5f}" for a, b, c, d in zip(t, *xy.T, heading)]
    f.write_text("t [s],x [mm],y [mm],heading [deg]\n" + "\n".join(rows) + "\n")
    return f


def _entry(f, sigma_xy="0.5 mm", sigma_h="0.5 deg"):
    return {
        "file": str(f),
        "label": "run",
        "noise": {"xy": sigma_xy, "heading": sigma_h},
        "time_offset": {"initial": "0 s", "bounds": ["-0.1 s", "0.1 s"]},
    }


def test_state_at_gradient_matches_finite_differences(basic):
    """The tracked-run residuals' derivatives (state_at: RK4 + Hermite) agree with central differences."""
    p = pdm.replace(basic, {"simulation.duration": 3.5, "simulation.n_frames": 351})
    t = jnp.asarray([0.4, 1.3, 2.2, 3.1])

    def f(x):
        q = pdm.replace(p, {"platform.slope": x[0], "object.r_small": x[1]})
        h, xyz = pdm.state_at(q, t - x[2], "rolling")
        return jnp.concatenate([h, xyz[:, 0], xyz[:, 1]])

    x0 = jnp.asarray([math.radians(2.7), 0.030, 0.013])
    J = np.asarray(jax.jit(jax.jacfwd(f))(x0))
    fj = jax.jit(f)
    for j, h in enumerate([1e-6, 1e-7, 1e-5]):
        e = np.zeros(3)
        e[j] = h
        fd = (np.asarray(fj(x0 + e)) - np.asarray(fj(x0 - e))) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=2e-5, atol=1e-9 * np.abs(fd).max())


@pytest.mark.slow
def test_synthetic_recovery_within_two_sigma(tmp_path, basic):
    """Rolling-model data at known parameters with noise: recovered within the reported 2 sigma."""
    truth = {"platform.slope": math.radians(2.65), "object.r_small": 0.0302, "time_offset[run]": 0.017}
    p = pdm.replace(basic, {k: v for k, v in truth.items() if "." in k and "[" not in k})
    h, xyz = pdm.state_at(pdm.replace(p, {"simulation.duration": 3.5}), TIMES - truth["time_offset[run]"])
    rng = np.random.default_rng(2024)
    xy = np.asarray(xyz)[:, :2] + rng.normal(0, 0.5e-3, (TIMES.size, 2))
    heading = np.asarray(h) + rng.normal(0, math.radians(0.5), TIMES.size)
    f = _track_file(tmp_path, "synthetic.csv", TIMES, xy, heading)
    res = _fit.fit(_specs.build_fit_problem(basic, [_entry(f)], FREE))
    assert res.converged, res.message
    assert 0.7 < res.s2 < 1.3  # residuals consistent with the noise put in
    for k, v in truth.items():
        assert abs(res.values[k] - v) < 2 * res.stderr[k], (k, res.values[k], v, res.stderr[k])
        lo, hi = res.ci95[k]
        assert lo < v < hi
    # the noise-limited (statistical) precision; the reported stderr also holds the model-form term (pdm.inverse.stats)
    se_stat = dict(zip(res.names, res.uncertainty.stderr_statistical))
    assert se_stat["object.r_small"] < 5e-6 and se_stat["platform.slope"] < math.radians(0.005)
    corr = res.correlation
    assert corr.shape == (3, 3) and np.allclose(np.diag(corr), 1) and np.allclose(corr, corr.T)
    out = res.to_json()
    assert set(out) >= {"params", "stderr", "ci95", "cost", "converged", "correlation", "residuals", "history"}
    assert out["params"]["platform.slope"] == pytest.approx(res.values["platform.slope"])
    assert out["history"][0]["cost"] > out["history"][-1]["cost"]


@needs_twin
@pytest.mark.slow
def test_twin_data_fitted_with_rolling_model(tmp_path, basic):
    """Data made by the twin (contact compliance, real wheel shape) recovers slope to 0.05 deg and r_small to
    0.1 mm with the rolling model despite the model mismatch."""
    from pdm.models import batch as _batch

    slope, rs, tau = math.radians(2.2), 0.0308, 0.024
    q = pdm.replace(
        basic,
        {"platform.slope": slope, "object.r_small": rs, "simulation.duration": 3.4, "simulation.n_frames": 681},
    )
    tr = _batch.simulate(pdm.replace(q, {"twin.backend": "mujoco"}), "twin")
    tt = np.asarray(tr.t)
    tm = np.clip(TIMES - tau, 0, None)
    xy = np.stack([np.interp(tm, tt, np.asarray(tr.small_center)[:, i]) for i in range(2)], -1)
    heading = np.interp(tm, tt, np.asarray(tr.theta))
    rng = np.random.default_rng(7)
    xy += rng.normal(0, 0.5e-3, xy.shape)
    heading += rng.normal(0, math.radians(0.5), heading.shape)
    f = _track_file(tmp_path, "twin.csv", TIMES, xy, heading)
    res = _fit.fit(_specs.build_fit_problem(basic, [_entry(f)], FREE))
    assert res.converged, res.message
    assert abs(math.degrees(res.values["platform.slope"] - slope)) < 0.05
    assert abs(res.values["object.r_small"] - rs) < 1e-4


@pytest.mark.slow
def test_paper_table1_calibration():
    """configs/fit_paper_table1.yaml: c_rr of the rolling model against ADAMS' Table 1, with the comparison to the
    paper's model (how much of the gap each explains)."""
    res = _runner.fit_spec(CONFIGS / "fit_paper_table1.yaml")
    assert res.converged, res.message
    c = res.values["contact.rolling_resistance"]
    assert 0 <= c < 0.005
    cmp = res.comparison
    assert set(cmp) == {"rolling (base)", "paper (base)", "rolling (fitted)", "explained"}
    paper = cmp["paper (base)"]["table1"]["t_quarter"]["rms_rel"]
    ours = cmp["rolling (fitted)"]["table1"]["t_quarter"]["rms_rel"]
    assert paper > 0.05 and ours < 0.02  # the paper's model is 7-8% fast; ours within 2%
    assert cmp["explained"]["paper (base)"]["table1"]["t_quarter"] > 0.7


@pytest.mark.slow  # ~7 s; test_cli_fit_spec_json_and_report keeps fit in the fast subset
def test_bounds_are_respected_and_reported(basic):
    problem = _specs.build_fit_problem(
        basic,
        [{"file": str(CONFIGS / "data" / "paper_table1_adams.csv"), "metrics": ["t_quarter"], "label": "table1"}],
        {"contact.rolling_resistance": {"initial": 0.00005, "bounds": [0, 0.0001]}},
    )
    res = _fit.fit(problem)
    assert 0 <= res.values["contact.rolling_resistance"] <= 0.0001
    assert res.at_bound == ["contact.rolling_resistance"]
    assert "at a bound" in res.message


@pytest.mark.slow
def test_non_convergence_is_reported(basic):
    problem = _specs.build_fit_problem(
        basic,
        [
            {
                "file": str(CONFIGS / "data" / "tracked_basic.csv"),
                **{k: v for k, v in _entry("x").items() if k != "file"},
            }
        ],
        FREE,
        optimizer={"max_iter": 2},
    )
    res = _fit.fit(problem)
    assert not res.converged
    assert res.message.startswith("did not converge")
    assert res.to_json()["converged"] is False


def test_cli_fit_spec_json_and_report(tmp_path, capsys):
    out = tmp_path / "fit"
    assert main(["fit", str(CONFIGS / "fit_tracked_basic.yaml"), "--json", "--out", str(out)]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["converged"] is True
    # the example track was made by the twin at 2.7 deg, 30 mm, release 21 ms
    assert abs(math.degrees(res["params"]["platform.slope"]) - 2.7) < 0.05
    assert abs(res["params"]["object.r_small"] - 0.030) < 1e-4
    assert abs(res["params"]["time_offset[basic]"] - 0.021) < 0.01
    assert set(res["stderr"]) == set(res["params"])
    for name in ("report.md", "result.json", "fit_basic.png", "residuals_basic.png", "convergence.png"):
        assert (out / name).is_file(), name
    assert "95% interval" in (out / "report.md").read_text()


@pytest.mark.slow
def test_cli_fit_from_flags(capsys):
    argv = [
        "fit",
        "--data",
        str(CONFIGS / "data" / "paper_table1_adams.csv"),
        "--base",
        str(CONFIGS / "paper_basic.yaml"),
        "--free",
        "contact.rolling_resistance=0.001",
        "--bounds",
        "contact.rolling_resistance=0,0.05",
        "--noise",
        "1%",
        "--json",
    ]
    assert main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["model"] == "rolling" and res["n_free"] == 1 and res["n_data"] == 20


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fit"], "give a SPEC.yaml or --data FILE.csv"),
        (["fit", "--data", "nope.csv", "--free", "platform.slope"], "nope.csv"),
        (["fit", "--data", "{table1}", "--free", "platform.slop"], "is not a known parameter (did you mean"),
        (["fit", "--data", "{table1}", "--free", "object.r_small=2 s"], "has the wrong dimension"),
        (["fit", "--data", "{table1}", "--free", "platform.slope=2 kg"], "must be an angle"),
        (["fit", "--data", "{table1}", "--free", "twin.cone"], "is a static setting"),
        (["fit", "--data", "{table1}", "--free", "platform.slope"], "is also a free parameter"),
        (
            ["fit", "--data", "{table1}", "--free", "object.r_small=31 mm", "--bounds", "object.r_small=32 mm,35 mm"],
            "must lie strictly inside the bounds",
        ),
        (["fit", "--data", "{table1}", "--free", "object.r_small", "--model", "nope"], "must be one of"),
        (["fit", "{spec}", "--free", "object.r_small"], "not both"),
    ],
)
def test_cli_fit_bad_input_one_line_exit_2(tmp_path, capsys, argv, message):
    spec = tmp_path / "spec.yaml"
    spec.write_text("data: x.csv\n")
    subs = {"{table1}": str(CONFIGS / "data" / "paper_table1_adams.csv"), "{spec}": str(spec)}
    argv = [subs.get(a, a) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_spec_errors(tmp_path):
    spec = tmp_path / "s.yaml"
    spec.write_text("base: nope.yaml\n")
    with pytest.raises(pdm.ConfigError, match="file does not exist"):
        _specs.load_fit_spec(spec)
    spec.write_text(f"data: {CONFIGS / 'data' / 'tracked_basic.csv'}\nfree: {{platform.slope: 2 deg}}\nfree_: 1\n")
    with pytest.raises(pdm.ConfigError, match="is not a fit-spec key"):
        _specs.load_fit_spec(spec)
    spec.write_text(
        f"data: [{{file: {CONFIGS / 'data' / 'tracked_basic.csv'}, noise: {{xy: 1 s}}}}]\nfree: {{platform.slope: 2 deg}}\n"
    )
    with pytest.raises(pdm.ConfigError, match=r"noise.xy.*wrong dimension"):
        _specs.load_fit_spec(spec)
