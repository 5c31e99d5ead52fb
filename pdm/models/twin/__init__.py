"""The contact twin: the object as a free rigid body in MuJoCo with soft contacts and Coulomb friction.

``mjcf`` -- the MJCF layout and the parameter-dependent model fields (pure); ``analysis`` -- a run's record ->
trajectory, slip and metrics (pure JAX); ``mjx`` -- the MJX backend (vmapped, forward-mode differentiable);
``native`` -- native MuJoCo (``mujoco.batch``, fast on CPU). Batches run through :mod:`pdm.models.batch`.
"""

from ...core.lazy import lazy_exports

#: Exported name -> defining module, imported on first use (pdm.core.lazy: `import pdm` stays light).
_EXPORTS = {
    "TwinRecord": ".analysis",
    "TwinSlip": ".analysis",
    "analyse": ".analysis",
    "build_mjcf": ".mjcf",
    "model_fields": ".mjcf",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
