"""Exact derivatives: forward and reverse AD of every metric w.r.t. every continuous parameter against central
finite differences in float64.

FD step h = 1e-6 |p| (one-sided second-order with h = 1e-7 for parameters at their bound 0): truncation O(h^2) ~ 1e-12 and round-off ~1e-16 / h ~ 1e-10
relative, so rtol 1e-5 leaves a wide margin while still catching a wrong derivative (a missing IFT term is an
O(1) error). atol covers derivatives that are exactly zero (R does not depend on the slope, ...).
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import pdm

FLOAT_METRICS = ("R", "R_max", "d_max", "d_rel", "t_quarter", "a0", "mu_required_max", "slip_margin")
PATHS = [p for p in pdm.leaf_paths() if not p.startswith("twin.")]


def _vector(p, model):
    m = pdm.metrics(p, model)
    return jnp.stack([jnp.asarray(getattr(m, k), dtype=float) for k in FLOAT_METRICS])


BASES = {
    # T = 6 s ends before the turning point: R_max through theta(T) (IFT of the time root)
    "basic": {},
    # T = 6 s is past the turning point: R_max through theta_max (IFT of w = 0), with dissipation and axle mass
    "steep, rolling resistance, axle": {
        "platform.slope": math.radians(4.5),
        "contact.rolling_resistance": 0.002,
        "object.axle_mass": 0.05,
    },
}


@pytest.fixture(
    scope="module",
    # the rolling model's second base compiles its own jacfwd/jacrev (about a minute under load): full suite only
    params=[
        pytest.param((m, b), marks=[pytest.mark.slow] if m == "rolling" and b != "basic" else [])
        for m in ("rolling", "paper")
        for b in BASES
    ],
)
def jac_case(request, basic):
    model, base = request.param
    p = pdm.replace(basic, BASES[base])
    f = jax.jit(lambda q: _vector(q, model))
    jf = jax.jit(jax.jacfwd(lambda q: _vector(q, model)))(p)
    jr = jax.jit(jax.jacrev(lambda q: _vector(q, model)))(p)
    return model, p, f, jf, jr


@pytest.mark.parametrize("path", PATHS)
def test_ad_matches_central_fd(jac_case, path):
    model, p, f, jf, jr = jac_case
    x = float(pdm.get(p, path))

    def at(v):
        return np.asarray(f(pdm.replace(p, {path: v})))

    if x != 0:
        h = 1e-6 * abs(x)
        fd = (at(x + h) - at(x - h)) / (2 * h)
    else:  # parameters at their lower bound 0 (no axle mass, no rolling resistance): one-sided, second order
        h = 1e-7
        fd = (-3 * at(x) + 4 * at(x + h) - at(x + 2 * h)) / (2 * h)
    fwd = np.asarray(pdm.get(jf, path))
    rev = np.asarray(pdm.get(jr, path))
    scale = np.abs(np.asarray(f(p))) / max(abs(x), 1e-3)
    assert np.all(np.isfinite(fwd)), (path, fwd)
    tol = 1e-5 * np.abs(fd) + 1e-7 * scale + 1e-12
    bad = np.abs(fwd - fd) > tol
    assert not bad.any(), f"{model} d/d{path}: " + ", ".join(
        f"{k}: AD {a:.6g} FD {b:.6g}" for k, a, b, x in zip(FLOAT_METRICS, fwd, fd, bad) if x
    )
    np.testing.assert_allclose(rev, fwd, rtol=1e-9, atol=1e-11 * scale.max(), err_msg=f"{model} rev vs fwd {path}")


@pytest.mark.slow
def test_t_quarter_derivative_is_not_a_step_count(basic):
    """d t_quarter / d slope is smooth: no jumps between nearby slopes (it would be piecewise constant if it
    went through an integer step count)."""
    g = jax.jit(jax.vmap(jax.grad(lambda s: pdm.metrics(pdm.replace(basic, {"platform.slope": s})).t_quarter)))
    s = jnp.linspace(0.04, 0.05, 101)
    d = np.asarray(g(s))
    assert np.all(d < 0)
    assert np.max(np.abs(np.diff(d, 2))) < 1e-3 * np.max(np.abs(d))
