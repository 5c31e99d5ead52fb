"""The ADAMS-style penalty-contact model (pdm._penalty): friction law, limits, energy, gradients, batching."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pdm.core.params import Params, batch, replace
from pdm.models import batch as _models
from pdm.models import penalty as _penalty
from pdm.models import rolling as _rolling

jax.config.update("jax_enable_x64", True)


def _adams_mu(v, mu_s, mu_d, v_s, v_d):
    """Independent transcription of ADAMS's 'Contact Friction Force Calculation' (magnitude of mu for v >= 0)."""

    def step(x, x0, h0, x1, h1):
        if x <= x0:
            return h0
        if x >= x1:
            return h1
        u = (x - x0) / (x1 - x0)
        return h0 + (h1 - h0) * u * u * (3 - 2 * u)

    if v < v_s:
        return -step(v, -v_s, mu_s, v_s, -mu_s)
    return step(v, v_s, mu_s, v_d, mu_d)


def test_friction_law_matches_adams_definition():
    mu_s, mu_d, v_s, v_d = 0.6, 0.4, 0.1, 1.0
    for v in (0.0, 1e-4, 0.03, 0.0999, 0.1, 0.1001, 0.37, 0.999, 1.0, 2.5):
        got = float(_penalty.friction_factor(v * v, mu_s, mu_d, v_s, v_d)) * v
        assert got == pytest.approx(_adams_mu(v, mu_s, mu_d, v_s, v_d), abs=1e-12), v
    # the linear "viscous" regime: mu/|v| -> 1.5 mu_s / v_s at rest, finite derivatives there
    assert float(_penalty.friction_factor(0.0, mu_s, mu_d, v_s, v_d)) == pytest.approx(1.5 * mu_s / v_s)
    g = jax.grad(lambda v2: _penalty.friction_factor(v2, mu_s, mu_d, v_s, v_d))(0.0)
    assert np.isfinite(float(g))


def test_release_state_is_static_equilibrium():
    """The initial penetrations carry the rigid model's release loads: normal forces sum to M g cos(beta)."""
    p = Params()
    b = _penalty._body(p)
    x, v, q, w, _, _ = _penalty.initial_state(p)
    c = _penalty._contacts(b, x, v, q, w)
    d = _rolling.dynamics(p)
    cf = _rolling.contact_forces(d, 0.0, 0.0, d.accel(0.0, 0.0))
    np.testing.assert_allclose(np.asarray(c.normal), [float(cf.N_s), float(cf.N_b)], rtol=1e-5)  # linearised tilt: 1e-6
    assert float(jnp.sum(c.normal)) == pytest.approx(float(d.geo.M) * 9.80665 * math.cos(p.platform.slope), rel=1e-5)


@pytest.mark.slow
def test_converges_to_rigid_rolling_with_stiff_contact_and_small_stiction_velocity():
    """v_s -> 0 and a stiff contact: t_pi/2 and R_max within 0.1 % of the exact rigid-rolling model, while the
    ADAMS defaults (v_s = 100 mm/s) are far from it (the test can fail)."""
    p = Params()
    rigid = _rolling.metrics(p)
    q = replace(
        p,
        {
            "penalty.stiffness": 1e6,
            "penalty.stiction_velocity": 1e-3,
            "penalty.friction_velocity": 1e-2,
            "penalty.substeps": 100,  # dt = 0.1 ms: the friction's relaxation rate ~ 1.5 mu_s N / (v_s m) is high
        },
    )
    m = _penalty.metrics(q)
    assert float(m.R_max) == pytest.approx(float(rigid.R_max), rel=1e-3)
    assert float(m.t_quarter) == pytest.approx(float(rigid.t_quarter), rel=1e-3)
    # equal regularised friction on both wheels splits the lateral force in proportion to the loads: the rigid
    # model's least-friction split, found there by a different argument (measured 0.10995 vs 0.10992)
    assert float(m.mu_required_max) == pytest.approx(float(rigid.mu_required_max), rel=1e-3)
    assert int(m.flags) == 0
    default = _penalty.metrics(p)
    assert float(default.R_max) - float(rigid.R_max) > 0.01  # > 10 mm of creep with ADAMS's defaults


def _short(p, duration=2.0, frames=201, substeps=10):
    return replace(p, {"simulation.duration": duration, "simulation.n_frames": frames, "penalty.substeps": substeps})


@pytest.mark.slow
def test_energy_balance():
    """Gravity work = kinetic + contact-spring energy change + dissipated energy (integrated alongside), to the
    integrator's accuracy, which improves at least 4th-order with the step (RK4)."""
    run = jax.jit(lambda q: _penalty.run(q, record=True))
    errs = []
    for substeps in (10, 20):
        r = run(_short(Params(), substeps=substeps))
        tr = r.trajectory
        # traj.energy = kinetic - gravity work; add the springs' energy change and the dissipation
        balance = np.asarray(tr.energy) + np.asarray(r.elastic_energy - r.elastic_energy[0]) + np.asarray(r.dissipated)
        b = _penalty._body(Params())
        work = float(b.M * (np.asarray(tr.cog[-1] - tr.cog[0]) @ np.asarray(b.g_vec)))  # gravity work, ~0.3 J
        assert work > 0.1
        errs.append(np.max(np.abs(balance)) / work)
        assert np.all(np.diff(np.asarray(r.dissipated)) >= -1e-12)  # dissipation never returns energy
        assert 1e-3 * work < float(r.dissipated[-1]) < 0.1 * work  # creep dissipates ~1 % of the work
    assert errs[1] < 1e-6
    assert errs[0] / errs[1] > 16


@pytest.mark.slow
def test_batch_equals_single_rows():
    p = _short(Params(), duration=1.0, frames=101)
    slopes = np.radians([1.8, 3.6])
    b, axes = batch(p, {"platform.slope": slopes})
    mb = _models.evaluate(b, axes, "penalty")
    for i, s in enumerate(slopes):
        m1 = _penalty.metrics(replace(p, {"platform.slope": float(s)}))
        for k in ("R_max", "a0", "mu_required_max"):
            assert float(np.asarray(getattr(mb, k))[i]) == pytest.approx(float(getattr(m1, k)), rel=1e-12), k


@pytest.mark.slow
def test_gradients_match_central_differences():
    """jacfwd through the whole run vs central differences (R_max, t_pi/2, lateral creep)."""
    p = _short(Params(), duration=2.8, frames=141, substeps=10)  # 4.5 deg: t_pi/2 ~ 2.6 s
    names = ("platform.slope", "penalty.stiction_velocity", "penalty.stiffness")
    x0 = np.array([math.radians(4.5), 0.1, 1e5])

    def f(x):
        r = _penalty.run(replace(p, dict(zip(names, x))))
        return jnp.stack([r.metrics.R_max, r.metrics.t_quarter, r.creep.lateral_small])

    f_jit = jax.jit(f)
    jac = np.asarray(jax.jit(jax.jacfwd(f))(jnp.asarray(x0)))
    for j in range(len(names)):
        h = 1e-4 * x0[j]
        e = np.zeros(3)
        e[j] = h
        fd = (np.asarray(f_jit(jnp.asarray(x0 + e))) - np.asarray(f_jit(jnp.asarray(x0 - e)))) / (2 * h)
        np.testing.assert_allclose(jac[:, j], fd, rtol=2e-3, atol=1e-9 / x0[j], err_msg=names[j])


def test_unstable_step_is_flagged_failed():
    """A step far beyond RK4's stability limit (very stiff contact, light object) is reported, not returned."""
    p = _short(Params(), duration=0.3, frames=31, substeps=1)
    m = _penalty.metrics(replace(p, {"penalty.stiffness": 1e9, "object.density": 438.7}))
    assert int(m.flags) & 256 and int(m.status) == 3
    # a lighter blow-up that throws the object off the plane instead (wood, 1e7 N/mm^2.2 at 0.5 ms)
    q = replace(Params(), {"object.density": 438.7, "penalty.stiffness": 1e7, "simulation.duration": 1.0})
    q = replace(q, {"simulation.n_frames": 101})
    m = _penalty.metrics(q)
    assert int(m.flags) & 256 and int(m.status) == 3


@pytest.mark.slow
def test_run_json_has_the_other_models_keys_and_creep():
    from pdm.runner import run_one as run_result

    p = Params()
    out = run_result(p, "penalty").to_json()
    ref = run_result(p, "rolling").to_json()
    assert set(ref) <= set(out)
    for k in ("creep_small", "creep_big", "peak_slip_small", "peak_slip_big"):
        assert out[k] is not None and out[k] > 0
    assert out["status"] == "ok"
    assert out["R_max"] > ref["R_max"]  # creep carries the object outward
