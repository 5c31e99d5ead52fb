"""The paper's Tables 1-3 beside our models: computed from already-read inputs (:mod:`pdm.io.tables` reads them).

For each paper table (a sweep spec with a ``reference:`` CSV of the paper's MSC.ADAMS values, e.g.
``sweeps/table1_slope.yaml``) the comparison holds, row by row, the paper's value, the paper's model
(``--model paper``), the rigid rolling model and the twin (when results for it exist, or when asked for), with relative differences. The analytical models are evaluated here on the table's
rows at the spec's stated settings; results folders of ``pdm-sim sweep`` add (or replace) sources -- including runs
made with other settings (``--set platform.slope=...``), which are labelled with the setting.

A row is *reproduced* by a source when t_pi/2 is within ``tol_t`` (relative, default 2 %) and R_max within
``tol_R`` (absolute, default 5 mm, i.e. d_max within 5 mm) of the paper. For a row that no source reproduces the
comparison fits the settings that would: the slope (rolling and paper models) and the rolling-resistance
coefficient at the stated slope that reproduce t_pi/2, the slope that reproduces R_max, and both together
(scipy.optimize). It also checks the paper's numbers against each other (R_max - R = d_max, d_rel = d_max / R,
the stated R against eq. (7), the masses) and finds rows repeated across tables.

The work runs compute -> judge -> render: :func:`compare_table` computes the numbers (``long``, SI; the fits, SI),
judges them (the verdicts and typed :class:`Finding` records, each of a :class:`FindingKind` with its sentence), and
:mod:`pdm.report.compare` renders them (markdown, the display tables in the paper's units, JSON). Nothing downstream
reads a sentence: code that picks findings picks them by ``kind``.

One module (~600 lines) because it is one concept -- a paper table beside the models, its fits and its
consistency checks -- whose parts share the row matching and the verdict rules; the file side is :mod:`pdm.io.tables`.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from ..core import registry as _registry
from ..core.errors import ConfigError
from ..core.geometry import path_radius, tilted_geometry
from ..core.params import batch, field_info, get, replace
from ..core.units import display, format_quantity
from ..models.batch import evaluate
from ..sweep.expand import expand_spec, sample_table

__all__ = [
    "Comparison",
    "Finding",
    "FindingKind",
    "TableComparison",
    "at_common_slope",
    "compare_table",
    "cross_table",
    "deg_list",
]

_SLOPE_RANGE_DEG = (0.05, 30.0)
#: The model the paper's unreproduced rows are refitted with (the slope for t_pi/2, c_rr): named once, chosen on
#: purpose -- the exact rigid reference, cheap enough to refit each row.
FIT_MODEL = "rolling"


def _label(model: str) -> str:
    """A model's display name (the registry's), the name itself for one not registered."""
    return _registry.get(model).display if model in _registry.names() else model


class FindingKind(enum.Enum):
    """What a :class:`Finding` says (code picks findings by kind, never by their sentence)."""

    CHECK = "check"  #: the paper's numbers checked against each other (one per inconsistency, or one "consistent")
    REPRODUCED = "reproduced"  #: how many rows a source reproduces at the stated settings
    UNREPRODUCED_ROW = "unreproduced_row"  #: a row no source reproduces, and the settings (fits) that would
    COMMON_SLOPE = "common_slope"  #: every unreproduced row fits one slope: the table's likely true slope
    AT_COMMON_SLOPE = "at_common_slope"  #: the rolling model re-run at that slope: rows it reproduces there
    SAME_ROWS = "same_rows"  #: rows of two tables that print the same numbers


class Finding(NamedTuple):
    """One judged statement of a comparison. ``kind``: what it says; ``metric``: the output it is about
    (``"t_quarter"``, ``"R_max"``, ``"d_max"``, ...; None when about a whole row or table); ``row``: the table row's
    label (None when about a table); ``text``: the sentence, as shown to people (paper units); ``source``: the
    model (source label) it judges, None when about the paper's own numbers."""

    kind: FindingKind
    metric: str | None
    row: str | None
    text: str
    source: str | None = None


# -------------------------------------------------------------------------------------------------- evaluation
_FIT_PATHS = ("platform.slope", "contact.rolling_resistance")


_FIT_SIZE = 8


class _RowModel:
    """One table row's parameter set under one model, with slope and rolling resistance adjustable; every call
    evaluates a batch of ``_FIT_SIZE`` (one compiled shape for all rows and tables)."""

    def __init__(self, base, model: str):
        self.base, self.model = base, model
        self.slope0 = float(get(base, "platform.slope"))
        self.crr0 = float(get(base, "contact.rolling_resistance"))

    def __call__(self, slope=None, crr=None):
        s = np.full(_FIT_SIZE, self.slope0 if slope is None else float(slope))
        c = np.full(_FIT_SIZE, self.crr0 if crr is None else float(crr))
        b, ax = batch(self.base, {"platform.slope": s, "contact.rolling_resistance": c})
        m = evaluate(b, ax, self.model)
        return {k: np.asarray(v)[0].item() for k, v in m._asdict().items()}


def _row_base(spec, row: Mapping[str, Any]):
    upd = {c: float(row[c]) for c in spec.numeric_columns}
    return replace(spec.base, upd)


def _fit_slope(rm: _RowModel, key: str, target: float):
    """Slope [rad] at which ``key`` equals ``target`` (brentq on log slope), or None when out of reach."""
    from scipy.optimize import brentq

    lo, hi = (math.log(math.radians(d)) for d in _SLOPE_RANGE_DEG)

    def f(x):
        v = rm(slope=math.exp(x))[key]
        return (v if math.isfinite(v) else 1e9) - target

    grid = np.linspace(lo, hi, 25)
    vals = [f(x) for x in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if fa == 0:
            return math.exp(a)
        if fa * fb < 0:
            return math.exp(brentq(f, a, b, xtol=1e-12, rtol=1e-10))
    return None


def _fit_crr(rm: _RowModel, target_t: float):
    """Rolling-resistance coefficient (stated slope) at which t_pi/2 equals ``target_t``, or None."""
    from scipy.optimize import brentq

    def f(c):
        v = rm(crr=c)["t_quarter"]
        return (v if math.isfinite(v) else 1e9) - target_t

    if f(0.0) >= 0:
        return None
    hi = 1e-5
    while hi < 1.0 and f(hi) < 0:
        hi *= 2
    if hi >= 1.0:
        return None
    return brentq(f, 0.0 if hi == 1e-5 else hi / 2, hi, xtol=1e-14, rtol=1e-10)


def _fit_joint(rm: _RowModel, target_t: float, target_R: float, R: float, slope0: float | None = None):
    """Slope and rolling resistance that reproduce t_pi/2 and R_max together (least squares)."""
    from scipy.optimize import least_squares

    def res(x):
        m = rm(slope=math.radians(x[0]), crr=x[1] * 1e-3)
        t, r = m["t_quarter"], m["R_max"]
        if not (math.isfinite(t) and math.isfinite(r)):
            return np.array([10.0, 10.0])
        return np.array([(t - target_t) / target_t, (r - target_R) / max(target_R - R, 1e-3)])

    s0 = rm.slope0 if slope0 is None or not math.isfinite(slope0) else slope0
    x0 = np.array([math.degrees(s0), 0.1])
    sol = least_squares(res, x0, bounds=([_SLOPE_RANGE_DEG[0], 0.0], [_SLOPE_RANGE_DEG[1], 50.0]), diff_step=1e-4)
    m = rm(slope=math.radians(sol.x[0]), crr=sol.x[1] * 1e-3)
    return {
        "slope": math.radians(sol.x[0]),
        "rolling_resistance": sol.x[1] * 1e-3,
        "t_quarter": m["t_quarter"],
        "R_max": m["R_max"],
    }


# -------------------------------------------------------------------------------------------------- comparison
@dataclasses.dataclass
class TableComparison:
    """One paper table, in SI. ``long``: one row per (table row, quantity, source) with the paper's value, the
    source's and ``rel_diff`` = (source - paper) / paper; ``rows``: the table rows' labels (a pandas Index named
    after the swept paths), the index of ``verdicts`` and of the display tables; ``fits``: settings that reproduce
    the rows (SI; None without fits); ``checks``: the paper's numbers checked against each other
    (:attr:`FindingKind.CHECK` findings); ``verdicts``: row x source -> 'yes' | 't only' | 'R_max only' | 'no';
    ``findings``: what the comparison concludes (:class:`Finding`). The display tables (paper units) are
    :mod:`pdm.report.compare`'s."""

    name: str
    spec: Any
    reference: Any
    long: Any
    rows: Any
    fits: Any
    verdicts: Any
    checks: list[Finding]
    findings: list[Finding]
    sources: list[str]
    tol_t: float = 0.02
    tol_R: float = 0.005
    common_slope: float | None = None  # deg: the one slope all unreproduced rows fit (rolling, t_pi/2)


@dataclasses.dataclass
class Comparison:
    """The paper's tables by name, and the findings across tables (:attr:`FindingKind.SAME_ROWS`)."""

    tables: dict[str, TableComparison]
    findings: list[Finding]


def _row_label(spec, row) -> str:
    parts = []
    for p in spec.swept_paths:
        v = row[p]
        if isinstance(v, str):
            parts.append(v)
        else:
            dim = field_info(p)["dim"]
            parts.append(format_quantity(float(v), dim, 5) if dim in ("length", "angle", "time", "mass") else f"{v:g}")
    return ", ".join(parts) or "base"


def _match_rows(spec, table, ref) -> list[int]:
    """Sample index of each reference row (by the swept parameters' values)."""
    keys = list(spec.swept_paths)
    for k in keys:
        if k not in ref:
            raise ConfigError(f"reference {spec.reference}", k, "lacks the swept parameter's column")
    idx = []
    for i in range(len(ref)):
        ok = np.ones(len(table), bool)
        for k in keys:
            col = table[k].to_numpy()
            if k == "object.material":
                ok &= col == ref[k].iloc[i]
            else:
                ok &= np.isclose(col.astype(float), float(ref[k].iloc[i]), rtol=1e-6, atol=0)
        hits = np.flatnonzero(ok)
        if len(hits) == 0:
            raise ConfigError(
                f"reference {spec.reference}", ref.iloc[i].to_dict(), "row matches no combination of the spec"
            )
        idx.append(int(table["sample"].to_numpy()[hits[0]]))
    return idx


def _evaluate_table(spec, model: str):
    """Metrics of the spec's rows under ``model`` (in-process), as a DataFrame indexed by sample. The analytical
    models go row by row through :class:`_RowModel` (one compiled shape for every table and fit); the twin
    as one batch."""
    import pandas as pd

    if _registry.get(model).has(_registry.Capability.BATCHED):
        exp = expand_spec(spec)
        m = evaluate(exp.params, exp.in_axes, model)
        df = pd.DataFrame({k: np.asarray(v) for k, v in m._asdict().items()})
        df.index = exp.table["sample"].to_numpy()
        return df
    table = sample_table(spec)
    rows = [_RowModel(_row_base(spec, table.iloc[i]), model)() for i in range(len(table))]
    return pd.DataFrame(rows, index=table["sample"].to_numpy())


def _masses(spec, table) -> np.ndarray:
    return np.array([float(tilted_geometry(_row_base(spec, table.iloc[i]).object).M) for i in range(len(table))])


def _override_label(stated_doc: Mapping, run_doc: Mapping) -> str:
    ps, pr = stated_doc.get("parameters") or {}, run_doc.get("parameters") or {}
    parts = []
    for k in sorted(set(ps) | set(pr)):
        if ps.get(k) != pr.get(k):
            body = pr.get(k)
            parts.append(f"{k}={body['value']}" if isinstance(body, Mapping) and "value" in body else k)
    return ", ".join(parts)


def compare_table(
    spec,
    ref,
    respec: Callable,
    results: Sequence[tuple[Mapping, Any]],
    models: list[str],
    fit: bool,
    tol_t: float,
    tol_R: float,
    extra: tuple[tuple[str, tuple[str, ...]], ...] = (),
) -> TableComparison:
    """One paper table (``spec`` with its reference values ``ref``, a DataFrame in SI) beside ``models`` evaluated
    here at the stated settings, beside the finished results ``results`` ((manifest, summary DataFrame) pairs of
    this table), and beside ``extra`` (model, overrides) runs; ``respec(overrides)`` gives the spec with
    ``--set`` overrides applied (e.g. ``["model=twin"]``)."""
    import pandas as pd

    table = sample_table(spec)
    samples = _match_rows(spec, table, ref)
    trows = table.set_index("sample").loc[samples].reset_index()
    labels = [_row_label(spec, trows.iloc[i]) for i in range(len(trows))]

    # compute: each source's metrics on the table's rows, beside the paper's (long, SI)
    sources = _sources(spec, samples, ref, respec, results, models, extra)
    long_df = _long_table(spec, ref, sources, samples, labels, trows)
    # judge: verdicts, the paper's own consistency, and for unreproduced rows the settings that would reproduce them
    rows = pd.Index(labels, name=", ".join(spec.swept_paths) or "row")
    verdicts = _verdicts(sources, samples, ref, tol_t, tol_R)
    verdict_df = pd.DataFrame(verdicts, index=rows)
    checks = _consistency_checks(spec, ref, labels, trows)
    findings = _reproduced_findings(verdicts, labels)
    fits_df, common_slope = None, None
    if fit and "t_quarter" in ref:
        unreproduced = [i for i in range(len(samples)) if not any(verdicts[src][i] == "yes" for src in sources)]
        fit_rows = [_fit_row(spec, ref, trows, labels, i, tol_t, tol_R) for i in unreproduced]
        findings += [_fit_finding(row, ref, i, labels[i], tol_R) for i, row in zip(unreproduced, fit_rows)]
        fits_df = pd.DataFrame(fit_rows)
        common = _common_slope(fits_df)
        if common is not None:
            common_slope, finding = common
            findings.append(finding)
    return TableComparison(
        spec.name,
        spec,
        ref,
        long_df,
        rows,
        fits_df,
        verdict_df,
        checks,
        findings,
        list(sources),
        tol_t,
        tol_R,
        common_slope,
    )


def _sources(spec, samples, ref, respec, results, models, extra) -> dict[str, Any]:
    """Source label -> metrics indexed by sample: ``models`` computed at the stated settings, the ``extra``
    (model, overrides) runs, then the finished results folders of this table that hold every row."""
    sources: dict[str, Any] = {}
    for model in models:
        sources[_label(model)] = _evaluate_table(respec([f"model={model}"]), model)
    for model, overrides in extra:
        label = f"{_label(model)} [{', '.join(overrides)}]"
        sources[label] = _evaluate_table(respec([f"model={model}", *overrides]), model)
    for man, summary in results:
        if man.get("name") != spec.name or man.get("status") != "complete":
            continue
        label = _label(man["model"])
        suffix = _override_label(spec.doc, man.get("spec", {}))
        if suffix:
            label = f"{label} [{suffix}]"
        res = summary.set_index("sample")
        needed = [q for q in ("R_max", "t_quarter") if q in ref]
        if all(s in res.index for s in samples) and all(q in res for q in needed):
            sources[label] = res
    return sources


def _long_table(spec, ref, sources, samples, labels, trows):
    """One row per (table row, quantity, source), SI: the paper's value, the source's, their relative difference.
    Quantities in the order R, mass, R_max, d_max, d_rel, t_quarter (those the reference holds); the mass is the
    geometry's, the same for every source."""
    import pandas as pd

    quantities = [q for q in ("R", "mass", "R_max", "d_max", "d_rel", "t_quarter") if q in ref]
    masses = _masses(spec, trows) if "mass" in quantities else None
    long_rows = []
    for q in quantities:
        paper = ref[q].to_numpy(dtype=float)
        for src, res in sources.items():
            if q == "mass":
                vals = masses
            else:
                if q not in res:
                    continue
                vals = np.array([float(res.loc[s, q]) for s in samples])
            rel = (vals - paper) / paper
            for i in range(len(samples)):
                long_rows.append(
                    {
                        "table": spec.name,
                        "row": labels[i],
                        "sample": samples[i],
                        "quantity": q,
                        "source": src,
                        "paper": paper[i],
                        "value": vals[i],
                        "rel_diff": rel[i],
                    }
                )
    return pd.DataFrame(long_rows)


def _verdicts(sources, samples, ref, tol_t: float, tol_R: float) -> dict[str, list[str]]:
    """Source -> per row 'yes' (t_pi/2 within ``tol_t`` relative and R_max within ``tol_R`` [m]), 't only',
    'R_max only' or 'no'."""
    verdicts = {}
    for src, res in sources.items():
        col = []
        for i, s in enumerate(samples):
            ok_t = "t_quarter" not in ref or abs(float(res.loc[s, "t_quarter"]) / ref["t_quarter"].iloc[i] - 1) <= tol_t
            ok_R = "R_max" not in ref or abs(float(res.loc[s, "R_max"]) - ref["R_max"].iloc[i]) <= tol_R
            col.append("yes" if ok_t and ok_R else "t only" if ok_t else "R_max only" if ok_R else "no")
        verdicts[src] = col
    return verdicts


def _reproduced_findings(verdicts: Mapping[str, list[str]], labels: list[str]) -> list[Finding]:
    """One :attr:`FindingKind.REPRODUCED` finding per source: the rows it reproduces, and those of t_pi/2 only."""
    out = []
    for src, col in verdicts.items():
        yes = [labels[i] for i, v in enumerate(col) if v == "yes"]
        t_only = [labels[i] for i, v in enumerate(col) if v == "t only"]
        text = (
            f"{src}: reproduces {len(yes)}/{len(labels)} rows"
            + (f" ({'; '.join(yes)})" if yes else "")
            + (f"; t_pi/2 only: {'; '.join(t_only)}" if t_only else "")
        )
        out.append(Finding(FindingKind.REPRODUCED, None, None, text, src))
    return out


def _fit_row(spec, ref, trows, labels, i: int, tol_t: float, tol_R: float) -> dict[str, Any]:
    """The settings that reproduce row ``i`` (SI): the rolling model's slope and rolling resistance for t_pi/2,
    the largest R_max rigid rolling can give (2 u_s - R), the slope for R_max, both together, and the paper
    model's slope for t_pi/2 (NaN where out of reach)."""
    base = _row_base(spec, trows.iloc[i])
    R = float(path_radius(base.object))
    g = tilted_geometry(base.object)
    bound = 2 * float(g.u_s) - R
    row = {"row": labels[i], "stated_slope": float(base.platform.slope)}
    t_star = float(ref["t_quarter"].iloc[i])
    rm = _RowModel(base, FIT_MODEL)
    row["slope_for_t"] = _nan(_fit_slope(rm, "t_quarter", t_star))
    row["crr_for_t"] = _nan(_fit_crr(rm, t_star))
    if "R_max" in ref:
        r_star = float(ref["R_max"].iloc[i])
        row["R_max_bound"] = bound
        row["slope_for_R_max"] = _nan(_fit_slope(rm, "R_max", r_star)) if r_star < bound else float("nan")
        j = _fit_joint(rm, t_star, r_star, R, row["slope_for_t"])
        row["joint_slope"] = j["slope"]
        row["joint_crr"] = j["rolling_resistance"]
        row["joint_t_quarter"] = j["t_quarter"]
        row["joint_R_max"] = j["R_max"]
        row["joint_reproduces"] = bool(abs(j["t_quarter"] / t_star - 1) <= tol_t and abs(j["R_max"] - r_star) <= tol_R)
    row["paper_slope_for_t"] = _nan(_fit_slope(_RowModel(base, "paper"), "t_quarter", t_star))
    return row


def _common_slope(fits) -> tuple[float, Finding] | None:
    """(slope [deg, one decimal], its :attr:`FindingKind.COMMON_SLOPE` finding) when two or more unreproduced rows
    all fit one slope (within 0.15 deg) at least 0.3 deg from the stated ones; else None."""
    if len(fits) < 2:
        return None
    s = fits["slope_for_t"].to_numpy(dtype=float)
    stated = fits["stated_slope"].to_numpy(dtype=float)
    if not (np.all(np.isfinite(s)) and np.ptp(_deg(s)) < 0.15 and np.all(np.abs(_deg(s - stated)) > 0.3)):
        return None
    text = (
        f"all {len(s)} unreproduced rows fit one slope, {_deg(s.min()):.2f}-{_deg(s.max()):.2f} deg "
        f"(rolling model, t_pi/2), not the stated {deg_list(stated)}: the table was most likely computed at "
        f"{_deg(np.median(s)):.1f} deg"
    )
    return round(float(_deg(np.median(s))), 1), Finding(FindingKind.COMMON_SLOPE, "t_quarter", None, text, FIT_MODEL)


def at_common_slope(t: TableComparison, slope_deg: float) -> Finding:
    """The :attr:`FindingKind.AT_COMMON_SLOPE` finding of a table re-run with the rolling model at ``slope_deg``
    (its source ``rolling [platform.slope=... deg]``): how many rows it reproduces there."""
    label = f"rolling [platform.slope={slope_deg:g} deg]"
    n_yes = int((t.verdicts[label] == "yes").sum())
    n_t = int(t.verdicts[label].isin(["yes", "t only"]).sum())
    stated = deg_list([float(t.spec.base.platform.slope)])
    text = (
        f"at {slope_deg:g} deg instead of the stated {stated} the rolling model reproduces "
        f"{n_yes}/{len(t.verdicts)} rows (t_pi/2 of {n_t}/{len(t.verdicts)})"
    )
    return Finding(FindingKind.AT_COMMON_SLOPE, None, None, text, label)


def _nan(x):
    return float("nan") if x is None else float(x)


def _mm(x: float) -> float:
    """A length [m] in the display unit the findings' sentences name (mm, :data:`pdm.core.units.DISPLAY`)."""
    return display(x, "length")


def _deg(x: float) -> float:
    """An angle [rad] in the display unit the findings' sentences name (deg)."""
    return display(x, "angle")


def deg_list(rad) -> str:
    """Sorted distinct angles [rad] as text in degrees: ``"1.8, 2.7 deg"``."""
    vals = sorted({round(_deg(v), 3) for v in rad})
    return ", ".join(f"{v:g}" for v in vals) + " deg"


def _fit_finding(row, ref, i, label, tol_R) -> Finding:
    """The :attr:`FindingKind.UNREPRODUCED_ROW` finding of fit row ``row`` (of table row ``i``, labelled ``label``)."""
    bits = []
    s = row["slope_for_t"]
    if np.isfinite(s):
        bits.append(
            f"t_pi/2 {ref['t_quarter'].iloc[i]:g} s is reproduced by the rolling model at slope {_deg(s):.3f} deg"
        )
    c = row["crr_for_t"]
    if np.isfinite(c):
        bits.append(f"or at the stated {_deg(row['stated_slope']):g} deg with rolling resistance c_rr = {c:.2e}")
    sp = row["paper_slope_for_t"]
    if np.isfinite(sp):
        bits.append(f"(paper model: slope {_deg(sp):.3f} deg)")
    if "R_max_bound" in row:
        r_star = ref["R_max"].iloc[i]
        if r_star > row["R_max_bound"] + tol_R:
            bits.append(
                f"its R_max {_mm(r_star):.1f} mm exceeds what rigid rolling can give for any slope "
                f"(2 u_s - R = {_mm(row['R_max_bound']):.1f} mm: slip or lateral drift, the twin's domain)"
            )
        elif np.isfinite(row.get("slope_for_R_max", float("nan"))):
            bits.append(f"its R_max needs slope {_deg(row['slope_for_R_max']):.3f} deg")
        if row.get("joint_reproduces"):
            crr = row["joint_crr"]
            how = "without rolling resistance" if crr < 1e-6 else f"with c_rr {crr:.2e}"
            bits.append(f"t_pi/2 and R_max together at slope {_deg(row['joint_slope']):.3f} deg {how}")
    text = f"row {label}: not reproduced at its stated settings; " + "; ".join(bits)
    return Finding(FindingKind.UNREPRODUCED_ROW, "t_quarter", label, text, FIT_MODEL)


def _consistency_checks(spec, ref, labels, trows) -> list[Finding]:
    """The paper's numbers checked against each other (:attr:`FindingKind.CHECK`): the stated R against eq. (7),
    R_max - R against d_max, d_max / R against d_rel, the stated mass against the geometry's, the friction
    coefficients against materials.yaml; one "consistent" finding when all agree."""
    out = []

    def check(metric, i, text):
        out.append(Finding(FindingKind.CHECK, metric, labels[i], f"row {labels[i]}: {text}"))

    R_eq7 = np.array([float(path_radius(_row_base(spec, trows.iloc[i]).object)) for i in range(len(trows))])
    R = ref["R"].to_numpy(dtype=float) if "R" in ref else R_eq7
    if "R" in ref:
        for i in range(len(ref)):
            if abs(R[i] - R_eq7[i]) > 0.5e-3:
                check("R", i, f"stated R {_mm(R[i]):g} mm differs from eq. (7) {_mm(R_eq7[i]):.2f} mm")
    if {"R_max", "d_max"} <= set(ref):
        for i in range(len(ref)):
            d = ref["R_max"].iloc[i] - R[i]
            if abs(d - ref["d_max"].iloc[i]) > 0.002e-3:
                rel = ""
                if "d_rel" in ref:
                    which = (
                        "R_max - R"
                        if abs(d / R[i] - ref["d_rel"].iloc[i])
                        < abs(ref["d_max"].iloc[i] / R[i] - ref["d_rel"].iloc[i])
                        else "d_max"
                    )
                    rel = f"; d_rel {ref['d_rel'].iloc[i] * 100:g} % agrees better with {which}"
                check(
                    "d_max",
                    i,
                    f"R_max - R = {_mm(d):.3f} mm but d_max is printed {_mm(ref['d_max'].iloc[i]):g} mm{rel}",
                )
    if {"d_max", "d_rel"} <= set(ref):
        for i in range(len(ref)):
            r = ref["d_max"].iloc[i] / R[i]
            if abs(r - ref["d_rel"].iloc[i]) > 0.0006:
                check("d_rel", i, f"d_max / R = {r * 100:.3f} % but d_rel is printed {ref['d_rel'].iloc[i] * 100:g} %")
    if "mass" in ref:
        m = _masses(spec, trows)
        for i in range(len(ref)):
            if abs(m[i] / ref["mass"].iloc[i] - 1) > 0.005:
                check("mass", i, f"M' {ref['mass'].iloc[i]:g} kg vs {m[i]:.4g} kg from the geometry and density")
    for path in ("contact.mu_static", "contact.mu_dynamic"):
        if path in ref and path in trows:
            for i in range(len(ref)):
                if abs(trows[path].iloc[i] - ref[path].iloc[i]) > 1e-9:
                    check(
                        path, i, f"{path} {ref[path].iloc[i]:g} in the paper, {trows[path].iloc[i]:g} in materials.yaml"
                    )
    if not out:
        text = "consistent (R_max - R = d_max, d_rel = d_max / R" + (", R = eq. (7)" if "R" in ref else "") + ")"
        out.append(Finding(FindingKind.CHECK, None, None, text))
    return out


def cross_table(tables: Mapping[str, TableComparison]) -> list[Finding]:
    """Rows with identical printed d_max and t_pi/2 in different tables, and the slopes they state
    (:attr:`FindingKind.SAME_ROWS`; ``row`` is the first table's row)."""
    out = []
    items = list(tables.values())
    for a_i, a in enumerate(items):
        for b in items[a_i + 1 :]:
            for i in range(len(a.reference)):
                for j in range(len(b.reference)):
                    ra, rb = a.reference.iloc[i], b.reference.iloc[j]
                    if (
                        all(k in ra and k in rb for k in ("d_max", "t_quarter"))
                        and ra["d_max"] == rb["d_max"]
                        and ra["t_quarter"] == rb["t_quarter"]
                    ):
                        sa = stated_slope(a, i)
                        sb = stated_slope(b, j)
                        note = (
                            f" although their stated slopes differ ({sa:g} vs {sb:g} deg)"
                            if abs(sa - sb) > 1e-6
                            else ""
                        )
                        text = (
                            f"{a.name} row {a.rows[i]} and {b.name} row {b.rows[j]} print the same "
                            f"d_max {_mm(ra['d_max']):g} mm and t_pi/2 {ra['t_quarter']:g} s{note}"
                        )
                        out.append(Finding(FindingKind.SAME_ROWS, None, str(a.rows[i]), text))
    return out


def stated_slope(t: TableComparison, i: int) -> float:
    """The slope [deg, 6 decimals] row ``i`` of a table states (its own column, else the spec's base)."""
    if "platform.slope" in t.reference:
        return round(_deg(float(t.reference["platform.slope"].iloc[i])), 6)
    return round(_deg(float(t.spec.base.platform.slope)), 6)
