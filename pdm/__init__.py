"""pdm -- passive dynamic manipulation, simulated.

A differentiable batch simulator of the two-wheel object of Bajelan & Akbarimajd ("A New Mechanism for Passive
Dynamic Object Manipulation along a Curved Path"): the paper's model, an exact rigid-rolling model and a MuJoCo
contact twin over one parameter set and one set of metric definitions. This module only re-exports; the layers
are ``pdm.core`` -> ``pdm.models`` -> ``pdm.sweep`` / ``pdm.analysis`` / ``pdm.inverse`` -> ``pdm.io`` ->
``pdm.runner`` -> ``pdm.report`` -> ``pdm.cli`` (``docs/architecture.md``).

Quick start::

    import numpy as np, pdm
    pdm.setup_jax()                                           # float64 + compilation cache (once per process)
    p = pdm.load_config("configs/paper_basic.yaml")
    m = pdm.metrics(p, model="rolling")                       # one parameter set
    b, axes = pdm.batch(p, {"platform.slope": np.radians(np.linspace(0.5, 5, 10_000))})
    ms = pdm.evaluate(b, axes, model="rolling")               # 10,000 at once (vmap + jit)
"""

from .analysis.compare import Comparison as Comparison
from .analysis.sensitivity import global_indices as global_indices
from .analysis.sensitivity import local_sensitivity as local_sensitivity
from .analysis.sensitivity import morris_indices as morris_indices
from .analysis.sensitivity import sobol_indices as sobol_indices
from .core.config import resolved_inputs as resolved_inputs
from .core.data import SummaryTable as SummaryTable
from .core.data import TrackedRun as TrackedRun
from .core.errors import ConfigError as ConfigError
from .core.errors import UsageError as UsageError
from .core.geometry import paper_geometry as paper_geometry
from .core.geometry import path_radius as path_radius
from .core.geometry import tilted_geometry as tilted_geometry
from .core.jaxsetup import setup_jax as setup_jax
from .core.metrics import METRIC_NAMES as METRIC_NAMES
from .core.metrics import STATUS as STATUS
from .core.metrics import Metrics as Metrics
from .core.metrics import describe_flags as describe_flags
from .core.params import ContactParams as ContactParams
from .core.params import ObjectParams as ObjectParams
from .core.params import Params as Params
from .core.params import PlatformParams as PlatformParams
from .core.params import SimulationParams as SimulationParams
from .core.params import TwinParams as TwinParams
from .core.params import batch as batch
from .core.params import get as get
from .core.params import leaf_paths as leaf_paths
from .core.params import replace as replace
from .core.params import violations as violations
from .core.trajectory import Trajectory as Trajectory
from .core.units import parse_quantity as parse_quantity
from .core.version import __version__ as __version__
from .inverse.design import Design as Design
from .inverse.design import build_design as build_design
from .inverse.design import design as design
from .inverse.fit import FitProblem as FitProblem
from .inverse.fit import FitResult as FitResult
from .inverse.fit import fit as fit
from .io.config import load_config as load_config
from .io.config import parse_overrides as parse_overrides
from .io.measurements import read_summary as read_summary
from .io.measurements import read_trajectory as read_trajectory
from .io.specs import build_fit_problem as build_fit_problem
from .io.specs import load_design_spec as load_design_spec
from .io.specs import load_fit_spec as load_fit_spec
from .io.specs import load_spec as load_spec
from .io.store import load_results as load_results
from .io.tables import compare as compare
from .models.batch import MODELS as MODELS
from .models.batch import evaluate as evaluate
from .models.batch import jacobian as jacobian
from .models.batch import metrics as metrics
from .models.batch import simulate as simulate
from .models.batch import state_at as state_at
from .models.batch import twin_simulate_batch as twin_simulate_batch
from .models.paper import quantities as paper_quantities
from .models.rolling import contact_forces as contact_forces
from .report.html import write_report as write_report
from .report.snapshots import render_snapshots as render_snapshots
from .runner import fit_spec as fit_spec
from .runner import run_sensitivity as run_sensitivity
from .runner import run_sweep as run_sweep
