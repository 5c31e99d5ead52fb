"""Fabrication tolerances (issue 19): the tolerances: block, its sampling, the tolerance command and its report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats

from pdm.cli import main
from pdm.core.errors import ConfigError
from pdm.io.tolerance import load_tolerance_spec
from pdm.sweep import tolerance as tol

ROOT = Path(__file__).resolve().parents[1]
BASE = str(ROOT / "configs" / "paper_basic.yaml")


def spec_doc(**kw):
    doc = {
        "name": "tol_test",
        "base": BASE,
        "model": "paper",
        "tolerances": {
            "object.r_small": "+/- 0.05 mm",
            "object.r_big": {"distribution": "normal", "sigma": "0.02 mm"},
            "object.axle_length": {"distribution": "triangular", "tolerance": "0.5 mm"},
            "platform.slope": {"distribution": "truncnorm", "sigma": "0.05 deg", "tolerance": "0.1 deg"},
        },
        "requirements": {"R": "852 mm +/- 5 mm", "t_quarter": "< 3.2 s", "slip_margin": "> 0.1"},
        "n_samples": 4096,
        "n_paths": 8,
        "sobol_base": 256,
        "halving_rows": 1024,
        "seed": 3,
    }
    doc.update(kw)
    return doc


def write(tmp_path, doc, name="tol.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def build(doc):
    return tol.build_tolerance_spec(doc, root=ROOT, base_doc=yaml.safe_load(open(BASE)), materials={"steel": {}})


def test_parse_and_marginals():
    t = build(spec_doc())
    assert t.paths == ("object.r_small", "object.r_big", "object.axle_length", "platform.slope")
    assert t.tolerances[0].distribution == "uniform" and t.tolerances[0].half == pytest.approx(5e-5)
    assert t.requirements[0].low == pytest.approx(0.847) and t.requirements[0].high == pytest.approx(0.857)
    assert t.requirements[1].high == pytest.approx(3.2) and t.requirements[1].strict
    cols = tol.design_table(t)
    lay = t.layout
    assert lay.total == 4096 + 256 * 6 + 4 * 1024 == len(cols["object.r_small"])
    dev = {p: cols[p][: lay.n_mc] - t.nominal[i] for i, p in enumerate(t.paths)}
    # each marginal is the stated distribution (Kolmogorov-Smirnov against scipy's)
    for i, p in enumerate(t.paths):
        assert stats.kstest(dev[p], t.tolerances[i].frozen().cdf).pvalue > 0.01, p
    assert np.abs(dev["object.r_small"]).max() <= 5e-5
    assert np.abs(dev["platform.slope"]).max() <= np.radians(0.1)
    # the halving blocks are the first Monte Carlo rows with one deviation halved (common random numbers)
    h = lay.half_rows(1)
    np.testing.assert_allclose(cols["object.r_big"][h] - t.nominal[1], 0.5 * dev["object.r_big"][: lay.n_half])
    np.testing.assert_array_equal(cols["object.r_small"][h], cols["object.r_small"][: lay.n_half])
    # deterministic: the same spec gives the same table (what --resume relies on)
    again = tol.design_table(build(spec_doc()))
    for p in t.paths:
        np.testing.assert_array_equal(cols[p], again[p])


def test_correlation_through_the_copula():
    doc = spec_doc(
        tolerances={
            "object.r_small": {"distribution": "normal", "sigma": "0.02 mm"},
            "object.r_big": {"distribution": "normal", "sigma": "0.02 mm"},
        },
        correlation=[["object.r_small", "object.r_big", 0.8]],
        requirements={},
    )
    t = build(doc)
    cols = tol.design_table(t)
    n = t.n_samples
    r = np.corrcoef(cols["object.r_small"][:n], cols["object.r_big"][:n])[0, 1]
    assert r == pytest.approx(0.8, abs=0.02)
    assert np.std(cols["object.r_big"][:n]) == pytest.approx(2e-5, rel=0.03)
    np.testing.assert_allclose(t.input_covariance(), 4e-10 * np.array([[1, 0.8], [0.8, 1]]))


BAD = [
    ({"tolerances": {"object.r_small": {"distribution": "normal", "sigma": "-0.02 mm"}}}, "must be positive"),
    ({"tolerances": {"object.r_small": {"distribution": "normal", "sigma": "0 mm"}}}, "must be positive"),
    ({"tolerances": {"object.r_small": {"distribution": "lognormal", "sigma": "1 mm"}}}, "must be one of"),
    ({"tolerances": {"object.material": "+/- 1"}}, "categorical"),
    ({"tolerances": {"simulation.n_frames": "+/- 1"}}, "static"),
    ({"tolerances": {"object.r_smal": "+/- 1 mm"}}, "not a known parameter"),
    ({"tolerances": {"object.r_small": "0.05 mm"}}, "'+/- X'"),
    ({"tolerances": {"object.r_small": "+/- 0.05 kg"}}, "wrong dimension"),
    ({"correlation": [["object.r_small", "object.r_big", 1.5]]}, "[-1, 1]"),
    (
        {
            "correlation": [
                ["object.r_small", "object.r_big", 0.9],
                ["object.r_small", "object.axle_length", 0.9],
                ["object.r_big", "object.axle_length", -0.9],
            ]
        },
        "not positive semi-definite",
    ),
    ({"requirements": {"R_maxx": "< 1 m"}}, "is not a metric"),
    ({"requirements": {"R_max": "about 1 m"}}, "must be 'X +/- Y'"),
    ({"requirements": {"t_quarter": "< 4.5 mm"}}, "wrong dimension"),
    ({"n_samples": 10**9}, "must be an integer from"),
    ({"n_samples": 3000}, "power of 2"),
    ({"tolerances": {"object.r_small": "+/- 10 mm"}}, "of the samples invalid"),
    ({"method": "grid"}, "not used by a tolerance spec"),
]


@pytest.mark.parametrize(("change", "words"), BAD, ids=[w for _, w in BAD])
def test_bad_input_one_line(tmp_path, capsys, change, words):
    doc = spec_doc()
    for k, v in change.items():
        doc[k] = {**doc[k], **v} if k == "tolerances" else v
    out = tmp_path / "out"
    rc = main(["tolerance", str(write(tmp_path, doc)), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists()  # nothing written


def test_invalid_fraction_named():
    t = build(spec_doc(tolerances={"object.r_small": "+/- 10 mm"}))
    bad = tol.invalid_fraction(t, tol.design_table(t))
    # r_big = 37.5 mm must exceed r_small in U(20, 40) mm: 12.5 % of the samples break it
    assert bad[0][0] == "object.r_small" and bad[0][1] == pytest.approx(0.125, abs=0.01)
    with pytest.raises(ConfigError, match=r"12\.[0-9]% of the samples invalid"):
        tol.check_invalid(t, tol.design_table(t))
    ok = build(spec_doc(tolerances={"object.r_small": "+/- 10 mm"}, max_invalid=0.2))
    assert tol.check_invalid(ok, tol.design_table(ok))[0][1] > 0.1  # allowed: counted as invalid rows


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    value=st.one_of(
        st.text(max_size=30),
        st.floats(allow_nan=True),
        st.integers(),
        st.none(),
        st.lists(st.integers(), max_size=3),
        st.dictionaries(st.sampled_from(["distribution", "sigma", "tolerance", "x"]), st.text(max_size=10), max_size=3),
    ),
    req=st.one_of(st.text(max_size=30), st.floats(), st.none()),
)
def test_reader_never_crashes(value, req):
    """Whatever the file holds, the reader gives a spec or a one-line ConfigError."""
    doc = spec_doc(tolerances={"object.r_small": value}, requirements={"R_max": req})
    try:
        build(doc)
    except ConfigError as e:
        assert "\n" not in str(e)


def test_yield_interval():
    k, n, y, lo, hi = __import__("pdm.analysis.tolerance", fromlist=["yield_of"]).yield_of(
        np.r_[np.ones(95), np.zeros(5)]
    )
    assert (k, n, y) == (95, 100, 0.95)
    assert lo == pytest.approx(0.8883, abs=1e-3) and hi == pytest.approx(0.9785, abs=1e-3)  # Wilson's 95 % interval


def test_tolerance_command_end_to_end(tmp_path, capsys):
    """Paper model (closed forms, fast): the command writes its products, a rerun is complete, the delta method
    agrees with the Monte Carlo std for the (nearly linear) eq. (7) radius, and the report shows it all."""
    import pandas as pd

    spec = write(tmp_path, spec_doc())
    out = tmp_path / "tol"
    assert main(["tolerance", str(spec), "--out", str(out), "--no-progress"]) == 0
    first = capsys.readouterr().out
    assert "yield all" in first and "halving" in first
    st_ = pd.read_csv(out / "tolerance_stats.csv").set_index("output")
    # R = r_s L0 / (r_b - r_s): std by the delta method within 2 % of the Monte Carlo one
    assert st_.loc["R", "std_lin"] == pytest.approx(st_.loc["R", "std"], rel=0.02)
    sd = np.sqrt(
        (142.0 * 5e-5 / np.sqrt(3)) ** 2 + (113.6 * 2e-5) ** 2 + (4.0 * 0.5e-3 / np.sqrt(6)) ** 2
    )  # eq. (7)'s derivatives (docs/tolerances.md) times the deviations' std
    assert st_.loc["R", "std"] == pytest.approx(sd, rel=0.03)
    y = pd.read_csv(out / "tolerance_yield.csv")
    assert y["requirement"].iloc[0] == "all" and 0 < y["yield"].iloc[0] < 1
    assert y["low"].iloc[0] <= y["yield"].iloc[0] <= y["high"].iloc[0]
    sh = pd.read_csv(out / "tolerance_shares.csv")
    r = sh[sh["output"] == "R"].set_index("parameter")
    assert r["share_lin"].sum() == pytest.approx(1.0)
    np.testing.assert_allclose(r["sobol_total"], r["share_lin"], atol=0.08)  # SALib agrees on a near-linear output
    assert r["rank"].idxmin() == "object.r_small"
    h = pd.read_csv(out / "tolerance_halving.csv")
    assert set(h["parameter"]) == set(r.index) and (h["gain"] >= -3 * h["gain_se"] - 1e-12).all()
    bands = pd.read_parquet(out / "tolerance_bands.parquet")
    bt = bands[bands["kind"] == "time"]
    assert (bt["min"] <= bt["p5"] + 1e-12).all() and (bt["p5"] <= bt["p95"] + 1e-12).all()
    assert (bt["p95"] <= bt["max"] + 1e-12).all()
    # rerun: reported complete, nothing recomputed
    assert main(["tolerance", str(spec), "--out", str(out), "--no-progress"]) == 0
    assert "already complete" in capsys.readouterr().out
    # --tolerance changes the spec: the folder refuses to mix results
    rc = main(["tolerance", str(spec), "--out", str(out), "--tolerance", "object.r_big=+/- 0.01 mm", "--no-progress"])
    assert rc == 2 and "differs" in capsys.readouterr().err
    assert main(["tolerance", str(spec), "--out", str(out), "--no-progress", "--json"]) == 0
    doc = __import__("json").loads(capsys.readouterr().out.strip().splitlines()[-1])  # strict JSON: no NaN
    assert doc["yield"][0]["k"] == int(y["k"].iloc[0]) and doc["info"]["counts"]["ok"] > 0
    assert main(["report", str(out)]) == 0
    page = (out / "report.html").read_text()
    for words in ("tolerance report", "Yield", "95 % interval", "Which tolerance matters", "Path and R(t) bands"):
        assert words in page, words
    for png in ("report_bands.png", "report_histograms.png", "report_ranking.png"):
        assert (out / png).stat().st_size > 10_000


@pytest.mark.slow
def test_docs_numbers_basic_object():
    """docs/tolerances.md's table (IT7 / IT9 wheels): the linearised stds from the engine's Jacobian, and the
    README's R_max p5-p95 from a smaller Monte Carlo through the engine."""
    import pdm
    from pdm.analysis import tolerance as A

    spec = ROOT / "sweeps" / "tolerance_basic.yaml"
    it9 = {"object.r_small": "+/- 0.026 mm", "object.r_big": "+/- 0.026 mm"}
    for flags, std_rmax in ((None, 1.596e-3), (it9, 2.962e-3)):
        t = load_tolerance_spec(spec, None, flags)
        var = A.linearised(t, ("R_max",), "rolling")[2]
        assert np.sqrt(var[0]) == pytest.approx(std_rmax, rel=2e-3)
        assert np.sqrt(var[0]) / 0.852 == pytest.approx({1.596e-3: 0.00187, 2.962e-3: 0.00348}[std_rmax], rel=5e-3)
    t = load_tolerance_spec(spec)
    dev = tol.deviations(t, tol.mc_scores(t, 1 << 14))
    cols = {p: t.nominal[i] + dev[:, i] for i, p in enumerate(t.paths)}
    m = pdm.evaluate(*pdm.batch(t.sweep.base, cols), "rolling")
    p5, p95 = np.percentile(m.R_max, [5, 95])
    assert p5 == pytest.approx(0.8773, abs=2e-4) and p95 == pytest.approx(0.8826, abs=2e-4)


@pytest.mark.parametrize("objective", ["yield", pytest.param("p95", marks=pytest.mark.slow)])
def test_robust_design_paper_model(tmp_path, objective):
    """The robust stage on the paper model (closed forms, fast): a compact nominal design of R = 1000 mm misses the
    +-10 mm corridor often; the gradient design (either objective) meets it on fresh samples."""
    from pdm.io.tolerance import RobustPlan
    from pdm.runner import run_robust

    doc = spec_doc(
        tolerances={
            "object.r_small": "+/- 0.05 mm",
            "object.r_big": "+/- 0.05 mm",
            "object.axle_length": "+/- 0.5 mm",
            "platform.slope": "+/- 0.1 deg",
        },
        requirements={"R_max": "1000 mm +/- 10 mm"},
        n_samples=8192,
        n_paths=4,
        sobol_base=0,
        halving_rows=0,
        parameters={"object.axle_length": {"value": "100 mm"}},
    )
    t = build(doc)
    nominal = {"object.r_small": 1.0 * 0.0375 / (0.1 + 1.0)}  # eq. (7) solved for R = 1 m
    bounds = {"object.r_small": (0.025, 0.036), "object.r_big": (0.036, 0.05), "object.axle_length": (0.1, 0.6)}
    rep = run_robust(RobustPlan(t, bounds, 256, 7, objective), nominal, progress=False)
    assert rep.yield_nominal[2] < 0.6
    assert rep.p95_robust < 0.5 * rep.p95_nominal and rep.p95_robust < 0.01  # inside the +-10 mm corridor
    assert rep.yield_robust[2] >= 0.95 and rep.yield_robust[3] > 0.9  # its lower bound too
    r = rep.optimiser  # the objective on the gradient's own samples: yield up, p95 down
    assert (r.smoothed_end > r.smoothed_start) if objective == "yield" else (r.smoothed_end < r.smoothed_start)
    assert len(rep.bands_robust) and len(rep.paths_nominal)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    free=st.one_of(
        st.none(),
        st.text(max_size=10),
        st.dictionaries(
            st.sampled_from(["object.r_big", "object.material", "nope", "simulation.n_frames"]),
            st.one_of(st.lists(st.text(max_size=8), max_size=3), st.text(max_size=8), st.integers()),
            max_size=2,
        ),
    ),
    extra=st.dictionaries(
        st.sampled_from(["n_gradient", "seed", "n_check", "bogus"]), st.integers(-5, 10**9), max_size=2
    ),
)
def test_robust_block_reader_never_crashes(tmp_path_factory, free, extra):
    """The robust: block of a design spec: a plan or a one-line ConfigError, whatever the file holds."""
    from pdm.io.tolerance import load_robust

    doc = {
        "base": BASE,
        "free": {"object.r_small": {"bounds": ["25 mm", "36 mm"]}},
        "targets": [{"name": "R_max", "value": "1000 mm"}],
        "robust": {
            "tolerances": {"object.r_small": "+/- 0.05 mm"},
            "requirements": {"R_max": "1 m +/- 10 mm"},
            "free": free,
            **extra,
        },
    }
    p = write(tmp_path_factory.mktemp("robust"), doc)
    try:
        plan = load_robust(p)
    except ConfigError as e:
        assert "\n" not in str(e)
    else:
        assert plan is not None and plan.bounds


@pytest.mark.slow
def test_invalid_and_slipping_samples_are_counted(tmp_path, capsys):
    """Samples in the invalid or the slipping region are rows with their status, counted in tolerance.json and
    the report, and fail the yield; the statistics say the slip region was crossed."""
    import json

    import pandas as pd

    doc = spec_doc(
        tolerances={"object.r_small": "+/- 10 mm", "platform.slope": "+/- 1 deg"},
        parameters={"contact.mu_static": {"value": 0.02}, "contact.mu_dynamic": {"value": 0.01}},
        requirements={"R": "> 0 mm"},
        max_invalid=0.2,
        n_samples=2048,
        sobol_base=0,
        halving_rows=0,
        n_paths=0,
    )
    out = tmp_path / "tol"
    assert main(["tolerance", str(write(tmp_path, doc)), "--out", str(out), "--no-progress"]) == 0
    info = json.loads((out / "tolerance.json").read_text())
    c = info["counts"]
    assert c["invalid"] == pytest.approx(0.125 * 2048, rel=0.1)  # r_small >= r_big in 1/8 of U(20, 40) mm
    assert c["slips"] > 0 and c["ok"] > 0 and sum(c.values()) == 2048
    y = pd.read_csv(out / "tolerance_yield.csv").iloc[0]
    assert y["k"] == c["ok"]  # every ok sample meets R > 0: the yield is exactly the ok fraction
    flags = pd.read_csv(out / "tolerance_stats.csv").set_index("output")["flag"]
    assert "slip region crossed" in flags["R"]
    summary = pd.read_parquet(out / "summary.parquet")
    np.testing.assert_array_equal(summary["sample"], np.arange(2048))  # nothing dropped: every sample, in order
    assert (summary["status"] == "invalid").sum() == c["invalid"]
    assert main(["report", str(out)]) == 0
    assert f"{c['slips']:,d} slip" in (out / "report.html").read_text()


@pytest.mark.slow
def test_kill_9_then_resume_equals_uninterrupted(tmp_path):
    """A tolerance study is resumable like a sweep: kill -9 mid-run, --resume, the same bytes as one run."""
    import os
    import signal
    import subprocess
    import sys
    import time

    doc = spec_doc(n_samples=256, sobol_base=0, halving_rows=0, n_paths=0, chunk_size=8)
    spec = write(tmp_path, doc)
    assert main(["tolerance", str(spec), "--out", str(tmp_path / "ref"), "--no-progress"]) == 0
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "pdm.cli", "tolerance", str(spec), "--out", str(out), "--no-progress", "--resume"]
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    t0 = time.monotonic()
    while len(list((out / "chunks").glob("chunk-*.parquet")) if (out / "chunks").is_dir() else []) < 3:
        assert p.poll() is None, p.stderr.read().decode()[-2000:]
        assert time.monotonic() - t0 < 120, "too slow to reach the kill point"
        time.sleep(0.01)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    assert not (out / "tolerance_stats.csv").exists()
    assert main(["tolerance", str(spec), "--out", str(out), "--no-progress"]) == 2  # unfinished: needs --resume
    assert main(["tolerance", str(spec), "--out", str(out), "--no-progress", "--resume"]) == 0
    for name in ("summary.csv", "tolerance_stats.csv", "tolerance_yield.csv"):
        assert (out / name).read_bytes() == (tmp_path / "ref" / name).read_bytes(), name


@pytest.mark.slow
def test_robust_design_example_gives_the_numbers_in_the_docs(capsys):
    """docs/tolerances.md quotes the robust design example (configs/design_robust.yaml): the nominal design's yield
    0.5575 and the robust design's 1.0000 on 131,072 fresh samples. Rerun the command and read the docs' numbers
    back, so the page cannot go stale (yields agree to the 4 printed digits: the samples are seeded)."""
    import re

    assert main(["design", str(ROOT / "configs" / "design_robust.yaml"), "--json"]) == 0
    rob = json.loads(capsys.readouterr().out)["robust"]
    text = (ROOT / "docs" / "tolerances.md").read_text()
    m = re.search(r"yields \*\*([0-9.]+)\*\*\s*\(95 % interval ([0-9.]+)-([0-9.]+)\); the robust design", text)
    assert m, "docs/tolerances.md: the nominal yield sentence moved"
    assert f"{rob['yield_nominal']['yield']:.4f}" == m.group(1)
    assert f"{rob['yield_nominal']['low']:.4f}" == m.group(2) and f"{rob['yield_nominal']['high']:.4f}" == m.group(3)
    m = re.search(r"robust design \(r_small [^)]*\) yields \*\*([0-9.]+)\*\*", text.replace("\n", " "))
    assert m, "docs/tolerances.md: the robust yield sentence moved"
    assert f"{rob['yield_robust']['yield']:.4f}" == m.group(1)
    assert rob["yield_nominal"]["yield"] <= 0.6 and rob["yield_robust"]["low"] >= 0.95  # the targets
