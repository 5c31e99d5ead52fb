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


def _rule_vs_plain_ad_rows(n=48, seed=11):
    """Random rows of the rolling model's design space: slope 0.5-5 deg, both radii, width, axle length, density,
    axle mass 0-0.1 kg, rolling resistance 0-0.004 (a quarter of the rows exactly 0, the default) and durations
    2-12 s (so that the run ends before, and after, the turning point)."""
    rng = np.random.default_rng(seed)
    crr = rng.uniform(0.0, 0.004, n)
    crr[: n // 4] = 0.0
    vals = {
        "platform.slope": np.radians(rng.uniform(0.5, 5.0, n)),
        "object.r_small": rng.uniform(0.024, 0.034, n),
        "object.r_big": rng.uniform(0.036, 0.040, n),
        "object.wheel_width": rng.uniform(0.015, 0.040, n),
        "object.axle_length": rng.uniform(0.15, 0.30, n),
        "object.density": rng.uniform(400.0, 9000.0, n),
        "object.axle_mass": rng.uniform(0.0, 0.1, n),
        "contact.rolling_resistance": crr,
        "simulation.duration": rng.uniform(2.0, 12.0, n),
    }
    return pdm.batch(pdm.load_config("configs/paper_basic.yaml"), vals)


@pytest.mark.slow  # ~3 min on the shared 2 cores: two Jacobian compiles (plain AD's is the slow one)
def test_rolling_derivative_rules_match_plain_ad():
    """The rolling model's hand-written derivative rules (the swing's closed-form quadrature and root sensitivities,
    the friction maximum's gradient rule; pdm.core.derivatives) against plain AD of the same computation, every
    differentiable metric w.r.t. every continuous parameter at 48 random rows: 1e-10 relative.

    The scale of an entry is the larger of |d metric / d p| and, for the differences d_max = R_max - R and
    d_max_half_turn, the derivatives of their two terms: AD itself loses those digits to the cancellation (measured
    3.8e-10 of d_max_half_turn's own size, 2.5e-11 of d_max's; both agree to 5e-13 on the scale of their terms).
    A derivative that is zero (rounding noise, ~1e-20) is held to an absolute 1e-12 of the output's largest value
    over the parameter's largest magnitude. Values are the same bit for bit (the rules change derivatives only)."""
    from pdm.core.derivatives import plain_ad
    from pdm.core.metrics import DIFFERENTIABLE_OUTPUTS

    b, axes = _rule_vs_plain_ad_rows()
    paths = [p for p in pdm.leaf_paths() if not p.startswith(("twin.", "penalty."))]
    names = (*DIFFERENTIABLE_OUTPUTS, "R_half_turn")

    def vec(q):
        m = pdm.metrics(q, "rolling")
        return jnp.stack([*(getattr(m, k) for k in DIFFERENTIABLE_OUTPUTS), m.d_max_half_turn + m.R])

    def jac_row(q):
        x0 = jnp.stack([jnp.asarray(pdm.get(q, k), dtype=float) for k in paths])
        return jax.jacfwd(lambda x: vec(pdm.replace(q, dict(zip(paths, x)))))(x0)

    def run():  # a fresh jit each time: the switch is read at trace time
        return [
            np.asarray(f(b))
            for f in (jax.jit(jax.vmap(vec, in_axes=(axes,))), jax.jit(jax.vmap(jac_row, in_axes=(axes,))))
        ]

    y1, j1 = run()
    with plain_ad():
        y0, j0 = run()
    np.testing.assert_array_equal(y1, y0)
    ok = np.isfinite(j0)
    assert ok.mean() > 0.9 and np.array_equal(ok, np.isfinite(j1))  # t_quarter = inf where the turn stops short
    scale = np.abs(j0)
    k = {n: i for i, n in enumerate(names)}
    for diff, terms in (("d_max", ("R_max", "R")), ("d_max_half_turn", ("R_half_turn", "R"))):
        scale[:, k[diff]] = np.maximum(scale[:, k[diff]], sum(np.abs(j0[:, k[t]]) for t in terms))
    # a derivative that is zero (d_max_half_turn w.r.t. the axle mass: ~1e-20 of rounding noise) is held to an
    # absolute floor of 1e-12 of the output's largest value over its parameter's largest magnitude (rows)
    xs = np.stack(
        [np.abs(np.broadcast_to(np.asarray(pdm.get(b, q), dtype=float), (y0.shape[0],))).max() for q in paths]
    )
    floor = 1e-2 * np.nanmax(np.where(np.isfinite(y0), np.abs(y0), 0.0), axis=0)[:, None] / np.where(xs > 0, xs, 1.0)
    scale = np.maximum(scale, floor[None])
    err = np.where(ok, np.abs(j1 - j0), 0.0)
    tol = 1e-10 * scale + 1e-300
    worst = np.unravel_index(np.argmax(err / tol), err.shape)
    assert (err <= tol).all(), (names[worst[1]], paths[worst[2]], j0[worst], j1[worst])
    # every metric and parameter was exercised: nonzero derivatives in every output, from every parameter the
    # model's metrics read (contact.mu_dynamic and the twin/penalty settings are not read; release.heading moves
    # the trajectory and the end of a run, while the Sec. 5 metrics assume the paper's release: docs/plan.md)
    nz = np.abs(np.where(ok, j0, 0.0)).max(axis=0) > 0
    assert nz.any(axis=1).all()
    unread = {"contact.mu_dynamic", "release.heading"}
    assert {paths[j] for j in np.flatnonzero(nz.any(axis=0))} == set(paths) - unread


@pytest.mark.slow  # two small Jacobian compiles
def test_plain_ad_switch_reaches_the_batch_engine():
    """``plain_ad`` is read at trace time: the engine's compiled Jacobian is keyed by it, so ``pdm.jacobian`` under
    the switch retraces (plain AD) instead of answering with the rules' compiled function -- same derivatives."""
    from pdm.core.derivatives import plain_ad
    from pdm.models import batch as engine

    b, axes = _rule_vs_plain_ad_rows(n=2, seed=3)
    wrt = ("platform.slope", "object.r_small", "contact.rolling_resistance")
    j1 = pdm.jacobian(b, axes, "rolling", wrt=wrt)["jacobian"]
    size = engine._chunk_jacobian._cache_size()
    with plain_ad():
        j0 = pdm.jacobian(b, axes, "rolling", wrt=wrt)["jacobian"]
    assert engine._chunk_jacobian._cache_size() == size + 1
    ok = np.isfinite(j0)
    assert np.array_equal(ok, np.isfinite(j1))
    np.testing.assert_allclose(j1[ok], j0[ok], rtol=1e-10, atol=1e-14)


@pytest.mark.slow  # ~20 s each on the shared 2 cores (eager op-by-op compiles)
@pytest.mark.parametrize("crr", [0.0, 0.003])
def test_swing_rule_and_w_partials_match_plain_ad(crr):
    """The fast part of the oracle: pdm.core.motion.swing_times's rule (d theta_max, d t(pi/2), d theta(T) w.r.t.
    the six coefficients of w and T) and w's closed-form partials against plain AD, one object, the run ending
    before (3 s) and after (20 s) the turning point: 1e-12 of each output's largest derivative."""
    from pdm.core import motion
    from pdm.core import rolling_dynamics as rd
    from pdm.core.derivatives import plain_ad

    p = pdm.replace(pdm.load_config("configs/paper_basic.yaml"), {"contact.rolling_resistance": crr})
    c = rd.dynamics(p).coefficients()
    for th in (0.3, 1.3, 2.9):
        dc, dth = rd._w_partials(th, c)
        np.testing.assert_allclose(dc, jax.grad(rd._w, argnums=1)(th, c), rtol=1e-12, atol=1e-14 * float(abs(dc).max()))
        assert float(dth) == pytest.approx(float(jax.grad(rd._w)(th, c)), rel=1e-12)

    def f(c, T):
        return jnp.stack(motion.swing_times(rd.SWING, c, T))

    for T in (3.0, 20.0):
        j1 = np.concatenate([np.asarray(x).reshape(3, -1) for x in jax.jacfwd(f, argnums=(0, 1))(c, T)], axis=1)
        with plain_ad():
            j0 = np.concatenate([np.asarray(x).reshape(3, -1) for x in jax.jacfwd(f, argnums=(0, 1))(c, T)], axis=1)
        scale = np.abs(j0).max(axis=1, keepdims=True)
        assert (np.abs(j1 - j0) <= 1e-12 * scale).all(), (T, np.abs(j1 - j0) / scale)
