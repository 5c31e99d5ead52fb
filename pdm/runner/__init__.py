"""Execution: a sweep in fixed-size chunks (in-process or on Dask), its sensitivity stage, one run, tolerance
studies and the robust stage of a design, and their progress on stderr.

``run_sweep(spec, out)``: the spec is expanded into its sample table (:mod:`pdm.sweep.expand`), cut into
fixed-size chunks, each evaluated by the batch engine (:func:`pdm.models.batch.evaluate`, plus derivative columns
when the spec asks for local sensitivity: :func:`pdm.models.batch.jacobian`) and handed to the results store
(:mod:`pdm.io.store`), which writes it atomically and streams the summary. A chunk that raises is evaluated row by
row, so only the rows that fail become 'failed' rows: nothing in a sweep is an exception.

The modules, bottom up: :mod:`~pdm.runner.progress` (``Progress``, ``Phases``), :mod:`~pdm.runner.chunks` (one
chunk as a picklable job, its evaluation, the derivative columns), :mod:`~pdm.runner.cluster` (Dask: scheduler,
workers), :mod:`~pdm.runner.sweep` (plan / run / finish of a sweep), :mod:`~pdm.runner.sensitivity` (the
sensitivity stage), :mod:`~pdm.runner.single` (``run_one``), :mod:`~pdm.runner.fitting` (``fit_spec``), :mod:`~pdm.runner.tolerance`
(tolerance studies, the robust stage). Every name below is importable as ``pdm.runner.NAME`` (loaded on first use,
:mod:`pdm.core.lazy`).

Library functions use the caller's JAX settings; the entry points make them (:func:`pdm.setup_jax`: the command
line, a Dask worker process, a library user once at the start).
"""

from ..core.lazy import lazy_exports

#: Exported name -> defining module, imported on first use (pdm.core.lazy).
_EXPORTS = {
    "Phases": ".progress",
    "Progress": ".progress",
    "ChunkJob": ".chunks",
    "LocalSensitivity": ".chunks",
    "local_sensitivity_for": ".chunks",
    "Connection": ".cluster",
    "Scheduler": ".cluster",
    "parse_scheduler": ".cluster",
    "SweepPlan": ".sweep",
    "estimate_work": ".work",
    "finish_sweep": ".sweep",
    "plan_sweep": ".sweep",
    "run_chunks": ".sweep",
    "run_sweep": ".sweep",
    "SensitivityRun": ".sensitivity",
    "run_sensitivity": ".sensitivity",
    "run_sensitivity_stage": ".sensitivity",
    "sensitivity_run": ".sensitivity",
    "fit_spec": ".fitting",
    "run_one": ".single",
    "RobustReport": ".tolerance",
    "ToleranceRun": ".tolerance",
    "check_yield": ".tolerance",
    "run_robust": ".tolerance",
    "run_tolerance": ".tolerance",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
