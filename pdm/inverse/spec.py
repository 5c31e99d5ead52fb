"""Fit specs as mappings -> :class:`~pdm.inverse.fit.FitProblem` (pure; :mod:`pdm.io.specs` reads the files)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core import registry as _registry
from ..core.config import config_paths, parse_value, unknown_path_error
from ..core.data import MEASURABLE, SummaryTable, TrackedRun, implausible
from ..core.errors import ConfigError
from ..core.geometry import path_radius
from ..core.names import did_you_mean
from ..core.params import Params, field_info, get, replace
from ..core.units import format_quantity, parse_quantity
from .fit import Dataset, FitProblem, frames_for
from .free import FreeParam, make_free
from .optimize import Optimizer
from .stats import parse_settings as parse_interval_settings

__all__ = ["DATA_KEYS", "SPEC_KEYS", "as_mapping", "build_problem", "check_data_entry", "param_quantity"]

# ---------------------------------------------------------------------------------------------- spec parsing
SPEC_KEYS = ("base", "model", "set", "data", "free", "optimizer", "covariance", "compare", "intervals", "derivatives")


DATA_KEYS = ("file", "kind", "label", "set", "noise", "use_heading", "time_offset", "window", "metrics")


def _quantity(raw, dim, field):
    if dim == "dimensionless" and isinstance(raw, str) and raw.strip().endswith("%"):
        return parse_quantity(raw, "dimensionless", field)
    return parse_quantity(raw, dim, field)


def param_quantity(path: str, raw, field: str) -> float:
    try:
        v = parse_value(path, raw)
    except ConfigError as e:
        raise ConfigError(field, raw, e.rule) from None
    if isinstance(v, str) or field_info(path)["static"]:
        raise ConfigError(field, raw, f"{path} is a static setting and cannot be fitted")
    return float(v)


def _parse_free(path: str, spec, base: Params, field: str) -> FreeParam:
    if path == "object.material":  # a choice from a table, not a number an optimiser can move
        raise ConfigError(
            field,
            spec,
            "is a choice of material, not a continuous parameter: fit object.density (or the friction) "
            "instead, or run one fit per material with --set object.material=NAME",
        )
    if path not in config_paths():
        raise unknown_path_error(path, spec)
    if field_info(path)["static"]:
        raise ConfigError(field, spec, f"{path} is a static setting and cannot be fitted")
    lower = upper = None
    if isinstance(spec, Mapping):
        unknown = set(spec) - {"initial", "bounds", "lower", "upper"}
        if unknown:
            k = sorted(unknown)[0]
            raise ConfigError(f"{field}.{k}", spec[k], "is not a free-parameter key (initial, bounds, lower, upper)")
        init_raw = spec.get("initial")
        b = spec.get("bounds")
        if b is not None:
            if not isinstance(b, Sequence) or isinstance(b, str) or len(b) != 2:
                raise ConfigError(f"{field}.bounds", b, "must be [lower, upper]")
            lower, upper = b
        lower = spec.get("lower", lower)
        upper = spec.get("upper", upper)
    else:
        init_raw = spec
    initial = float(get(base, path)) if init_raw is None else param_quantity(path, init_raw, f"{field}.initial")
    lo = None if lower is None else param_quantity(path, lower, f"{field}.bounds")
    hi = None if upper is None else param_quantity(path, upper, f"{field}.bounds")
    try:
        return make_free(path, initial, lo, hi)
    except ConfigError as e:  # say it with the values as the user wrote them, not their SI form
        if not e.field.endswith(".initial"):
            raise ConfigError(e.field, [lower, upper], e.rule) from None
        stated = [lower, upper] if (lower, upper) != (None, None) else None
        where = f"the bounds {stated}" if stated else "the default bounds of the parameter (physical limits)"
        if init_raw is None:
            raise ConfigError(
                e.field,
                f"{initial:g} (the base value)",
                f"is not strictly inside {where}: give an initial value, e.g. {path}=VALUE",
            ) from None
        raise ConfigError(e.field, init_raw, f"must lie strictly inside {where}") from None


def as_bool(v, field: str, default: bool) -> bool:
    """A YAML boolean (``true``/``false``; absent or null: ``default``). A quoted ``'false'``, a 0 or a word is
    refused (one line), never taken as true because it is not empty."""
    if v is None:
        return default
    if not isinstance(v, bool):
        hint = (
            f" (write {str(v).strip().lower()} without quotes)" if str(v).strip().lower() in ("true", "false") else ""
        )
        raise ConfigError(field, v, f"must be true or false{hint}")
    return v


def as_mapping(v, field) -> dict:
    if v is None:
        return {}
    if not isinstance(v, Mapping):
        raise ConfigError(field, v, "must be a mapping")
    return dict(v)


def check_data_entry(entry, field: str) -> dict:
    """One ``data:`` entry (a file name or a mapping) checked and normalised to a mapping with ``file``."""
    if isinstance(entry, str | Path):
        entry = {"file": str(entry)}
    if not isinstance(entry, Mapping):
        raise ConfigError(field, entry, "must be a file name or a mapping with 'file'")
    for k in entry:
        if k not in DATA_KEYS:
            raise ConfigError(f"{field}.{k}", entry[k], f"is not a data key{did_you_mean(k, DATA_KEYS)}")
    if "file" not in entry:
        raise ConfigError(field, dict(entry), "needs a 'file'")
    kind = entry.get("kind")
    if kind not in (None, "trajectory", "summary"):
        raise ConfigError(f"{field}.kind", kind, "must be trajectory or summary")
    return dict(entry)


def _parse_dataset(entry: Mapping, data, path: Path, base: Params, free: list[FreeParam], field: str) -> Dataset:
    """A :class:`Dataset` from a checked entry (:func:`check_data_entry`) and its file's content ``data`` (a
    :class:`TrackedRun` or :class:`SummaryTable`, read from ``path`` by :mod:`pdm.io.specs`); a tracked run's time
    offset, when free, is appended to ``free``."""
    label = str(entry.get("label") or path.stem)
    overrides = {}
    for k, v in as_mapping(entry.get("set"), f"{field}.set").items():
        overrides[k] = parse_value(k, v)
        if any(f.name == k for f in free):
            raise ConfigError(f"{field}.set.{k}", v, "is also a free parameter")
    noise = as_mapping(entry.get("noise"), f"{field}.noise")
    if isinstance(data, TrackedRun):
        return _tracked_dataset(entry, data, label, overrides, noise, free, field)
    _check_summary_rows(data, replace(base, overrides), path)
    return _summary_dataset(entry, data, path, label, overrides, noise, free, field)


def _check_summary_rows(tab: SummaryTable, base: Params, path: Path) -> None:
    """Every row of a summary table is a valid parameter set (its settings through :data:`pdm.core.params.RULES`)
    and its measured values could be a run of it (:func:`pdm.core.data.implausible`): a one-line ConfigError
    naming the row otherwise, before any fitting."""
    for i, row in enumerate(tab.labels):
        where = f"{path.name} row {row}"
        values = {k: float(v[i]) for k, v in tab.settings.items() if np.isfinite(v[i])}
        try:
            p = replace(base, values)
        except ConfigError as e:  # the value as the table means it (degrees, mm), not its SI form
            shown = e.value
            if isinstance(e.value, float) and e.field in config_paths():
                shown = format_quantity(e.value, field_info(e.field)["dim"])
            raise ConfigError(where, shown, f"{e.field} {e.rule}") from None
        R, slope = float(path_radius(p.object)), float(p.platform.slope)
        for m, v in tab.measured.items():
            if not np.isnan(v[i]):  # blank = not measured
                why = implausible(m, float(v[i]), R, slope)
                if why is not None:
                    raise ConfigError(where, m, why)


def _tracked_dataset(entry: Mapping, data: TrackedRun, label, overrides, noise, free, field: str) -> Dataset:
    """A tracked run's dataset: noise levels [m, rad], the time window, the time offset (free or fixed)."""
    for k in noise:
        if k not in ("xy", "heading"):
            raise ConfigError(f"{field}.noise.{k}", noise[k], "tracked-run noise keys are xy and heading")
    sxy = _quantity(noise.get("xy", "1 mm"), "length", f"{field}.noise.xy")
    sh = _quantity(noise.get("heading", "1 deg"), "angle", f"{field}.noise.heading")
    if not (sxy > 0 and sh > 0):
        raise ConfigError(f"{field}.noise", noise, "noise levels must be positive")
    win = entry.get("window")
    if win is not None:
        if not isinstance(win, Sequence) or isinstance(win, str) or len(win) != 2:
            raise ConfigError(f"{field}.window", win, "must be [start, end] times, e.g. ['0 s', '3 s']")
        a, b = (None if w is None else _quantity(w, "time", f"{field}.window") for w in win)
        data = data.window(a, b)
        if data.n < 5:
            raise ConfigError(f"{field}.window", win, f"leaves {data.n} frames (need at least 5)")
    offset_name, offset_value = _time_offset(entry.get("time_offset", True), label, free, field)
    return Dataset(
        kind="trajectory",
        label=label,
        data=data,
        overrides=overrides,
        sigma_xy=sxy,
        sigma_heading=sh,
        use_heading=as_bool(entry.get("use_heading"), f"{field}.use_heading", True),
        offset=offset_name,
        offset_value=offset_value,
    )


def _time_offset(to, label: str, free: list[FreeParam], field: str) -> tuple[str | None, float]:
    """(name of the free offset parameter or None, fixed offset [s]) from a ``time_offset`` entry (true / false /
    an initial value / {initial, bounds, fixed}); a free offset is appended to ``free``."""
    offset_name, offset_value = None, 0.0
    if to is not False:
        to = {} if to is True or to is None else to
        if not isinstance(to, Mapping):
            to = {"initial": to}
        if to.get("fixed"):
            offset_value = _quantity(to.get("initial", "0 s"), "time", f"{field}.time_offset.initial")
        else:
            init = _quantity(to.get("initial", "0 s"), "time", f"{field}.time_offset.initial")
            b = to.get("bounds", ["-0.2 s", "0.2 s"])
            lo, hi = (_quantity(v, "time", f"{field}.time_offset.bounds") for v in b)
            offset_name = f"time_offset[{label}]"
            free.append(make_free(offset_name, init, lo, hi, "time"))
    return offset_name, offset_value


def _summary_dataset(entry: Mapping, tab: SummaryTable, path: Path, label, overrides, noise, free, field) -> Dataset:
    """A summary table's dataset: the fitted metrics and their noise levels [SI] per run."""
    metrics = entry.get("metrics")
    if metrics is None:
        metrics = [m for m in MEASURABLE if m in tab.measured]
    if isinstance(metrics, str):
        metrics = [metrics]
    for m in metrics:
        if m not in tab.measured:
            raise ConfigError(f"{field}.metrics", m, f"is not a measured column of {path.name}")
    for k in tab.settings:
        if any(f.name == k for f in free):
            raise ConfigError(f"{path.name} column {k}", "", "is also a free parameter")
    sigma = {}
    for m in metrics:
        meas = tab.measured[m]
        s = tab.sigma[m].copy()
        raw = noise.get(m, "1%")
        if isinstance(raw, str) and raw.strip().endswith("%"):
            default = abs(meas) * _quantity(raw, "dimensionless", f"{field}.noise.{m}")
        else:
            dim = MEASURABLE[m][0]
            val = _quantity(raw, dim if dim != "acceleration" else "dimensionless", f"{field}.noise.{m}")
            default = np.full_like(meas, val)
        s = np.where(np.isfinite(s), s, default)
        if np.any(np.isfinite(meas) & ~(s > 0)):
            raise ConfigError(f"{field}.noise.{m}", raw, "noise levels must be positive")
        sigma[m] = s
    for k in noise:
        if k not in metrics:
            raise ConfigError(f"{field}.noise.{k}", noise[k], f"is not a fitted metric ({', '.join(metrics)})")
    # Overrides of a summary apply to all rows (columns win where a row gives a value).
    return Dataset(kind="summary", label=label, data=tab, overrides=overrides, sigma=sigma, metrics=tuple(metrics))


def _duration_for(problem_free: list[FreeParam], d: Dataset, base: Params) -> float:
    t_max = float(d.data.t[-1])
    lo = 0.0
    if d.offset is not None:
        f = next(f for f in problem_free if f.name == d.offset)
        lo = f.lower if f.lower is not None else f.initial - 1.0
    else:
        lo = d.offset_value
    return max(t_max - lo + 0.05, 0.2)


def build_problem(
    base: Params,
    data: Sequence[tuple[Mapping, Any, Path]],
    free: Mapping[str, Any],
    model: str = "rolling",
    optimizer: Mapping | Optimizer | None = None,
    covariance: str = "estimated",
    compare: Sequence[str] = (),
    intervals: Mapping | None = None,
    derivatives: str = "auto",
) -> FitProblem:
    """A :class:`FitProblem` from spec-like pieces (see ``docs/fit_design.md``): ``data`` a list of (entry, file
    content, file path) with entries as checked by :func:`check_data_entry` (file, kind, label, set, noise,
    use_heading, time_offset, window, metrics); ``free`` {path: initial | {initial, bounds}}. Reading the files
    is :func:`pdm.io.specs.build_fit_problem`'s job."""
    models = _registry.names()  # at call time: a model registered after import is a choice too
    if model not in models:
        raise ConfigError("model", model, "must be one of " + ", ".join(models))
    compare = (compare,) if isinstance(compare, str) else tuple(compare or ())
    for c in compare:
        if c not in models:
            raise ConfigError("compare", c, "must list models among " + ", ".join(models))
    if covariance not in ("estimated", "known"):
        raise ConfigError("covariance", covariance, "must be estimated or known")
    if derivatives not in ("auto", "forward", "central"):
        raise ConfigError("derivatives", derivatives, "must be auto, forward or central")
    try:
        parse_interval_settings(intervals)
    except ValueError as e:
        raise ConfigError("intervals", dict(intervals or {}), str(e)) from None
    if not free:
        raise ConfigError("free", free, "name at least one free parameter")
    if not data:
        raise ConfigError("data", data, "give at least one data file")
    frees = [_parse_free(k, v, base, f"free.{k}") for k, v in free.items()]
    datasets = [_parse_dataset(e, d, p, base, frees, f"data[{i}]") for i, (e, d, p) in enumerate(data)]
    labels = [d.label for d in datasets]
    if len(set(labels)) != len(labels):
        raise ConfigError("data", labels, "labels must be unique (set 'label' for each data file)")
    # Tracked runs: simulate long enough to cover every frame at the earliest release, on a 10 ms frame grid.
    fixed = []
    for d in datasets:
        if d.kind == "trajectory":
            dur = _duration_for(frees, d, base)
            ov = dict(d.overrides)
            ov.setdefault("simulation.duration", dur)
            ov.setdefault("simulation.n_frames", frames_for(ov["simulation.duration"]))
            d = dataclasses.replace(d, overrides=ov)
        fixed.append(d)
    opt = optimizer if isinstance(optimizer, Optimizer) else Optimizer.from_mapping(optimizer)
    if _registry.get(model).has(_registry.Capability.BACKENDS):  # fits differentiate on MJX
        base = replace(base, {"twin.backend": "mjx"})
    return FitProblem(
        base=base,
        model=model,
        free=frees,
        datasets=fixed,
        optimizer=opt,
        covariance=covariance,
        compare=compare,
        intervals=dict(intervals or {}),
        derivatives=derivatives,
    )
