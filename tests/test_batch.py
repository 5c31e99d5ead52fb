"""Batching: vmapped results equal one-by-one results, invalid rows are data, compiled functions are reused."""

import math

import jax
import numpy as np
import pytest
from conftest import tree_allclose

import pdm
from pdm.models import batch as _models


@pytest.mark.parametrize("model", [pytest.param("rolling", marks=pytest.mark.slow), "paper"])
def test_batched_equals_one_by_one(basic, model):
    slopes = np.radians([0.9, 1.8, 2.7, 3.6, 4.5])
    radii = np.array([0.027167, 0.028136, 0.030, 0.030915, 0.031847])
    b, axes = pdm.batch(basic, {"platform.slope": slopes, "object.r_small": radii})
    got = pdm.evaluate(b, axes, model)
    for i in range(5):
        one = pdm.metrics(pdm.replace(basic, {"platform.slope": slopes[i], "object.r_small": radii[i]}), model)
        row = jax.tree_util.tree_map(lambda x, i=i: x[i], got)
        assert tree_allclose(row, one, rtol=1e-12)


def test_invalid_rows_are_flagged_not_raised(basic):
    b, axes = pdm.batch(
        basic,
        {
            "object.r_small": [0.030, 0.040, 0.030, 0.030, 0.030],
            "platform.slope": [math.radians(2.7), 0.047, -0.01, 0.047, 0.047],
            "contact.mu_static": [0.6, 0.6, 0.6, 0.01, 0.6],
            "contact.mu_dynamic": [0.4, 0.4, 0.4, 0.01, 0.4],  # kinetic friction <= static (a validity rule)
            "contact.rolling_resistance": [0.0, 0.0, 0.0, 0.0, 0.2],
        },
    )
    m = pdm.evaluate(b, axes, "rolling")
    assert [pdm.STATUS[int(s)] for s in m.status] == ["ok", "invalid", "invalid", "slips", "invalid"]
    assert "r_big must be larger" in pdm.describe_flags(int(m.flags[1]))
    assert "slope must be in" in pdm.describe_flags(int(m.flags[2]))
    assert "required friction exceeds" in pdm.describe_flags(int(m.flags[3]))
    assert "does not start rolling" in pdm.describe_flags(int(m.flags[4]))
    assert np.isnan(float(m.t_quarter[1])) and np.isfinite(float(m.t_quarter[3]))
    # a valid row is unaffected by its invalid neighbours, and its gradient stays finite
    assert float(m.t_quarter[0]) == pytest.approx(float(pdm.metrics(basic).t_quarter), rel=1e-12)


@pytest.mark.slow
def test_gradient_of_batch_ignores_invalid_rows(basic):
    b, axes = pdm.batch(basic, {"object.r_small": [0.030, 0.040]})

    def total(rs):
        q = pdm.replace(b, {"object.r_small": rs})
        return np.nan_to_num(0.0) + jax.numpy.nansum(pdm.evaluate(q, axes, "rolling").t_quarter)

    g = jax.grad(total)(b.object.r_small)
    assert np.isfinite(np.asarray(g)).all() and float(g[1]) == 0.0


@pytest.mark.slow
def test_second_call_does_not_recompile(basic):
    b1, axes = pdm.batch(basic, {"platform.slope": np.radians(np.linspace(1, 4, 64))})
    b2, _ = pdm.batch(basic, {"platform.slope": np.radians(np.linspace(0.5, 5, 64))})
    jax.block_until_ready(pdm.evaluate(b1, axes, "rolling"))
    before = _models._chunk_metrics._cache_size()
    jax.block_until_ready(pdm.evaluate(b2, axes, "rolling"))
    assert _models._chunk_metrics._cache_size() == before


def test_state_at_heading_and_position(basic):
    t_q = float(pdm.metrics(basic).t_quarter)
    heading, xyz = pdm.state_at(basic, [0.0, t_q])
    assert float(heading[0]) == 0.0 and float(heading[1]) == pytest.approx(math.pi / 2, abs=1e-9)
    np.testing.assert_allclose(np.asarray(xyz[0, :2]), 0.0, atol=1e-15)
