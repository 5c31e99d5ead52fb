"""The sensitivity stage of a sweep (``pdm-sim sensitivity``, or a spec's ``sensitivity:`` block): after the
sweep, the base-point derivatives, the global indices (SALib) and a few chosen paths, written by the results
store (:mod:`pdm.analysis.sensitivity` computes them)."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import NamedTuple

from ..analysis import sensitivity as _sens
from ..core.metrics import DIFFERENTIABLE_OUTPUTS
from ..io import specs as _specs
from ..io.store import ResultsStore
from ..sweep.spec import SweepSpec, check_sensitivity_design
from .chunks import local_sensitivity_for
from .progress import Progress
from .sweep import run_sweep

__all__ = ["SensitivityRun", "run_sensitivity", "run_sensitivity_stage", "sensitivity_run"]


def run_sensitivity_stage(store: ResultsStore, spec: SweepSpec, df, progress: bool | None = None):
    """The sensitivity products of a finished sweep (see :mod:`pdm.analysis.sensitivity`), written by the store:
    ``base_sensitivity.csv`` (every output's derivative, elasticity and range-normalised effect w.r.t. every
    continuous parameter at the base point), ``sobol.csv``/``morris.csv`` when asked for, ``paths.parquet`` (the
    path of a few chosen combinations). Skipped when the manifest says they are complete."""
    info = store.manifest.get("sensitivity_results") or {}
    if info.get("complete"):
        return info
    sens = dict(spec.sensitivity or {"local": True})
    t0 = time.perf_counter()
    outputs = tuple(sens.get("outputs") or [o for o in spec.outputs if o in DIFFERENTIABLE_OUTPUTS])
    local = local_sensitivity_for(spec)
    info = {"local": local is not None, "global": None, "outputs": list(outputs)}
    if local is not None:
        info["with_respect_to"] = list(local.wrt)
    bar = Progress(1, "base-point sensitivity", enabled=progress, unit="point")
    store.write_csv("base_sensitivity.csv", _sens.base_point_sensitivity(spec))
    bar.update(1)
    bar.close()
    method = sens.get("global")
    if method:
        n_runs = _sens.global_design_size(spec, method)
        bar = Progress(n_runs, f"global sensitivity ({method})", enabled=progress, unit="run")
        method, rows = _sens.global_indices(spec, method=method, outputs=outputs, progress=bar.update)
        bar.close()
        store.write_csv(f"{method}.csv", rows)
        info["global"] = method
    samples = _sens.choose_paths(df)
    if samples:
        store.write_parquet("paths.parquet", _sens.path_table(spec, df, samples))
    info["seconds"] = round(time.perf_counter() - t0, 3)
    info["complete"] = True
    store.manifest["sensitivity_results"] = info
    store.write_manifest(fsync=True)
    return info


class SensitivityRun(NamedTuple):
    """What :func:`sensitivity_run` did: the results folder, and whether it was complete before (nothing was
    recomputed: the sweep and its sensitivity stage were both finished)."""

    out: Path
    already_complete: bool


def sensitivity_run(
    spec_path,
    out=None,
    overrides=None,
    resume: bool = False,
    scheduler=None,
    progress: bool | None = None,
    overwrite: bool = False,
) -> SensitivityRun:
    """Run (or resume, or find complete) the sweep of ``spec_path`` with its derivative columns, then its
    sensitivity stage."""
    spec = spec_path if isinstance(spec_path, SweepSpec) else _specs.load_spec(spec_path, overrides)
    if not spec.sensitivity:
        spec = dataclasses.replace(spec, sensitivity={"local": True})
        check_sensitivity_design(spec.sensitivity, spec.parameters, spec.outputs)
    out = Path(out) if out else Path("results") / spec.name
    df = run_sweep(spec, out=out, resume=resume, scheduler=scheduler, progress=progress, overwrite=overwrite)
    with ResultsStore.reopen(out) as store:
        stage_done = bool((store.manifest.get("sensitivity_results") or {}).get("complete"))
        run_sensitivity_stage(store, spec, df, progress)
    return SensitivityRun(out, df.attrs.get("pdm_state") == "complete" and stage_done)


def run_sensitivity(
    spec_path,
    out=None,
    overrides=None,
    resume: bool = False,
    scheduler=None,
    progress: bool | None = None,
    overwrite: bool = False,
) -> Path:
    """Run (or resume, or find complete) the sweep of ``spec_path`` with its derivative columns, then its
    sensitivity stage; returns the results folder (:func:`sensitivity_run` also says whether it was complete)."""
    return sensitivity_run(spec_path, out, overrides, resume, scheduler, progress, overwrite).out
