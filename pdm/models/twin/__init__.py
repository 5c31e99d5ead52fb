"""The contact twin: the object as a free rigid body in MuJoCo with soft contacts and Coulomb friction.

``mjcf`` -- the MJCF layout and the parameter-dependent model fields (pure); ``analysis`` -- a run's record ->
trajectory, slip and metrics (pure JAX); ``mjx`` -- the MJX backend (vmapped, forward-mode differentiable);
``native`` -- native MuJoCo (``mujoco.batch``, fast on CPU). Batches run through :mod:`pdm.models.batch`.
"""

from .analysis import TwinRecord as TwinRecord
from .analysis import TwinSlip as TwinSlip
from .analysis import analyse as analyse
from .mjcf import build_mjcf as build_mjcf
from .mjcf import model_fields as model_fields
