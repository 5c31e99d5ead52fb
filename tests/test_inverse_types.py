"""The inverse layer's typed results (issue 20): the optimiser's MinimizeResult, the fit's Uncertainty record, and
uncertainty() computing only the interval method asked for (the 400-draw bootstrap and HAC only when asked)."""

import dataclasses
from types import SimpleNamespace

import jax.numpy as jnp
import numpy as np
import pytest

from pdm.inverse import stats as _stats
from pdm.inverse.free import FreeParam
from pdm.inverse.optimize import MinimizeResult, Optimizer, minimize


def _problem(T=60, n=2, seed=3):
    """A duck-typed fit problem of one tracked run (x, y per frame), its residuals r and Jacobian J."""
    rng = np.random.default_rng(seed)
    run = SimpleNamespace(kind="trajectory", label="run", n_residuals=2 * T, data=SimpleNamespace(n=T))
    free = [FreeParam("a", 0.5, 0.0, 1.0), FreeParam("b", 2.0, None, None)][:n]
    J = rng.normal(size=(2 * T, n))
    r = np.cumsum(rng.normal(size=2 * T)) * 0.1  # smooth: a misfit for the AR(1) model to find
    return SimpleNamespace(datasets=[run], free=free, base=None), np.array([0.5, 2.0][:n]), r, J


def _uncertainty(settings=None):
    prob, x, r, J = _problem()
    cov_gn = np.linalg.inv(J.T @ J)
    return _stats.uncertainty(prob, x, r, J, cov_gn, 1.96, None, settings)


def test_default_computes_only_the_chosen_method(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("computed although not asked for")

    monkeypatch.setattr(_stats, "block_bootstrap_covariance", refuse)
    monkeypatch.setattr(_stats, "hac_covariance", refuse)
    unc = _uncertainty()
    assert isinstance(unc, _stats.Uncertainty) and dataclasses.is_dataclass(unc)
    assert unc.method == "ar1" and set(unc.candidates) == {"gauss-newton", "ar1"}
    assert unc.covariance.shape == (2, 2) and unc.stderr.shape == (2,) and len(unc.ci95) == 2
    assert unc.model_form is None  # no refit given
    with pytest.raises(AssertionError, match="not asked"):
        _uncertainty({"method": "bootstrap"})


def test_candidates_asked_for_leave_the_default_numbers_unchanged():
    default, every = _uncertainty(), _uncertainty({"candidates": "all"})
    assert set(every.candidates) == {"gauss-newton", "hac", "bootstrap", "ar1"}
    assert list(every.candidates) == ["gauss-newton", "hac", "bootstrap", "ar1"]  # the order result.json shows
    np.testing.assert_array_equal(default.covariance, every.covariance)
    assert default.ci95 == every.ci95 and default.description == every.description
    assert default.candidates["ar1"] == every.candidates["ar1"]
    assert every.bandwidth == default.bandwidth  # reported whatever the method
    prob, _, r, J = _problem()
    layout = _stats.residual_layout(prob.datasets)
    assert default.bandwidth == _stats.hac_covariance(J, r, layout)[1]  # the bandwidth HAC would use
    hac = _uncertainty({"method": "hac"})
    np.testing.assert_array_equal(hac.covariance, _stats.hac_covariance(J, r, layout)[0])
    assert set(hac.candidates) == {"gauss-newton", "hac"}


def test_candidates_setting_is_checked():
    assert _stats.parse_settings({"candidates": ["hac"]})["candidates"] == ("hac",)
    assert _stats.parse_settings(None)["candidates"] == ()
    with pytest.raises(ValueError, match=r"intervals\.candidates"):
        _stats.parse_settings({"candidates": ["jackknife"]})


def test_minimize_returns_a_typed_result():  # float64: tests/conftest.py
    def fun(z, c):
        return jnp.sum((z - c) ** 2), 2 * (z - c)

    res = minimize(fun, jnp.zeros(2), Optimizer(), (jnp.array([1.0, -2.0]),))
    assert isinstance(res, MinimizeResult) and res.reason == "gtol"
    np.testing.assert_allclose(res.z, [1.0, -2.0])
    assert res.history.shape == (res.iterations + 1, 2) and res.adam_history.shape == (0,)
    assert res["reason"] == res.reason and res.nonfinite_jacobian == ()  # the former dict keys still read
