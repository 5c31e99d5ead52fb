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

from .core.lazy import lazy_exports
from .core.version import __version__ as __version__

#: Exported name -> defining module, imported on first use (pdm.core.lazy: `import pdm` stays light).
_EXPORTS = {
    "Comparison": ".analysis.compare",
    "global_indices": ".analysis.sensitivity",
    "local_sensitivity": ".analysis.sensitivity",
    "morris_indices": ".analysis.sensitivity",
    "sobol_indices": ".analysis.sensitivity",
    "resolved_inputs": ".core.config",
    "SummaryTable": ".core.data",
    "TrackedRun": ".core.data",
    "ConfigError": ".core.errors",
    "UsageError": ".core.errors",
    "paper_geometry": ".core.geometry",
    "path_radius": ".core.geometry",
    "tilted_geometry": ".core.geometry",
    "Flag": ".core.flags",
    "Status": ".core.flags",
    "setup_jax": ".core.jaxsetup",
    "METRIC_NAMES": ".core.metrics",
    "STATUS": ".core.metrics",
    "Metrics": ".core.metrics",
    "describe_flags": ".core.metrics",
    "ContactParams": ".core.params",
    "ObjectParams": ".core.params",
    "Params": ".core.params",
    "PlatformParams": ".core.params",
    "SimulationParams": ".core.params",
    "TwinParams": ".core.params",
    "batch": ".core.params",
    "bounds_of": ".core.params",
    "get": ".core.params",
    "leaf_paths": ".core.params",
    "replace": ".core.params",
    "violations": ".core.params",
    "Capability": ".core.registry",
    "ModelInfo": ".core.registry",
    "register_model": ".core.registry:register",
    "Trajectory": ".core.trajectory",
    "parse_quantity": ".core.units",
    "Design": ".inverse.design",
    "build_design": ".inverse.design",
    "design": ".inverse.design",
    "FitProblem": ".inverse.fit",
    "FitResult": ".inverse.fit",
    "fit": ".inverse.fit",
    "load_config": ".io.config",
    "parse_overrides": ".io.config",
    "read_summary": ".io.measurements",
    "read_trajectory": ".io.measurements",
    "build_fit_problem": ".io.specs",
    "load_design_spec": ".io.specs",
    "load_fit_spec": ".io.specs",
    "load_spec": ".io.specs",
    "load_results": ".io.store",
    "compare": ".io.tables",
    "MODELS": ".models.batch",
    "evaluate": ".models.batch",
    "jacobian": ".models.batch",
    "metrics": ".models.batch",
    "simulate": ".models.batch",
    "state_at": ".models.batch",
    "twin_simulate_batch": ".models.batch",
    "get_model": ".models.registry:model",
    "paper_quantities": ".models.paper:quantities",
    "contact_forces": ".models.rolling",
    "write_report": ".report.html",
    "render_snapshots": ".report.snapshots",
    "fit_spec": ".runner",
    "run_sensitivity": ".runner",
    "run_sweep": ".runner",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
