"""Measured data in, validated SI arrays out: tracked trajectories and summary tables (see ``docs/fit_design.md``).

Two CSV formats, both with an optional unit in each header (``t [s]``, ``x [mm]``, ``x (in)``; any pint unit of
the right dimension). ``#`` starts a comment line; blank lines are skipped.

* **Tracked trajectory** -- one row per camera frame: ``t`` (time, default unit s), ``x``, ``y`` (the small wheel's
  centre projected on the surface, default unit mm; origin at its start, x along the initial axle towards the big
  wheel, y down the slope), optional ``heading`` (the axle's heading, default unit deg) and optional ``weight``
  (a dimensionless per-frame weight, default 1). ``pdm-sim run --trajectory`` writes exactly this format.
  ``pdm-sim track`` adds ``sigma_xy`` (default unit mm) and ``sigma_heading`` (deg), each frame's standard
  deviation; without a ``weight`` column the frames are then weighted by (median sigma_xy / sigma_xy)^2.
* **Summary table** -- one row per run: its settings by dotted path (``platform.slope [deg]``,
  ``object.r_small [mm]``, or ``object.material``), the measured metrics (``t_quarter [s]``, ``R_max [mm]``,
  ``d_max``, ``d_rel``, ``R``, ``a0``; a blank cell means "not measured"), optional ``sigma_<metric>`` columns
  (the measurement's standard deviation, same units rules) and an optional ``run`` label.

Every problem raises :class:`~pdm.ConfigError` with one line naming the file (and line), the value and the rule:
missing or duplicate columns, unknown columns, unparsable or non-finite numbers, non-increasing time, too few
points, units of the wrong dimension.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from ..core.config import config_paths, parse_value
from ..core.data import MEASURABLE, SummaryTable, TrackedRun
from ..core.errors import ConfigError
from ..core.names import did_you_mean
from ..core.params import STATIC_RANGES, field_info
from ..core.units import parse_number, parse_unit
from .config import load_materials
from .files import read_text

__all__ = [
    "MEASURABLE",
    "SummaryTable",
    "TrackedRun",
    "read_data",
    "read_summary",
    "read_trajectory",
    "sniff_kind",
]

MAX_DATA_BYTES = 256 << 20  # a tracked run at 1 kHz for an hour is ~100 MB of CSV

_TRACK_COLUMNS = {  # name -> (dimension, default unit)
    "t": ("time", "s"),
    "x": ("length", "mm"),
    "y": ("length", "mm"),
    "heading": ("angle", "deg"),
    "weight": ("dimensionless", ""),
    "sigma_xy": ("length", "mm"),
    "sigma_heading": ("angle", "deg"),
}
_TRACK_REQUIRED = ("t", "x", "y")
_LABEL_COLUMNS = ("run", "name", "label")
_HEADER = re.compile(r"^\s*([^\[\(]+?)\s*(?:[\[\(]\s*(.*?)\s*[\]\)])?\s*$")


def _scale(dimension: str, unit: str, field: str) -> float:
    """SI value of one ``unit`` for a column of ``dimension`` (raises ConfigError naming ``field``)."""
    try:
        return parse_unit(unit, dimension, field)
    except ConfigError as e:
        raise ConfigError(field, unit, e.rule.replace("needs an angle unit", "must be an angle unit")) from None


def _read_rows(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    text = read_text(path, "data", limit=MAX_DATA_BYTES)
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ConfigError("data", str(path), "is empty (expected a header line and data rows)")
    first = lines[0][1].strip()
    if first.lower().startswith("sep=") and len(first) == 5:  # Excel's separator line
        if first[4] != ",":
            raise ConfigError(f"{path.name} line {lines[0][0]}", first, "only comma-separated CSV is read (sep=,)")
        lines = lines[1:]
        if not lines:
            raise ConfigError("data", str(path), "is empty (expected a header line and data rows)")
    header_line = lines[0][1]
    for sep, name in (("\t", "tab"), (";", "semicolon")):
        if sep in header_line and "," not in header_line:
            raise ConfigError(
                f"{path.name} line {lines[0][0]}",
                header_line[:60],
                f"is {name}-separated: save it as comma-separated CSV",
            )
    parsed = list(csv.reader([ln for _, ln in lines], skipinitialspace=True))
    header = [h.strip() for h in parsed[0]]
    rows = [(lines[k][0], [c.strip() for c in parsed[k]]) for k in range(1, len(parsed))]
    for lineno, cells in rows:
        if len(cells) != len(header):
            raise ConfigError(
                f"{path.name} line {lineno}", ",".join(cells), f"has {len(cells)} cells, the header has {len(header)}"
            )
    return header, rows


def _split_header(cell: str, fname: str) -> tuple[str, str | None]:
    m = _HEADER.match(cell)
    if not m or not m.group(1):
        raise ConfigError(fname, cell, "is not a column header like 'x [mm]'")
    return m.group(1).strip(), (m.group(2).strip() if m.group(2) is not None else None)


def _number(raw: str, where: str, column: str) -> float:
    """A cell: a plain number by core.units' grammar (no decimal comma, digit groups, unicode digits, NaN)."""
    try:
        return parse_number(raw, where)
    except ConfigError as e:
        if e.rule == "must be finite":
            raise ConfigError(where, raw, f"column {column!r} must be a finite number (NaN/inf are not data)") from None
        hint = f" ({e.rule})" if " -- " in e.rule else ""  # decimal comma, digit groups, ...: the grammar's hint
        raise ConfigError(where, raw, f"column {column!r} must be a number{hint}") from None


def sniff_kind(path: str | Path) -> str:
    """'trajectory' when the header has a ``t`` column, else 'summary'."""
    header, _ = _read_rows(Path(path))
    names = {_split_header(h, Path(path).name)[0].lower() for h in header if h}
    return "trajectory" if {"t", "time"} & names else "summary"


def read_trajectory(path: str | Path, min_points: int = 5) -> TrackedRun:
    """Read a tracked-trajectory CSV (format in the module docstring) into SI arrays.

    ``min_points``: the fewest frames accepted. Extra columns (e.g. a frame number) are ignored.
    """
    path = Path(path)
    fname = path.name
    header, rows = _read_rows(path)
    cols: dict[str, tuple[int, float]] = {}
    for j, cell in enumerate(header):
        name, unit = _split_header(cell, fname)
        key = name.lower()
        if key == "time":
            key = "t"
        if key not in _TRACK_COLUMNS:
            continue
        if key in cols:
            raise ConfigError(fname, cell, f"duplicate column {key!r}")
        dim, default = _TRACK_COLUMNS[key]
        cols[key] = (j, _scale(dim, default if unit is None else unit, f"{fname} column {cell!r}"))
    missing = [c for c in _TRACK_REQUIRED if c not in cols]
    if missing:
        found = ", ".join(header) or "none"
        raise ConfigError(fname, missing[0], f"missing column {missing[0]!r} (need t, x, y; found: {found})")
    if len(rows) < min_points:
        raise ConfigError(fname, len(rows), f"too few points: a tracked run needs at least {min_points} frames")
    max_frames = STATIC_RANGES["simulation.n_frames"][1]
    if len(rows) > max_frames:  # bounded before the arrays are filled and before a simulation is sized from it
        raise ConfigError(
            fname, f"{len(rows):,d} frames", f"more than the {max_frames:,d} frames a simulation may have: thin it out"
        )
    data = {k: np.empty(len(rows)) for k in cols}
    for i, (lineno, cells) in enumerate(rows):
        where = f"{fname} line {lineno}"
        for k, (j, scale) in cols.items():
            data[k][i] = _number(cells[j], where, header[j]) * scale
    t = data["t"]
    t_header = header[cols["t"][0]]
    max_duration = 600.0  # s: the longest simulation.duration (pdm.core.params RULES)
    if _split_header(t_header, fname)[1] is None and len(t) and float(np.max(np.abs(t))) > max_duration:
        raise ConfigError(
            f"{fname} column {t_header!r}",
            f"{float(np.max(np.abs(t))):g}",
            f"times without a unit are seconds, longer than a run may be ({max_duration:g} s); "
            "if they are milliseconds write 't [ms]'",
        )
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0)) + 1
        raise ConfigError(
            f"{fname} line {rows[i][0]}", rows[i][1][cols["t"][0]], "time must increase strictly from row to row"
        )
    for k in ("sigma_xy", "sigma_heading"):
        if k in data and np.any(data[k] <= 0):
            i = int(np.argmax(data[k] <= 0))
            raise ConfigError(f"{fname} line {rows[i][0]}", data[k][i], f"column {k!r} must be positive")
    w = data.get("weight", np.ones_like(t))
    if "sigma_xy" in data and "weight" not in data:
        # per-frame position sigmas (pdm-sim track) weight the frames relative to each other; the fit's noise
        # level (known or estimated) stays the scale
        w = (np.median(data["sigma_xy"]) / data["sigma_xy"]) ** 2
    if np.any(w < 0):
        i = int(np.argmax(w < 0))
        raise ConfigError(f"{fname} line {rows[i][0]}", w[i], "column 'weight' must be >= 0")
    xy = np.stack([data["x"], data["y"]], axis=1)
    return TrackedRun(t=t, xy=xy, heading=data.get("heading"), weight=w, source=str(path))


def _setting_column(path: str, unit: str | None, fname: str, cell: str):
    if path not in config_paths():
        raise ConfigError(fname, cell, f"is not a parameter or a measured metric{did_you_mean(path, _summary_names())}")
    if path == "object.material":
        return None
    info = field_info(path)
    if info["static"]:
        raise ConfigError(fname, cell, "is a static setting: it cannot vary from run to run in a summary table")
    if unit is None:
        return info["dim"], None
    return info["dim"], _scale(info["dim"], unit, f"{fname} column {cell!r}")


def _summary_names():
    return [*config_paths(), *MEASURABLE, *(f"sigma_{m}" for m in MEASURABLE), *_LABEL_COLUMNS]


def _summary_columns(header: list[str], fname: str) -> tuple[dict, dict, dict, int | None]:
    """The columns of a summary CSV's header: (settings: name -> (index, unit spec), measured metrics and their
    sigmas: metric -> (index, SI scale), the label column's index or None). Duplicate names and a table without a
    measured metric are refused."""
    settings_cols, metric_cols, sigma_cols, label_col, seen = {}, {}, {}, None, set()
    for j, cell in enumerate(header):
        name, unit = _split_header(cell, fname)
        if name in seen:
            raise ConfigError(fname, cell, f"duplicate column {name!r}")
        seen.add(name)
        if name.lower() in _LABEL_COLUMNS:
            label_col = j
        elif name in MEASURABLE or (name.startswith("sigma_") and name[6:] in MEASURABLE):
            metric = name[6:] if name.startswith("sigma_") else name
            dim, default = MEASURABLE[metric]
            scale = _scale(dim, default if unit is None else unit, f"{fname} column {cell!r}")
            (sigma_cols if name.startswith("sigma_") else metric_cols)[metric] = (j, scale)
        else:
            settings_cols[name] = (j, _setting_column(name, unit, fname, cell))
    if not metric_cols:
        raise ConfigError(fname, ", ".join(header), f"has no measured metric column (one of {', '.join(MEASURABLE)})")
    return settings_cols, metric_cols, sigma_cols, label_col


def read_summary(path: str | Path, min_rows: int = 1) -> SummaryTable:
    """Read a summary CSV (one row per run; format in the module docstring) into SI arrays.

    Setting cells: a number (in the header's unit) or, when the header has no unit, a unit string ("0.9 deg");
    a blank cell keeps the base value. ``object.material`` cells name a material of ``materials.yaml`` (next to the
    file or shipped), which sets density and friction. Metric cells: numbers in the header's unit (defaults: s,
    mm, m/s^2, fraction for ``d_rel``; ``d_rel [%]`` is accepted); blank = not measured.
    """
    path = Path(path)
    fname = path.name
    header, rows = _read_rows(path)
    if len(rows) < min_rows:
        raise ConfigError(fname, len(rows), f"too few rows: a summary table needs at least {min_rows}")
    settings_cols, metric_cols, sigma_cols, label_col = _summary_columns(header, fname)
    n = len(rows)
    settings: dict[str, np.ndarray] = {}
    measured = {m: np.full(n, np.nan) for m in metric_cols}
    sigma = {m: np.full(n, np.nan) for m in metric_cols}
    labels = []
    materials = None
    for i, (lineno, cells) in enumerate(rows):
        where = f"{fname} line {lineno}"
        labels.append(cells[label_col] if label_col is not None and cells[label_col] else f"{path.stem}[{i}]")
        for name, (j, spec) in settings_cols.items():
            raw = cells[j]
            if raw == "":
                continue
            if spec is None:  # object.material
                if materials is None:
                    materials = load_materials(path.parent)
                if raw not in materials:
                    known = ", ".join(sorted(materials)) or "none found"
                    raise ConfigError(where, raw, f"object.material is not in materials.yaml (known: {known})")
                for key, p in (
                    ("density", "object.density"),
                    ("mu_static", "contact.mu_static"),
                    ("mu_dynamic", "contact.mu_dynamic"),
                ):
                    if key in materials[raw]:
                        settings.setdefault(p, np.full(n, np.nan))[i] = parse_value(p, materials[raw][key])
                continue
            _, scale = spec
            if scale is None:
                try:
                    value = parse_value(name, raw)  # a unit string, or a plain number for a coefficient
                except ConfigError as e:
                    raise ConfigError(where, raw, f"{name} {e.rule}") from None
            else:
                value = _number(raw, where, header[j]) * scale
            settings.setdefault(name, np.full(n, np.nan))[i] = value
        for m, (j, scale) in metric_cols.items():
            if cells[j] != "":
                measured[m][i] = _number(cells[j], where, header[j]) * scale
        for m, (j, scale) in sigma_cols.items():
            if m not in metric_cols:
                raise ConfigError(fname, header[j], f"sigma column without a measured {m!r} column")
            if cells[j] != "":
                s = _number(cells[j], where, header[j]) * scale
                if s <= 0:
                    raise ConfigError(where, cells[j], f"column {header[j]!r} must be positive")
                sigma[m][i] = s
    if not any(np.isfinite(v).any() for v in measured.values()):
        raise ConfigError(fname, "", "has no measured values (all metric cells are blank)")
    return SummaryTable(settings=settings, measured=measured, sigma=sigma, labels=labels, source=str(path))


def read_data(path: str | Path, kind: str | None = None, **kw):
    """Read either format; ``kind`` is 'trajectory', 'summary' or None (sniffed from the header)."""
    kind = kind or sniff_kind(path)
    if kind == "trajectory":
        return read_trajectory(path, **kw)
    if kind == "summary":
        return read_summary(path, **kw)
    raise ConfigError("data.kind", kind, "must be trajectory or summary")
