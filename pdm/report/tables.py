"""The sweep report's tables, every number in the paper's units with a unit column: the object and the settings
the model uses (:func:`settings_table`, shared with the tolerance report), the local sensitivity at the base point
(:func:`base_table`), the global indices (:func:`sobol_table`) and a representative sample of the summary
(:func:`summary_sample`, :func:`summary_table`)."""

from __future__ import annotations

import html
import re

import numpy as np

from ..analysis.sensitivity import MAX_IMPUTED_FRACTION, model_uses
from ..core.config import resolved_inputs
from ..core.metrics import OUTPUT_DIMENSIONS
from ..core.params import field_info
from .formatting import SHOW, fmt, output_display, param_display, ratio_unit
from .page import table
from .products import has_ends, imputed, note, range_text

__all__ = [
    "SUMMARY_DIGITS",
    "SUMMARY_FLAGS",
    "SUMMARY_ROWS",
    "base_table",
    "settings_table",
    "sobol_table",
    "summary_sample",
    "summary_table",
]

SUMMARY_ROWS = 100  # rows of the summary table shown on the page (all of them are in summary.csv)
SUMMARY_FLAGS = ("status", "reason", "window_limited", "slips")
SUMMARY_DIGITS = 4  # significant figures in the summary table: 16 columns fit 1,200 px (6 need 1,298 px)


def settings_table(spec) -> str:
    """The resolved inputs the spec's model uses (:func:`pdm.analysis.sensitivity.model_uses`: another model's
    settings section is left out), in the paper's units."""
    e = html.escape
    inputs = resolved_inputs(spec.base)
    swept = {p.path: p for p in spec.parameters}
    rows = []
    for k, v in inputs.items():
        if not model_uses(k, spec.model):
            continue
        unit, f = param_display(k)
        if k in swept:
            p = swept[k]
            if p.values is not None:
                val = "swept: " + ", ".join(fmt(x * f) if not isinstance(x, str) else e(x) for x in p.values)
            else:
                lo, hi = p.bounds()
                val = f"swept: {fmt(lo * f)} to {fmt(hi * f)}" + (f" ({p.num} points)" if p.num else "")
        else:
            val = fmt(v * f, 5)
        meaning = field_info(k).get("meaning")  # e.g. penalty.stiffness: N, as the force at 1 mm (not N/mm^e)
        rows.append((f"<b style='float:left'>{e(k)}</b>", val, e(f"{unit} ({meaning})" if meaning else unit)))
    return table(rows, ["parameter", "value", "unit"])


def base_table(base) -> str:
    """One row per (output, parameter) of the base-point table: the base value, the derivative and the
    elasticity, the comparable range and the output's change over it (end points evaluated, where the folder
    has them, beside the derivative's linear estimate)."""
    e = html.escape
    ends = has_ends(base)
    rows = []
    for r in base.itertuples():
        up, fp = param_display(r.parameter)
        uo, fo = output_display(r.output)
        row = [
            e(r.output),
            e(r.parameter),
            f"{fmt(r.value * fp)} {e(up)}".strip(),
            fmt(r.grad * fo / fp),
            e(ratio_unit(uo, up)),
            fmt(r.elasticity, 3),
            range_text(r),
        ]
        if ends:
            n = note(r.range_note)
            row += [
                f"{fmt(r.y_low * fo)} / {fmt(r.y_high * fo)} {e(uo)}".strip(),
                f"{fmt(r.range_effect * fo, 3)} {e(uo)}".strip() if not n else e(n),
                f"{fmt(r.linear_effect * fo, 3)} {e(uo)}".strip(),
            ]
        else:
            row.append(f"{fmt(r.range_effect * fo, 3)} {e(uo)}".strip())
        rows.append(row)
    header = ["output", "parameter", "base", "derivative", "unit", "elasticity", "range"]
    header += ["output at low / high end", "change", "derivative x range"] if ends else ["derivative x range"]
    return table(rows, header)


def sobol_table(sob, method) -> str:
    """The global indices of ``method`` (sobol | morris), one row per (output, parameter), with the runs imputed;
    an output imputed beyond MAX_IMPUTED_FRACTION says so instead of its indices."""
    keys = ("S1", "S1_conf", "ST", "ST_conf") if method == "sobol" else ("mu_star", "mu_star_conf", "sigma")
    frac = imputed(sob)
    rows = []
    for _, r in sob.iterrows():
        f = frac[r["output"]]
        cells = [fmt(r[k], 3) for k in keys]
        if f > MAX_IMPUTED_FRACTION:
            cells = [f"not reported (imputed &gt; {MAX_IMPUTED_FRACTION * 100:g} %)"] + [""] * (len(keys) - 1)
        rows.append(
            (
                html.escape(r["output"]),
                html.escape(r["parameter"]),
                *cells,
                f"{int(r.get('n_replaced', 0)):,d} ({f * 100:.1f} %)",
            )
        )
    return table(rows, ["output", "parameter", *keys, "runs imputed"])


def summary_sample(df, k: int = SUMMARY_ROWS) -> np.ndarray:
    """Row positions of a representative sample of ``k`` rows of a summary: every class of (status,
    window_limited) gets rows in proportion to its size (at least one), spread evenly over the sample order, so
    that a grid's table is not its first corner. Sorted; all rows when there are at most ``k``."""
    n = len(df)
    if n <= k:
        return np.arange(n)
    keys = [c for c in ("status", "window_limited") if c in df]
    groups = df.groupby(keys, sort=False).indices if keys else {"all": np.arange(n)}
    sizes = {g: len(ix) for g, ix in groups.items()}
    take = {g: max(1, round(k * m / n)) for g, m in sizes.items()}
    while sum(take.values()) > k:  # rounding and the minimum of one can overshoot
        g = max(take, key=lambda q: take[q] - k * sizes[q] / n)
        take[g] -= 1
    picks = []
    for g, ix in groups.items():
        ix = np.sort(np.asarray(ix))
        picks.append(ix[np.unique(np.linspace(0, len(ix) - 1, take[g]).round().astype(int))])
    return np.sort(np.concatenate(picks))


def _summary_columns(head, spec):
    """(header cells, [(column, factor SI -> display, digits)]) of the summary table: flags first, then every
    column but the derivatives, each header its name (breakable at dots and underscores) over its unit."""
    flags = [c for c in SUMMARY_FLAGS if c in head]
    cols = flags + [c for c in head.columns if c not in flags and not c.startswith(("grad.", "elasticity."))]
    header, conv = [], []
    for c in cols:
        if c in spec.parameter_columns and c != "object.material":
            unit, f = param_display(c)
        elif c in SHOW or c in OUTPUT_DIMENSIONS:
            unit, f = output_display(c)
        else:
            unit, f = "", 1.0
        name = re.sub(r"([._])", r"\1<wbr>", html.escape(c))  # long names break at their dots and underscores
        header.append(f"{name}<br>[{html.escape(unit)}]" if unit else name)
        conv.append((c, f, SUMMARY_DIGITS))
    return header, conv


def summary_table(df, spec) -> str:
    """The :func:`summary_sample` rows of the summary ``df`` in the paper's units (booleans as 'yes' / '')."""
    head = df.iloc[summary_sample(df)]
    header, conv = _summary_columns(head, spec)
    rows = []
    for _, r in head.iterrows():
        cells = []
        for c, f, digits in conv:
            v = r[c]
            if isinstance(v, (bool, np.bool_)):
                cells.append("yes" if v else "")
            elif isinstance(v, (int, float, np.integer, np.floating)) and c != "sample":
                cells.append(fmt(float(v) * f, digits))
            else:
                cells.append(html.escape(str(v)))
        rows.append(cells)
    return table(rows, header, raw_header=True, cls="summary")
