"""pdm -- passive dynamic manipulation, simulated.

A differentiable batch simulator of the two-wheel object of Bajelan & Akbarimajd ("A New Mechanism for Passive
Dynamic Object Manipulation along a Curved Path"): the paper's model, an exact rigid-rolling model and a MuJoCo
contact twin over one parameter set and one set of metric definitions.

Quick start::

    import jax; jax.config.update("jax_enable_x64", True)
    import numpy as np, pdm
    p = pdm.load_config("configs/paper_basic.yaml")
    m = pdm.metrics(p, model="rolling")                       # one parameter set
    b, axes = pdm.batch(p, {"platform.slope": np.radians(np.linspace(0.5, 5, 10_000))})
    ms = pdm.evaluate(b, axes, model="rolling")               # 10,000 at once (vmap + jit)
"""

from ._config import load_config as load_config
from ._config import parse_overrides as parse_overrides
from ._config import resolved_inputs as resolved_inputs
from ._design import Design as Design
from ._design import build_design as build_design
from ._design import design as design
from ._design import load_design_spec as load_design_spec
from ._fit import FitProblem as FitProblem
from ._fit import FitResult as FitResult
from ._fit import build_problem as build_fit_problem
from ._fit import fit as fit
from ._fit import fit_spec as fit_spec
from ._fit import load_fit_spec as load_fit_spec
from ._geometry import paper_geometry as paper_geometry
from ._geometry import path_radius as path_radius
from ._geometry import tilted_geometry as tilted_geometry
from ._measurements import SummaryTable as SummaryTable
from ._measurements import TrackedRun as TrackedRun
from ._measurements import read_summary as read_summary
from ._measurements import read_trajectory as read_trajectory
from ._metrics import METRIC_NAMES as METRIC_NAMES
from ._metrics import STATUS as STATUS
from ._metrics import Metrics as Metrics
from ._metrics import describe_flags as describe_flags
from ._models import MODELS as MODELS
from ._models import evaluate as evaluate
from ._models import metrics as metrics
from ._models import simulate as simulate
from ._models import state_at as state_at
from ._models import violations as violations
from ._paper import quantities as paper_quantities
from ._params import ContactParams as ContactParams
from ._params import ObjectParams as ObjectParams
from ._params import Params as Params
from ._params import PlatformParams as PlatformParams
from ._params import SimulationParams as SimulationParams
from ._params import TwinParams as TwinParams
from ._params import batch as batch
from ._params import get as get
from ._params import leaf_paths as leaf_paths
from ._params import replace as replace
from ._rolling import contact_forces as contact_forces
from ._sensitivity import global_indices as global_indices
from ._sensitivity import local_sensitivity as local_sensitivity
from ._sensitivity import morris_indices as morris_indices
from ._sensitivity import sobol_indices as sobol_indices
from ._twin import jacobian as twin_jacobian
from ._twin import render_snapshots as render_snapshots
from ._twin import simulate_batch as twin_simulate_batch
from ._units import ConfigError as ConfigError
from ._units import parse_quantity as parse_quantity

__version__ = "0.1.0"
