"""Sweeps: spec validation, expansion, the chunked store, robustness (invalid rows, kill -9 + resume), Dask."""

import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import ULP_RTOL

import pdm
from pdm.cli import main
from pdm.io.specs import load_spec
from pdm.runner import run_sweep
from pdm.sweep import expand as _expand
from pdm.sweep.expand import expand_spec, from_unit, sample_table

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "sweeps"
BASE = str(ROOT / "configs" / "paper_basic.yaml")
SUMMARY_TAIL = ["status", "reason"]


def spec_doc(**kw):
    doc = {
        "name": "t",
        "base": BASE,
        "model": "paper",
        "method": "grid",
        "parameters": {
            "platform.slope": {"values": ["1 deg", "2 deg", "3 deg"]},
            "object.r_small": {"min": "28 mm", "max": "31 mm", "num": 4},
        },
        "outputs": ["R", "R_max", "t_quarter", "slips"],
    }
    doc.update(kw)
    return doc


def write_spec(tmp_path, filename="spec.yaml", **kw):
    p = tmp_path / filename
    p.write_text(yaml.safe_dump(spec_doc(**kw), sort_keys=False))
    return p


# ------------------------------------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    "change, message",
    [
        (
            {"parameters": {"platform.slop": {"values": ["1 deg"]}}},
            "parameters.platform.slop: {'values': ['1 deg']}: is not a known parameter (did you mean 'parameters.platform.slope'",
        ),
        (
            {"method": "sobol", "n_samples": 1000, "parameters": {"platform.slope": {"min": "1 deg", "max": "2 deg"}}},
            "n_samples: 1000: method sobol needs a power of 2 (e.g. 512 or 1024)",
        ),
        (
            {"parameters": {"platform.slope": {"min": "2 deg", "max": "1 deg", "num": 3}}},
            "parameters.platform.slope.max: '1 deg': must be greater than min ('2 deg')",
        ),
        (
            {"parameters": {"platform.slope": {"values": ["1 mm"]}}},
            "parameters.platform.slope.values[0]: '1 mm': must be an angle",
        ),
        (
            {"parameters": {"object.r_small": {"min": "28 kg", "max": "31 mm", "num": 2}}},
            "parameters.object.r_small.min: '28 kg': has the wrong dimension",
        ),
        (
            {"parameters": {"object.material": {"values": ["steel", "unobtainium"]}}},
            "parameters.object.material.values[1]: 'unobtainium': is not in materials.yaml",
        ),
        (
            {"parameters": {"twin.iterations": {"values": [1, 2]}}},
            "is a static (compile-time) setting: only value: is allowed",
        ),
        ({"parameters": {"platform.slope": {"min": "1 deg", "max": "2 deg"}}}, "a grid over min:/max: needs num:"),
        (
            {"method": "lhs", "parameters": {"platform.slope": {"min": "1 deg", "max": "2 deg"}}},
            "n_samples: None: is required for method lhs",
        ),
        ({"n_samples": 4}, "n_samples: 4: only for methods random, lhs, sobol"),
        (
            {
                "method": "lhs",
                "n_samples": 4,
                "parameters": {"object.r_small": {"distribution": "normal", "mu": "30 mm"}},
            },
            "distribution normal needs mu: and sigma:",
        ),
        (
            {"parameters": {"object.r_small": {"values": ["30 mm"], "num": 2}}},
            "parameters.object.r_small.num: 2: not allowed with values:",
        ),
        (
            {"parameters": {"object.r_small": {"valus": ["30 mm"]}}},
            "parameters.object.r_small.valus: ['30 mm']: is not a parameter key (did you mean 'values'",
        ),
        ({"outputs": ["t_quater"]}, "outputs: 't_quater': is not an output"),
        ({"methd": "grid"}, "methd: 'grid': is not a sweep spec key (did you mean 'method'"),
        ({"model": "twinn"}, "model: 'twinn': must be one of paper, rolling, twin"),
        ({"sensitivity": {"global": "sobol", "n_base": 1000}}, "sensitivity.n_base: 1000: must be a power of 2"),
        ({"sensitivity": {"locl": True}}, "sensitivity.locl: True: is not a sensitivity key (did you mean 'local'"),
        (
            {"sensitivity": {"with_respect_to": ["platform.slop"]}},
            "sensitivity.with_respect_to: 'platform.slop': is not a continuous parameter",
        ),
        ({"parameters": {"platform.slope": {"values": ["1 deg", "1 deg"]}}}, "must be distinct"),
    ],
)
def test_spec_errors_are_one_line(tmp_path, change, message):
    with pytest.raises(pdm.ConfigError) as e:
        load_spec(write_spec(tmp_path, **change))
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_cli_bad_spec_exits_2_with_one_line(tmp_path, capsys):
    spec = write_spec(
        tmp_path, method="sobol", n_samples=100, parameters={"platform.slope": {"min": "1 deg", "max": "2 deg"}}
    )
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "power of 2" in err
    assert not (tmp_path / "o").exists()


def test_overrides_model_seed_and_fixed_values(tmp_path):
    spec = load_spec(
        write_spec(tmp_path),
        ["model=rolling", "contact.mu_static=0.3", "contact.mu_dynamic=0.3", "simulation.duration=4 s"],
    )
    assert spec.model == "rolling"
    assert spec.base.contact.mu_static == 0.3 and spec.base.simulation.duration == 4.0
    with pytest.raises(pdm.ConfigError, match="is swept by the spec"):
        load_spec(write_spec(tmp_path), ["platform.slope=1 deg"])
    with pytest.raises(pdm.ConfigError, match="did you mean"):
        load_spec(write_spec(tmp_path), ["contact.mu_statc=0.3"])


def test_sensitivity_block_passes_through_to_manifest(tmp_path):
    block = {"local": True, "with_respect_to": ["platform.slope", "object.r_small"], "global": "sobol", "n_base": 8}
    spec_path = write_spec(tmp_path, sensitivity=block)
    spec = load_spec(spec_path)
    assert spec.sensitivity == block
    run_sweep(spec, out=tmp_path / "o", progress=False)
    assert json.loads((tmp_path / "o" / "manifest.json").read_text())["sensitivity"] == block


# ------------------------------------------------------------------------------------------------- expansion
def test_grid_expansion_c_order_si():
    spec = load_spec(spec_doc(), base_dir=ROOT)
    t = sample_table(spec)
    assert list(t.columns) == ["sample", "platform.slope", "object.r_small"]
    expected = [(math.radians(s), r) for s in (1.0, 2.0, 3.0) for r in (0.028, 0.029, 0.030, 0.031)]
    np.testing.assert_allclose(t[["platform.slope", "object.r_small"]].to_numpy(), expected)  # every grid point, once
    assert spec.n_rows == len(t)
    np.testing.assert_allclose(t["platform.slope"][:4], math.radians(1.0))  # first parameter varies slowest
    np.testing.assert_allclose(t["object.r_small"][:4], [0.028, 0.029, 0.030, 0.031])
    np.testing.assert_array_equal(t["sample"], np.arange(12))


@pytest.mark.parametrize("method, n", [("random", 50), ("lhs", 50), ("sobol", 64)])
def test_sampled_designs_in_bounds_and_reproducible(method, n):
    params = {
        "platform.slope": {"min": "1 deg", "max": "3 deg"},
        "contact.rolling_resistance": {"min": 1e-4, "max": 1e-2, "distribution": "log_uniform_values"},
        "object.axle_length": {
            "distribution": "normal",
            "mu": "213 mm",
            "sigma": "5 mm",
            "min": "205 mm",
            "max": "220 mm",
        },
        "object.material": {"values": ["steel", "wood", "brass"]},
    }
    spec = load_spec(spec_doc(method=method, n_samples=n, seed=3, parameters=params), base_dir=ROOT)
    a, b = sample_table(spec), sample_table(spec)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert len(a) == n
    s = a["platform.slope"].to_numpy()
    assert np.all((s >= math.radians(1)) & (s <= math.radians(3)))
    c = a["contact.rolling_resistance"].to_numpy()
    assert np.all((c >= 1e-4) & (c <= 1e-2))
    L = a["object.axle_length"].to_numpy()
    assert np.all((L >= 0.205) & (L <= 0.220))
    assert set(a["object.material"]) <= {"steel", "wood", "brass"}
    # A swept material supplies density and friction per row (the base config's steel values do not stick).
    wood = a[a["object.material"] == "wood"]
    assert len(wood) and np.allclose(wood["object.density"], 438.7)
    other = load_spec(spec_doc(method=method, n_samples=n, seed=4, parameters=params), base_dir=ROOT)
    assert not np.array_equal(sample_table(other)["platform.slope"], s)


def test_sobol_is_the_scipy_design():
    from scipy.stats import qmc

    params = {"platform.slope": {"min": "1 deg", "max": "3 deg"}, "object.r_small": {"min": "28 mm", "max": "31 mm"}}
    spec = load_spec(spec_doc(method="sobol", n_samples=16, seed=5, parameters=params), base_dir=ROOT)
    u = _expand._qmc("sobol", 2, 5).random_base2(4)
    cols = from_unit(spec, u)
    t = sample_table(spec)
    np.testing.assert_array_equal(t["platform.slope"], cols["platform.slope"])
    assert qmc.discrepancy(u) < 0.05


def test_expand_spec_matches_bare_evaluate():
    spec = load_spec(spec_doc(), base_dir=ROOT)
    exp = expand_spec(spec)
    m = pdm.evaluate(exp.params, exp.in_axes, "paper")
    assert np.asarray(m.t_quarter).shape == (12,)


# ------------------------------------------------------------------------------------------ runner and store
def test_run_writes_store_and_equals_bare_evaluate(tmp_path):
    import pdm.models.batch as models

    spec = load_spec(spec_doc(chunk_size=5), base_dir=ROOT)  # 12 rows -> chunks of 5, 5, 2 (padded to 5)
    before = models._chunk_metrics._cache_size()
    df = run_sweep(spec, out=tmp_path / "o", progress=False)
    assert models._chunk_metrics._cache_size() - before <= 1  # one compiled shape serves every chunk
    assert list(df.columns) == [
        "sample",
        "platform.slope",
        "object.r_small",
        "R",
        "R_max",
        "t_quarter",
        "slips",
        *SUMMARY_TAIL,
    ]
    assert sorted(p.name for p in (tmp_path / "o" / "chunks").iterdir()) == [
        f"chunk-00000{i}.parquet" for i in range(3)
    ]
    exp = expand_spec(spec)
    m = pdm.evaluate(exp.params, exp.in_axes, "paper")
    # One evaluate of 12 rows against chunks of 5: XLA promises no bit-identical results across batch shapes (a
    # vectorised loop's remainder, a fused reduction's order), and on a 2-core AMD EPYC 2 of 12 t_quarter differ by
    # 1 ulp; a few ulp of float64 is the honest statement. Bit-equality holds, and is checked, for the same chunk
    # shape: the CSV round-trip and the grid below, and the resume / Dask tests (same chunks, other processes).
    for k in ("R", "R_max", "t_quarter"):
        np.testing.assert_allclose(df[k].to_numpy(), np.asarray(getattr(m, k)), rtol=ULP_RTOL, atol=0)
    assert set(df["status"]) == {"ok"} and df["reason"].fillna("").eq("").all()
    csv = pd.read_csv(tmp_path / "o" / "summary.csv")
    np.testing.assert_array_equal(csv["t_quarter"].to_numpy(), df["t_quarter"].to_numpy())  # CSV round-trips exactly
    man = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert man["status"] == "complete" and man["n_chunks"] == 3 and man["seed"] == 0
    assert {"jax", "numpy", "pdm-sim"} <= set(man["versions"]) and len(man["spec_hash"]) == 64
    assert all(c["status"] == "done" for c in man["chunks"].values())
    import xarray as xr

    with xr.open_dataset(tmp_path / "o" / "grid.nc") as ds:
        assert ds["t_quarter"].dims == ("platform.slope", "object.r_small")
        np.testing.assert_array_equal(ds["t_quarter"].values.ravel(), df["t_quarter"].to_numpy())
        np.testing.assert_allclose(ds["object.r_small"].values, [0.028, 0.029, 0.030, 0.031])
        assert ds["t_quarter"].attrs["units"] == "s"


def test_material_grid_and_netcdf(tmp_path):
    params = {"object.material": {"values": ["steel", "wood"]}, "platform.slope": {"values": ["1.8 deg", "2.8 deg"]}}
    df = run_sweep(load_spec(spec_doc(parameters=params), base_dir=ROOT), out=tmp_path / "o", progress=False)
    assert list(df.columns[:6]) == [
        "sample",
        "object.material",
        "platform.slope",
        "object.density",
        "contact.mu_static",
        "contact.mu_dynamic",
    ]
    assert list(df["object.material"]) == ["steel", "steel", "wood", "wood"]
    np.testing.assert_allclose(df["object.density"], [7975, 7975, 438.7, 438.7])
    import xarray as xr

    with xr.open_dataset(tmp_path / "o" / "grid.nc") as ds:
        assert list(ds["object.material"].values) == ["steel", "wood"]
        np.testing.assert_allclose(ds["object.density"].values, [7975, 438.7])
        assert list(ds["status"].values.ravel()) == list(df["status"])


def test_invalid_and_failing_rows_are_data(tmp_path, monkeypatch):
    params = {
        "object.r_small": {"values": ["30 mm", "40 mm"]},  # 40 mm > r_big: invalid
        "contact.rolling_resistance": {"values": [0.0, 0.5]},  # 0.5 holds it: does not start
        "contact.mu_static": {"values": [0.6, 0.01]},  # 0.01: slips
        "contact.mu_dynamic": {"value": 0.01},  # kinetic friction <= static (a validity rule)
    }
    spec = load_spec(
        spec_doc(model="rolling", parameters=params, outputs=["t_quarter", "slip_margin", "flags"]), base_dir=ROOT
    )
    df = run_sweep(spec, out=tmp_path / "a", progress=False)
    by = df.set_index(["object.r_small", "contact.rolling_resistance", "contact.mu_static"])
    assert by.loc[(0.03, 0.0, 0.6), "status"] == "ok"
    assert by.loc[(0.03, 0.0, 0.01), "status"] == "slips"
    assert "required friction exceeds" in by.loc[(0.03, 0.0, 0.01), "reason"]
    assert (
        by.loc[(0.04, 0.0, 0.6), "status"] == "invalid" and "r_big must be larger" in by.loc[(0.04, 0.0, 0.6), "reason"]
    )
    assert (
        by.loc[(0.03, 0.5, 0.6), "status"] == "invalid"
        and "does not start rolling" in by.loc[(0.03, 0.5, 0.6), "reason"]
    )
    assert np.isnan(by.loc[(0.04, 0.0, 0.6), "t_quarter"])

    # A combination whose evaluation raises is a 'failed' row; the rest of its chunk still evaluates.
    real = pdm.models.batch.evaluate

    def flaky(params, in_axes, model="rolling"):
        if np.any(np.asarray(params.object.r_small) > 0.0305):
            raise FloatingPointError("boom\nsecond line")
        return real(params, in_axes, model)

    monkeypatch.setattr(pdm.models.batch, "evaluate", flaky)
    params2 = {"object.r_small": {"values": ["29 mm", "30 mm", "31 mm"]}}
    df2 = run_sweep(load_spec(spec_doc(parameters=params2), base_dir=ROOT), out=tmp_path / "b", progress=False)
    assert list(df2["status"]) == ["ok", "ok", "failed"]
    assert df2["reason"].iloc[2] == "evaluation failed: FloatingPointError: boom"
    assert np.isnan(df2["t_quarter"].iloc[2]) and np.isfinite(df2["t_quarter"].iloc[0])


def test_same_seed_same_results_and_refusals(tmp_path):
    doc = spec_doc(
        method="lhs",
        n_samples=20,
        seed=11,
        parameters={"platform.slope": {"min": "1 deg", "max": "4 deg"}},
        chunk_size=7,
    )
    s1 = write_spec(tmp_path, "a.yaml", **doc)
    a = run_sweep(s1, out=tmp_path / "a", progress=False)
    b = run_sweep(s1, out=tmp_path / "b", progress=False)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert (tmp_path / "a" / "summary.csv").read_bytes() == (tmp_path / "b" / "summary.csv").read_bytes()
    # Same folder without --resume: a finished run of the same spec is reported complete (every README command can
    # be run twice), nothing recomputed. Resume of a finished run: the same result again.
    again = run_sweep(s1, out=tmp_path / "a", progress=False)
    assert again.attrs["pdm_state"] == "complete"
    pd.testing.assert_frame_equal(again, a, check_exact=True)
    pd.testing.assert_frame_equal(run_sweep(s1, out=tmp_path / "a", resume=True, progress=False), a, check_exact=True)
    # A changed spec is refused on resume, naming what changed.
    with pytest.raises(Exception, match=r"--resume: the spec differs .*changed: seed"):
        run_sweep(s1, out=tmp_path / "a", resume=True, overrides=["seed=12"], progress=False)
    doc["parameters"]["platform.slope"]["max"] = "5 deg"
    s2 = write_spec(tmp_path, "a.yaml", **doc)
    assert main(["sweep", str(s2), "--out", str(tmp_path / "a"), "--resume", "--no-progress"]) == 2


def slope_in_degrees(params, in_axes, model):
    """An extra column for run_sweep(extra=...): module level, batch in, arrays of the chunk's shape out."""
    return {
        "extra.slope_deg": np.degrees(np.asarray(params.platform.slope)),
        "extra.model_is_paper": np.full(np.shape(params.platform.slope), model == "paper"),
    }


def test_extra_columns_hook(tmp_path):
    spec = load_spec(spec_doc(chunk_size=5), base_dir=ROOT)
    names = ("extra.slope_deg", "extra.model_is_paper")
    df = run_sweep(spec, out=tmp_path / "o", progress=False, extra=slope_in_degrees, extra_names=names)
    assert list(df.columns[-4:]) == [*names, "status", "reason"]
    np.testing.assert_allclose(df["extra.slope_deg"], np.degrees(df["platform.slope"]))
    assert (df["extra.model_is_paper"] == 1.0).all()
    import xarray as xr

    with xr.open_dataset(tmp_path / "o" / "grid.nc") as ds:
        assert ds["extra.slope_deg"].dims == ("platform.slope", "object.r_small")
    with pytest.raises(Exception, match="extra columns"):
        run_sweep(spec, out=tmp_path / "o", resume=True, progress=False)


def _chunks(d):
    c = Path(d) / "chunks"
    return len(list(c.glob("chunk-*.parquet"))) if c.is_dir() else 0


# The CLI in a subprocess, slowed down by the test itself (a sleep after each stored chunk, patched in here: the
# product has no test hook), so that a kill lands between chunks.
_SLOW_CLI = """
import sys, time
import pdm.io.store as store
from pdm.cli import main
record = store.ResultsStore.record_chunk
def slow(self, *a, **k):
    record(self, *a, **k)
    time.sleep(float(sys.argv[1]))
store.ResultsStore.record_chunk = slow
sys.exit(main(sys.argv[2:]))
"""


def _start(spec, out, throttle="0.05"):
    cmd = [sys.executable, "-c", _SLOW_CLI, throttle, "sweep", str(spec), "--out", str(out), "--no-progress"]
    return subprocess.Popen([*cmd, "--resume"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _kill_after(proc, out, n_chunks, timeout=90):
    t0 = time.monotonic()
    while _chunks(out) < n_chunks:
        if proc.poll() is not None:
            raise AssertionError(f"sweep ended before it was killed: {proc.stderr.read().decode()[-2000:]}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError("sweep too slow to reach the kill point")
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL


@pytest.mark.slow
def test_kill_9_then_resume_equals_uninterrupted(tmp_path):
    doc = spec_doc(
        method="random",
        n_samples=150,
        seed=1,
        chunk_size=4,
        parameters={
            "platform.slope": {"min": "1 deg", "max": "4 deg"},
            "object.material": {"values": ["steel", "brass"]},
        },
    )
    spec = write_spec(tmp_path, **doc)
    ref = run_sweep(spec, out=tmp_path / "ref", progress=False)
    out = tmp_path / "run"
    p = _start(spec, out)  # --resume on an empty folder starts the run
    _kill_after(p, out, 3)
    first = _chunks(out)
    assert 3 <= first < 38 and not (out / "summary.parquet").exists()
    p = _start(spec, out)  # killed again, later
    _kill_after(p, out, first + 5)
    res = run_sweep(spec, out=out, resume=True, progress=False)
    pd.testing.assert_frame_equal(res, ref, check_exact=True)
    assert (out / "summary.csv").read_bytes() == (tmp_path / "ref" / "summary.csv").read_bytes()
    assert not list(out.rglob(".*.tmp-*"))
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "complete" and set(man["chunks"]) == {str(i) for i in range(math.ceil(150 / 4))}


# ---------------------------------------------------------------------------------------------------- Dask
@pytest.mark.slow
def test_dask_local_cluster_of_two_equals_in_process(tmp_path):
    pytest.importorskip("distributed")
    doc = spec_doc(
        method="lhs",
        n_samples=40,
        seed=2,
        chunk_size=8,
        parameters={
            "platform.slope": {"min": "1 deg", "max": "4 deg"},
            "object.r_small": {"min": "28 mm", "max": "31 mm"},
        },
    )
    spec = write_spec(tmp_path, **doc)
    local = run_sweep(spec, out=tmp_path / "local", progress=False)
    dist = run_sweep(spec, out=tmp_path / "dask", scheduler="local:2", progress=False)
    pd.testing.assert_frame_equal(dist, local, check_exact=True)
    assert (tmp_path / "dask" / "summary.csv").read_bytes() == (tmp_path / "local" / "summary.csv").read_bytes()


def test_scheduler_argument_checked(tmp_path):
    spec = write_spec(tmp_path)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--scheduler", "local:zero"]) == 2


# ------------------------------------------------------------------------------------------- shipped sweeps
def test_shipped_specs_validate_and_sizes():
    sizes = {p.stem: load_spec(p).n_rows for p in SWEEPS.glob("*.yaml")}
    assert sizes["table1_slope"] == 5 and sizes["table2_material"] == 4 and sizes["table3_small_radius"] == 5
    assert sizes["design_space"] >= 100_000 and load_spec(SWEEPS / "design_space.yaml").model == "rolling"
    assert sizes["twin_design"] >= 1_000 and load_spec(SWEEPS / "twin_design.yaml").model == "twin"
    for name in ("table1_slope", "table2_material", "table3_small_radius"):
        s = load_spec(SWEEPS / f"{name}.yaml")
        assert s.reference is not None and s.reference.is_file()
    assert math.isclose(math.degrees(load_spec(SWEEPS / "table2_material.yaml").base.platform.slope), 2.8)
    assert math.isclose(math.degrees(load_spec(SWEEPS / "table3_small_radius.yaml").base.platform.slope), 2.7)


def test_table_sweep_runs_with_another_model_from_the_cli(tmp_path, capsys):
    out = tmp_path / "t2"
    assert (
        main(
            ["sweep", str(SWEEPS / "table2_material.yaml"), "--set", "model=paper", "--out", str(out), "--no-progress"]
        )
        == 0
    )
    df = pdm.load_results(out)
    assert list(df["object.material"]) == ["steel", "wood", "brass", "copper"]
    assert json.loads((out / "manifest.json").read_text())["model"] == "paper"
    assert "4 combinations (4 ok)" in capsys.readouterr().out


@pytest.mark.skipif(importlib.util.find_spec("mujoco") is None, reason="mujoco not available")
@pytest.mark.slow
def test_twin_sweep_tiny(tmp_path):
    doc = spec_doc(
        model="twin",
        parameters={"platform.slope": {"values": ["2 deg", "3 deg"]}, "simulation.duration": {"value": "0.5 s"}},
    )
    df = run_sweep(load_spec(doc, base_dir=ROOT), out=tmp_path / "tw", progress=False)
    np.testing.assert_allclose(df["platform.slope"], np.radians([2, 3]))  # both rows, in sample order
    assert set(df["status"]) <= set(pdm.STATUS)
