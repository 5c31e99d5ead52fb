"""The benchmark scripts stay runnable and the numbers their records quote stay true.

Benchmarks are not run in CI (they time things); these tests only check that every script still imports against
today's package (a renamed module once broke two of them silently), that the coverage study runs end to end on a
tiny fixed-seed sample and prints one JSON object last, and that ``benchmarks/records/fit_coverage.md`` quotes what its
recorded runs (``fit_coverage_runs.json``) give.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
HAVE_TWIN = importlib.util.find_spec("mujoco") is not None


def test_every_benchmark_script_imports():
    """Import every script (module level only, ``main`` not called; twin_throughput parses its command line at
    import, before JAX starts, so each sees an empty one) in one fresh interpreter."""
    code = (
        "import importlib.util, sys\n"
        "sys.path.insert(0, sys.argv[1].rsplit('/', 1)[0])  # as when run: the scripts' folder is on the path\n"
        "for p in sys.argv[1:]:\n"
        "    saved, sys.argv = sys.argv, [p]\n"
        "    s = importlib.util.spec_from_file_location('bench_' + p.split('/')[-1][:-3], p)\n"
        "    m = importlib.util.module_from_spec(s); s.loader.exec_module(m)\n"
        "    assert callable(getattr(m, 'main', None)), p\n"
        "    sys.argv = saved\n"
    )
    scripts = sorted(str(p) for p in BENCH.glob("*.py") if not p.name.startswith("_"))  # _machine.py: a helper
    assert len(scripts) >= 6
    r = subprocess.run([sys.executable, "-c", code, *scripts], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]


@pytest.mark.skipif(not HAVE_TWIN, reason="needs MuJoCo")
@pytest.mark.slow
def test_fit_coverage_study_runs_on_a_tiny_sample():
    """Two runs of the study (seed 0: both fits converge); its last stdout line is the JSON summary."""
    r = subprocess.run(
        [sys.executable, str(BENCH / "fit_coverage.py"), "--n", "2", "--json"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["n_runs"] == 2 and out["converged"] == 2
    assert "ar1+model-form" in out["methods"]


def _bold_default_row(md: str, title: str) -> list[str]:
    """The cells of the bold default row (``**ar1+model-form** (default)``) of the table after ``title``."""
    part = md[md.index(title) :]
    line = next(ln for ln in part.splitlines() if ln.startswith("| **ar1+model-form**"))
    return [c.strip().strip("*") for c in line.strip("|").split("|")[1:]]


def test_fit_coverage_record_quotes_its_runs():
    sys.path.insert(0, str(BENCH))
    try:
        import fit_coverage
    finally:
        sys.path.remove(str(BENCH))
    records = json.loads((BENCH / "records" / "fit_coverage_runs.json").read_text())
    summary = fit_coverage.summarise(records)
    md = (BENCH / "records" / "fit_coverage.md").read_text()
    assert f"{len(records)} runs, all converged; {summary['warned']} with a residual-structure warning" in md
    params = ["platform.slope", "object.r_small", "object.axle_length", "time_offset[run]"]
    for key, title in (("methods", "**All runs:**"), ("methods_unwarned", "**Runs without a residual-structure")):
        cells = _bold_default_row(md, title)
        got = summary[key]["ar1+model-form"]
        for p, cell in zip(params, cells):
            cov, hw = re.match(r"(\d+)%, ([\d.]+) ?(%|ms)", cell).groups()[:2]
            assert int(cov) == round(100 * got[p]["coverage"]), (key, p, cell)
            scale = 1e3 if p.startswith("time") else 100
            assert float(hw) == pytest.approx(scale * got[p]["median_half_width"], rel=0.06), (key, p, cell)


def _fit_coverage():
    sys.path.insert(0, str(BENCH))
    try:
        import fit_coverage
    finally:
        sys.path.remove(str(BENCH))
    return fit_coverage


def test_random_worlds_are_drawn_from_the_stated_ranges():
    """Issue 22's random-world study: every draw within the ranges benchmarks/records/fit_coverage.md states (cone,
    0.1-2 ms step, impratio 1-25, solref 2-20 ms, damping 0.3-1.5, noise 0.3-2 mm, 30-240 fps, 2-4 free parameters
    with the time offset, never both radii), and both cones and every frame rate occur."""
    import numpy as np

    fc = _fit_coverage()
    rng = np.random.default_rng(fc.EVAL_SEED)
    cones, rates, n_free = set(), set(), set()
    for _ in range(300):
        d = fc.draw_random_setup(rng)
        w = d["world"]
        cones.add(w["twin.cone"])
        rates.add(d["fps"])
        assert 1e-4 <= w["twin.timestep"] <= 2e-3 and 1 <= w["twin.impratio"] <= 25
        assert 2e-3 <= w["twin.solref_timeconst"] <= 20e-3 and 0.3 <= w["twin.solref_dampratio"] <= 1.5
        assert 0.3e-3 <= d["sigma"] <= 2e-3 and 30 <= d["fps"] <= 240 and 0 <= d["tau"] <= 1 / d["fps"]
        assert not {"object.r_small", "object.r_big"} <= set(d["truth"])
        n_free.add(len(d["truth"]) + 1)
        for k, v in d["truth"].items():
            lo, hi = fc.RANDOM_PARAMS[k][0]
            assert lo <= v <= hi
    assert cones == {"pyramidal", "elliptic"} and rates == set(fc.FPS_CHOICES) and n_free == {2, 3, 4}


# (records file, the title the table follows in fit_coverage.md, rows map name) of issue 22's tables
ISSUE22_TABLES = [
    ("fit_coverage_random_before_runs.json", "### Before:", "MARKDOWN_ROWS_BEFORE", ()),
    ("fit_coverage_random_tune_runs.json", "### Tuning the prior amplitude", "TUNING_ROWS", (0.3, 0.5, 0.7, 1)),
    ("fit_coverage_random_runs.json", "### After:", "MARKDOWN_ROWS", ()),
]


@pytest.mark.parametrize("records, title, rows, prior_sds", ISSUE22_TABLES)
def test_fit_coverage_issue22_tables_quote_their_runs(records, title, rows, prior_sds):
    """Every row of issue 22's coverage tables (all converged runs, the unwarned ones, the warned ones) is what
    ``fit_coverage.py --summarise FILE --markdown`` prints from the recorded runs."""
    fc = _fit_coverage()
    recs = json.loads((BENCH / "records" / records).read_text())
    for sd in prior_sds:
        fc.reweight(recs, sd)
    summary = fc.summarise(recs)
    md = (BENCH / "records" / "fit_coverage.md").read_text()
    part = md[md.index(title) :]
    part = part[: part.index("\n### ", 1)] if "\n### " in part[1:] else part
    for key in ("methods", "methods_unwarned", "methods_warned"):
        if not summary[key]:
            continue
        for line in fc.markdown_table(summary[key], getattr(fc, rows)):
            assert line in part, (records, key, line)
    n_ok = sum(r["converged"] for r in recs)
    assert f"{len(recs)} runs, {n_ok} converged, {summary['warned']} of them warned" in part


def test_fit_coverage_exact_cases_table_quotes_its_runs():
    """The "Data the model describes exactly" tables of fit_coverage.md are what ``--summarise
    fit_coverage_exact_runs.json --markdown`` prints, and docs/fit_design.md's "7 um" for the base contact's
    invisible r_small shift is that table's (rounded)."""
    fc = _fit_coverage()
    recs = json.loads((BENCH / "records" / "fit_coverage_exact_runs.json").read_text())
    md = (BENCH / "records" / "fit_coverage.md").read_text()
    for line in fc.exact_table(recs) + fc.member_table(recs):
        assert line in md, line
    base = next(ln for ln in fc.member_table(recs) if ln.startswith("| base |"))
    vis, shift = re.match(r"\| base \| ([\d.]+) \| ([\d.]+) um", base).groups()
    assert round(float(shift)) == 7 and round(float(vis)) == 1
    doc = (ROOT / "docs" / "fit_design.md").read_text()
    assert "moves r_small by 7 um" in doc and "about\n   1 squared sigma" in doc


def test_fit_coverage_low_noise_paragraph_quotes_its_runs():
    """benchmarks/records/fit_coverage.md, "Low noise": the default interval's coverage and half-widths at 0.1-0.3 mm,
    recomputed from its records (and every run's noise within that range)."""
    fc = _fit_coverage()
    records = json.loads((BENCH / "records" / "fit_coverage_lownoise_runs.json").read_text())
    assert len(records) == 60 and all(0.1e-3 <= r["sigma_xy"] <= 0.3e-3 for r in records)
    got = fc.summarise(records)["methods"]["ar1+model-form"]
    md = re.sub(r"\s+", " ", (BENCH / "records" / "fit_coverage.md").read_text())
    part = md[md.index("## Low noise") :]
    cov = {p: got[p] for p in ("platform.slope", "object.r_small", "object.axle_length")}
    n = {p: sum(1 for r in records if p in r["free"]) for p in cov}
    k = {p: round(cov[p]["coverage"] * n[p]) for p in cov}
    assert (
        f"covered the slope in {k['platform.slope']} of {n['platform.slope']} runs, r_small "
        f"in {k['object.r_small']}/{n['object.r_small']} and the axle length in "
        f"{k['object.axle_length']}/{n['object.axle_length']}"
    ) in part
    hws = ", ".join(f"{100 * cov[p]['median_half_width']:.2f} %" for p in cov)
    assert f"(median half-widths {hws})" in part


def test_benchmarks_folder_is_scripts_readme_and_indexed_records():
    """benchmarks/ holds the scripts and one README; every record lives in benchmarks/records/ and is listed in its
    index (benchmarks/records/README.md) -- a record nobody can trace to a command is not kept."""
    top = {p.name for p in BENCH.iterdir() if p.name not in {"__pycache__", "records"}}
    assert {n for n in top if not n.endswith(".py")} == {"README.md"}
    index = (BENCH / "records" / "README.md").read_text()
    for rec in (BENCH / "records").iterdir():
        if rec.name != "README.md":
            assert f"`{rec.name}`" in index or f"[{rec.name}]({rec.name})" in index, rec.name


def test_interleaved_rounds_rotate_and_ratios_carry_their_spread():
    """benchmarks/_timing.py: one call of every function per round in a rotating order (so a load change hits all
    of them alike), per-round ratios summarised with their spread and the change they resolve."""
    sys.path.insert(0, str(BENCH))
    try:
        import _timing
    finally:
        sys.path.remove(str(BENCH))
    calls = []
    fns = {k: (lambda k=k: calls.append(k)) for k in "abc"}
    ts = _timing.interleaved(fns, rounds=3, warm=False)
    assert calls == list("abcbcacab") and all(len(v) == 3 for v in ts.values())
    r = _timing.paired_ratio([2.0, 2.2, 1.8, 2.0, 2.0], [1.0, 1.0, 1.0, 1.0, 1.0])
    assert r["median"] == 2.0 and r["min"] == 1.8 and r["max"] == 2.2 and r["enough_rounds"]
    assert r["resolution"] == _timing.FLOOR  # IQR 0: the floor
    wide = _timing.paired_ratio([1.0, 2.0, 3.0, 4.0], [1.0] * 4)
    assert wide["resolution"] == pytest.approx((3.25 - 1.75) / 2.5) and not wide["enough_rounds"]


def test_issue30_jacobian_table_quotes_its_records():
    """benchmarks/README.md's issue-30 table quotes the two recorded runs of rolling_throughput.py."""
    md = (BENCH / "README.md").read_text()
    part = md[md.index("## Issue 30: derivatives at the cost of values") :]
    part = part[: part.index("\n## ", 5)]
    before = json.loads((BENCH / "records" / "issue30_jacobian_77e5164.json").read_text())
    after = json.loads((BENCH / "records" / "issue30_jacobian_e7d0070.json").read_text())
    for rec in (before, after):
        s = rec["jacobian_over_forward_spread"]
        assert f"**{s['median']:.2f}x** ({s['min']:.2f}-{s['max']:.2f}; resolves {100 * s['resolution']:.0f} %)" in part
        b = rec["bare_jit_vmap"]["spread"]
        assert f"{b['median']:.2f}x ({b['min']:.2f}-{b['max']:.2f})" in part
        assert rec["jac_n"] == 32768 and not rec["jac_below_minimum_size"] and rec["rounds"] == 7
    a = after["bare_jit_vmap"]["plain_ad_spread"]
    assert f"{a['median']:.2f}x ({a['min']:.2f}-{a['max']:.2f})" in part
    assert f"| {after['bare_jit_vmap']['rules_vs_plain_ad_max_rel']:.1e} |" in part


def test_issue30_sensitivity_row_quotes_its_record():
    md = (BENCH / "README.md").read_text()
    part = md[md.index("## Issue 30: derivatives at the cost of values") :]
    rec = json.loads((BENCH / "records" / "issue30_sensitivity_0a0071b.json").read_text())
    a, p = rec["ratio_ad_to_forward_spread"], rec["ratio_plain_ad_to_forward_spread"]
    assert f"**{a['median']:.2f}x** ({a['min']:.2f}-{a['max']:.2f}; resolves {100 * a['resolution']:.0f} %)" in part
    assert f"{p['median']:.2f}x ({p['min']:.2f}-{p['max']:.2f}), plain AD in the same run" in part
    assert f"AD {rec['wall_s']['local_sensitivity']:.2f} s" in part and rec["n"] == 65536 and rec["rounds"] == 7
    early = json.loads((BENCH / "records" / "issue30_sensitivity_7d46294.json").read_text())[
        "ratio_ad_to_forward_spread"
    ]
    assert f"gave {early['median']:.2f}x with a {early['min']:.2f}-{early['max']:.2f} spread" in part


def test_issue30_latency_line_quotes_its_record():
    md = (BENCH / "README.md").read_text()
    part = md[md.index("## Issue 30: derivatives at the cost of values") :]
    res = json.loads((BENCH / "records" / "issue30_latency_warm_bec6de4.json").read_text())["results"]
    for r in res:
        assert r["rc"] == 0 and r["cache"] == "warm"
        assert f"{r['wall_s']:.2f} s / {r['cpu_s']:.2f} s" in part


def _latency_paragraph(heading: str, pattern: str):
    """(the README paragraph that starts with ``heading``, its latency record) -- the record's name is quoted in it."""
    md = (BENCH / "README.md").read_text()
    part = md[md.index(heading) :].split("\n\n", 1)[0]
    (rec,) = (BENCH / "records").glob(pattern)
    assert rec.name in part
    return part, json.loads(rec.read_text())


def _quotes_runs(part: str, results, cache: str):
    for r in results:
        assert r["rc"] == 0 and r["cache"] == cache
        assert f"{r['wall_s']:.2f} s / {r['cpu_s']:.2f} s" in part


def test_issue30_latency_without_pint_quotes_its_record():
    part, rec = _latency_paragraph("**First answers without pint**", "issue30_latency_warm_units_*.json")
    _quotes_runs(part, rec["results"], "warm")


def test_issue30_latency_with_kept_kernels_quotes_its_record():
    part, data = _latency_paragraph("**First answers with kept kernels**", "issue30_latency_kernels_*.json")
    for key in ("same_env", "ml_dtypes_070", "cold"):
        _quotes_runs(part, data[key]["results"], "cold" if key == "cold" else "warm")
    after = {r["name"]: r["wall_s"] for r in data["same_env"]["results"] if not r["repo"].endswith("base30")}
    goals = data["same_env"]["goals_s"]
    assert after["run_paper"] <= goals["run_paper"] == 1.0 and after["run_rolling"] <= goals["run_rolling"] == 1.5


def test_issue30_jacobian_round2_quotes_its_records():
    md = (BENCH / "README.md").read_text()
    part = md[md.index("**Round 2 (2026-12-22, quiet machine).**") :].split("\n\n", 1)[0]
    before = json.loads((BENCH / "records" / "issue30_jacobian_quiet_before_965fc75.json").read_text())
    after = json.loads((BENCH / "records" / "issue30_jacobian_quiet_after_fde899c.json").read_text())
    t0, t1 = before["times_s"], after["times_s"]
    assert f"`pdm.evaluate` {t0['evaluate']['median']:.3f} s -> {t1['evaluate']['median']:.3f} s" in part
    assert f"`pdm.jacobian` {t0['jacobian']['median']:.3f} s -> {t1['jacobian']['median']:.3f} s" in part
    assert f"{before['jacobian_over_forward']:.2f}x -> {after['jacobian_over_forward']:.2f}x" in part
    sp = after["jacobian_over_forward_spread"]
    assert f"spread {sp['min']:.2f}-{sp['max']:.2f}" in part
    assert f"forward {t0['bare_fwd']['median']:.3f} s -> {t1['bare_fwd']['median']:.3f} s" in part
    assert f"{before['bare_jit_vmap']['ratio']:.2f}x -> {after['bare_jit_vmap']['ratio']:.2f}x" in part
    assert after["met"]["jacobian"] is False and after["bare_jit_vmap"]["rules_vs_plain_ad_max_rel"] < 1e-10


def test_issue30_sensitivity_round2_quotes_its_record():
    md = (BENCH / "README.md").read_text()
    part = md[md.index("**Local sensitivity, round 2**") :].split("\n\n", 1)[0]
    d = json.loads((BENCH / "records" / "issue30_sensitivity_quiet_fde899c.json").read_text())
    sp, pa = d["ratio_ad_to_forward_spread"], d["ratio_plain_ad_to_forward_spread"]
    assert f"forward {d['wall_s']['forward']:.3f} s, AD {d['wall_s']['local_sensitivity']:.3f} s" in part
    assert f"**{d['ratio_ad_to_forward']:.2f}x** (per-round {sp['min']:.2f}-{sp['max']:.2f}" in part
    assert f"{pa['median']:.2f}x" in part and f"{d['ratio_fd_to_forward']:.1f}x" in part
    assert d["met"] is (d["ratio_ad_to_forward"] <= 3)


def test_issue28_vehicle_cost_quotes_its_record():
    md = (BENCH / "README.md").read_text()
    part = md[md.index("## Issue 28: vehicles through the batch engine") :].split("\n## ", 1)[0]
    d = json.loads((BENCH / "records" / "issue28_vehicle.json").read_text())
    t, sp = d["times_s"], d["vehicles_over_objects_spread"]
    assert f"{t['vehicles']['median']:.3f} s against {d['n']:,d} paper objects {t['objects']['median']:.3f} s" in part
    assert f"**{d['vehicles_over_objects']:.2f}x** (per-round\n{sp['min']:.2f}-{sp['max']:.2f}" in part
    nb = sum(v["bit_identical"] for v in d["one_axle"].values())
    assert f"{nb} of {len(d['one_axle'])} metrics bit-identical" in part
    assert max(v["max_rel"] for v in d["one_axle"].values()) < 1e-14 and d["vehicles_status_ok"] == 1.0


def test_vehicle_benchmark_batches_distinct_bodies(monkeypatch):
    """benchmarks/vehicle.py's vehicles differ row by row (payload mass and CoG height batched, not only the
    slope): two rows on one slope with different payloads have different periods."""

    import numpy as np

    import pdm

    # the script's module sets XLA_FLAGS (two host devices) for its own process: not for this one's later children
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    monkeypatch.syspath_prepend(str(BENCH))
    import vehicle

    b, axes = vehicle.vehicles(4, seed=0)
    (pay,) = b.vehicle.payloads
    assert np.shape(pay.mass) == (4,) and np.ptp(np.asarray(pay.cog)[:, 2]) > 0
    m = pdm.evaluate(b, axes, "rolling")
    assert np.all(np.isfinite(m.t_quarter)) and len(set(np.round(m.t_quarter, 12))) == 4


@pytest.mark.slow  # the MJX twin compiles (about 30 s on 2 cores, cold)
def test_gpu_benchmark_runs_on_two_fake_cpu_devices():
    """benchmarks/gpu.py (issue 30) on CPU with two XLA host devices at its --quick sizes, one MJX batch and no
    map (each is one more MJX compile, ~30 s: the CI budget): the sections run through pdm.evaluate on both
    devices and the last line is its JSON record."""
    r = subprocess.run(
        [sys.executable, str(BENCH / "gpu.py"), "--device", "cpu", "--host-devices", "2", "--quick",
         "--batches", "64", "--map", "0", "--json"],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    rec = json.loads(r.stdout.strip().splitlines()[-1])
    assert [d["platform"] for d in rec["devices"]] == ["cpu", "cpu"] and rec["quick"]
    assert rec["rolling"]["rows"] == 10_000 and rec["rolling"]["finite_t_quarter"] > 0.9
    assert [m["batch"] for m in rec["mjx"]] == [64] and rec["mjx"][0]["env_steps_per_s"] > 0
    assert rec["map"] is None


def test_issue30_throughput_round2_quotes_its_record():
    md = (BENCH / "README.md").read_text()
    part = md[md.index("**Throughput, round 2**") :].split("\n\n", 1)[0]
    d = json.loads((BENCH / "records" / "issue30_throughput_fde899c.json").read_text())
    sp = d["ratio_to_closed_form_spread"]
    assert f"10^6 rows {d['steady_s']['1000000']:.2f} s steady" in part
    assert f"**{d['ratio_to_closed_form']:.1f}x** (per-round\n{sp['min']:.1f}-{sp['max']:.1f}" in part
    assert f"**{d['ratio_vs_scipy']:,.0f}x**" in part and f"{d['scipy_rate']:.0f} combinations/s" in part
    assert d["met"] == {"scipy": False, "closed_form": True}
