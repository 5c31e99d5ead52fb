"""The model registry and protocol: a fifth model added the way docs/architecture.md says (one module defining
``MODEL``, one ``register`` call), evaluated and differentiated through the public API, then removed -- so the
walkthrough cannot go stale. The toy: a no-slip point mass on the circle of eq. (7), theta'' = (g sin beta / R)
cos(theta), checked against an independent quadrature of its period integral."""

from __future__ import annotations

import math
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

import pdm
from pdm.core import metrics as _metrics
from pdm.core import motion as _motion
from pdm.core import registry
from pdm.core.errors import ConfigError
from pdm.core.flags import Status
from pdm.core.geometry import G0, path_radius
from pdm.core.registry import Capability, ModelInfo
from pdm.core.trajectory import Trajectory, to_world
from pdm.models import batch as _batch
from pdm.models.protocol import AnalyticModel, RowModel
from pdm.models.registry import model as resolve


# ----------------------------------------------------------------- the fifth model (what a new module would hold)
def _k(p):
    return G0 * jnp.sin(p.platform.slope) / path_radius(p.object)  # theta'' = k cos(theta), 1/s^2


def _metrics_of(p):
    k = _k(p)
    R = path_radius(p.object)
    t_q = _motion.swing(lambda th: 2 * k * jnp.sin(th), jnp.pi).time_at_heading(0.5 * jnp.pi)
    return _metrics.make(R=R, R_max=R, t_quarter=t_q, a0=k * R, mu_required_max=0.0 * R, mu_static=p.contact.mu_static)


def _trajectory_of(p):
    k, R = _k(p), path_radius(p.object)
    sim = p.simulation
    t, th, thd = _motion.integrate(lambda th, _rate: k * jnp.cos(th), sim.duration, sim.n_frames, sim.substeps)
    centre = jnp.stack([-R + R * jnp.cos(th), R * jnp.sin(th), jnp.broadcast_to(p.object.r_small, th.shape)], -1)
    nan = jnp.full_like(th, jnp.nan)
    return Trajectory(t, th, thd, centre, centre, centre, centre, centre, to_world(centre, p.platform.slope),
                      nan, nan, nan, nan, nan)  # fmt: skip


INFO = ModelInfo("pointmass", "point mass", __name__, Capability.ROW_KERNEL | Capability.FORWARD | Capability.ON_CIRCLE)
MODEL = AnalyticModel(INFO, _metrics_of, _trajectory_of, pivot_radius=lambda p: path_radius(p.object))


@pytest.fixture
def pointmass():
    registry.register(INFO)
    try:
        yield INFO.name
    finally:
        registry.unregister(INFO.name)


# ------------------------------------------------------------------------------------------------------ tests
def test_builtin_models_resolve_to_their_protocol():
    assert registry.names()[:4] == ("paper", "rolling", "twin", "penalty")
    assert registry.analytic_names() == ("paper", "rolling", "penalty")
    for name in registry.analytic_names():
        m = resolve(name)
        assert isinstance(m, RowModel) and m.info.name == name
    assert resolve("twin").info.has(Capability.BATCHED | Capability.CENTRAL | Capability.BACKENDS)
    assert not resolve("twin").info.has(Capability.ROW_KERNEL)
    assert _batch.MODELS == registry.names()
    assert set(_batch.ANALYTIC_MODELS) == {"paper", "rolling", "penalty"}


def test_unknown_model_is_a_config_error_naming_the_choices():
    with pytest.raises(ConfigError, match="must be one of paper, rolling, twin, penalty"):
        registry.get("rollin")


def test_settings_sections_belong_to_their_model():
    assert registry.uses("twin.timestep", "twin") and not registry.uses("twin.timestep", "rolling")
    assert registry.uses("penalty.stiffness", "penalty") and not registry.uses("penalty.stiffness", "twin")
    assert all(registry.uses("platform.slope", m) for m in registry.names())


def test_a_model_says_which_sections_it_reads():
    """uses() asks the model's declared sections, not the section's name: a model that reads only the object
    and the platform is not handed the contact settings, and one registered later answers at call time."""
    lean = ModelInfo("lean", "lean", __name__, Capability.ROW_KERNEL, reads=("object", "platform"))
    registry.register(lean)
    try:
        assert registry.uses("platform.slope", "lean") and not registry.uses("contact.mu_static", "lean")
        assert not registry.uses("simulation.duration", "lean") and not registry.uses("twin.timestep", "lean")
        from pdm.analysis.sensitivity import model_uses

        assert model_uses("object.r_small", "lean") and not model_uses("contact.rolling_resistance", "lean")
    finally:
        registry.unregister("lean")
    assert registry.get("twin").sections == (*registry.SHARED_SECTIONS, "release", "twin")
    assert registry.get("paper").sections == registry.SHARED_SECTIONS  # the paper's release is fixed (Fig. 5)


def test_a_model_registered_after_import_is_a_choice_everywhere(pointmass, tmp_path):
    """The spec readers and the command line take the registry's names at call time (no copies bound at
    import): a sweep spec naming the toy is accepted, a misspelt name lists it among the choices."""
    from pdm.io.specs import load_spec

    spec = load_spec(
        {"name": "pm", "model": pointmass, "method": "grid", "parameters": {"platform.slope": {"values": ["2 deg"]}}},
        base_dir=tmp_path,
    )
    assert spec.model == pointmass
    with pytest.raises(ConfigError, match="pointmass"):
        load_spec({"name": "pm", "model": "pointmas", "method": "grid", "parameters": {}}, base_dir=tmp_path)


def test_a_fifth_model_runs_through_the_engine(pointmass):
    assert pointmass in _batch.MODELS and pointmass in _batch.ANALYTIC_MODELS
    base = pdm.Params()
    slopes = np.radians([1.0, 2.5, 4.0])
    b, ax = pdm.batch(base, {"platform.slope": slopes})
    m = pdm.evaluate(b, ax, model=pointmass)
    # independent oracle: t_quarter = int_0^{pi/2} dtheta / sqrt(2 k sin(theta)) by adaptive quadrature
    integral = quad(lambda th: 1.0 / math.sqrt(math.sin(th)), 0.0, 0.5 * math.pi)[0]
    R = float(path_radius(base.object))
    expected = [integral / math.sqrt(2 * 9.80665 * math.sin(s) / R) for s in slopes]
    np.testing.assert_allclose(m.t_quarter, expected, rtol=1e-9)
    assert (m.status == Status.OK).all()
    jac = pdm.jacobian(b, ax, model=pointmass, outputs=("t_quarter",), wrt=["platform.slope"])
    # d t / d beta = -t cos(beta) / (2 sin(beta)) for t ~ sin(beta)^(-1/2)
    np.testing.assert_allclose(jac["jacobian"][:, 0, 0], -np.asarray(expected) / (2 * np.tan(slopes)), rtol=1e-6)
    heading, xyz = pdm.state_at(base, [0.5, 1.0], model=pointmass)  # ON_CIRCLE: placed exactly on the circle
    assert 0 < float(heading[0]) < float(heading[1])
    np.testing.assert_allclose(np.hypot(np.asarray(xyz)[:, 0] + R, np.asarray(xyz)[:, 1]), R, rtol=1e-12)


def test_unregistered_model_is_gone(pointmass):
    registry.unregister(pointmass)
    with pytest.raises(ConfigError, match="model"):
        pdm.metrics(pdm.Params(), model=pointmass)
    registry.register(INFO)  # the fixture unregisters it again


def test_registry_metadata_imports_no_kernels():
    """io reads model names through core: the metadata must not pull in JAX or the models."""
    code = "import sys, pdm.core.registry as r; r.names(); print('jax' in sys.modules, 'pdm.models' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]
