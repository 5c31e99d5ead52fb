"""The runner package (pdm.runner): its re-exports, a sweep's plan that writes nothing, the JAX settings left to
the caller, and chunks whose evaluation fails becoming 'failed' rows (the typed ChunkResult the store reads)."""

from pathlib import Path

import jax
import numpy as np
import pytest
import yaml

import pdm.runner
from pdm.core.errors import ConfigError
from pdm.io.specs import load_spec
from pdm.io.store import ChunkResult, chunk_table
from pdm.runner import plan_sweep, run_sweep
from pdm.runner.chunks import evaluate_job

BASE = str(Path(__file__).resolve().parents[1] / "configs" / "paper_basic.yaml")


def _spec(tmp_path, **kw):
    doc = {
        "name": "t",
        "base": BASE,
        "model": "paper",
        "method": "grid",
        "chunk_size": 2,
        "parameters": {"platform.slope": {"values": ["1 deg", "2 deg", "3 deg"]}},
        "outputs": ["R", "t_quarter", "slips"],
        **kw,
    }
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(doc))
    return load_spec(path)


def test_every_exported_name_resolves():
    for name in pdm.runner.__all__:
        assert getattr(pdm.runner, name) is not None, name
    with pytest.raises(AttributeError):
        pdm.runner.no_such_name


def test_plan_writes_nothing_and_cuts_the_table_into_chunks(tmp_path):
    out = tmp_path / "o"
    plan = plan_sweep(_spec(tmp_path), out)
    assert not out.exists()
    assert (plan.n, plan.size, plan.n_chunks) == (3, 2, 2)
    assert [plan.rows_of(k) for k in range(plan.n_chunks)] == [(0, 2), (2, 3)]
    job = plan.job(1)  # the last chunk, padded to the chunk size by repeating its last row
    assert (job.start, job.stop, job.size) == (2, 3, 2)
    np.testing.assert_array_equal(job.columns["platform.slope"], np.radians([3.0, 3.0]))
    assert plan.manifest["n_chunks"] == 2 and plan.manifest["status"] == "running"


def test_plan_refuses_a_custom_table_without_the_spec_columns(tmp_path):
    import pandas as pd

    with pytest.raises(ConfigError, match=r"platform\.slope"):
        plan_sweep(_spec(tmp_path), tmp_path / "o", table=pd.DataFrame({"object.r_small": [0.03]}))
    assert not (tmp_path / "o").exists()


def test_run_sweep_leaves_the_jax_settings_to_the_caller(tmp_path):
    """Only entry points call pdm.setup_jax: a sweep run from Python keeps the caller's cache settings."""
    before = (jax.config.jax_compilation_cache_dir, jax.config.jax_persistent_cache_min_compile_time_secs)
    jax.config.update("jax_compilation_cache_dir", None)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 7.0)
    try:
        df = run_sweep(_spec(tmp_path), out=tmp_path / "o", progress=False)
        after = (jax.config.jax_compilation_cache_dir, jax.config.jax_persistent_cache_min_compile_time_secs)
    finally:
        jax.config.update("jax_compilation_cache_dir", before[0])
        jax.config.update("jax_persistent_cache_min_compile_time_secs", before[1])
    assert after == (None, 7.0)
    assert len(df) == 3 and (df["status"] == "ok").all()


def test_a_chunk_that_cannot_be_evaluated_becomes_failed_rows(tmp_path):
    plan = plan_sweep(_spec(tmp_path), tmp_path / "o")
    job = plan.job(0)
    bad = type(job)(**{**vars(job), "model": "no-such-model"})
    res = evaluate_job(bad)
    assert isinstance(res, ChunkResult) and res.extra is None
    assert all(e.startswith("evaluation failed: ") for e in res.errors)
    table = chunk_table(plan.spec, plan.cols, job.start, job.stop, res)
    assert table.column("status").to_pylist() == ["failed", "failed"]
    assert table.column("reason").to_pylist() == list(res.errors)
