"""The paper comparison as people read it: its tables in the paper's units, markdown (``pdm-sim compare``, ``--out
.md``) and the JSON record (``--out .json``), from the numbers and findings of :mod:`pdm.analysis.compare`.

Display units come from :mod:`pdm.core.units` (``DISPLAY``: mm, deg, s, kg); d_rel is shown in % as the paper's
tables print it.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from ..analysis.compare import Comparison, TableComparison
from ..core.metrics import OUTPUT_DIMENSIONS
from ..core.units import display, display_unit

__all__ = ["FIT_COLUMNS", "QUANTITIES", "comparison_dict", "display_table", "fits_table", "markdown", "wide_table"]

#: quantity -> (display unit, factor SI -> display, label): the paper's units (d_rel in % as its tables print it).
QUANTITIES = {
    **{q: (*display_unit(OUTPUT_DIMENSIONS[q]), q) for q in ("R", "R_max", "d_max")},
    "d_rel": ("%", 100.0, "d_rel"),
    "t_quarter": (*display_unit("time"), "t_pi/2"),
    "mass": (*display_unit("mass"), "M'"),
}

#: fit column -> (display header, dimension of its SI value: shown in that dimension's display unit)
FIT_COLUMNS = {
    "stated_slope": ("stated slope [deg]", "angle"),
    "slope_for_t": ("rolling: slope for t_pi/2 [deg]", "angle"),
    "crr_for_t": ("rolling: c_rr for t_pi/2 at stated slope", ""),
    "R_max_bound": ("rolling: R_max bound [mm]", "length"),
    "slope_for_R_max": ("rolling: slope for R_max [deg]", "angle"),
    "joint_slope": ("rolling: joint slope [deg]", "angle"),
    "joint_crr": ("rolling: joint c_rr", ""),
    "joint_t_quarter": ("joint t_pi/2 [s]", ""),
    "joint_R_max": ("joint R_max [mm]", "length"),
    "joint_reproduces": ("joint reproduces", ""),
    "paper_slope_for_t": ("paper model: slope for t_pi/2 [deg]", "angle"),
}


def wide_table(t: TableComparison) -> Any:
    """The comparison as numbers in the paper's units, one row per table row: per quantity (R, M', R_max, d_max,
    d_rel, t_pi/2 -- those the reference holds) ``'<q> [unit] ADAMS'``, then per source ``'<q> [unit] <source>'``
    and ``'<q> <source> Δ%'`` (100 (source - paper) / paper)."""
    import pandas as pd

    wide = {}
    for q in [q for q in ("R", "mass", "R_max", "d_max", "d_rel", "t_quarter") if q in t.reference]:
        unit, f, lab = QUANTITIES[q]
        wide[f"{lab} [{unit}] ADAMS"] = t.reference[q].to_numpy(dtype=float) * f
        sub = t.long[t.long["quantity"] == q] if len(t.long) else t.long
        for src in t.sources:
            s = sub[sub["source"] == src] if len(sub) else sub
            if len(s):
                wide[f"{lab} [{unit}] {src}"] = s["value"].to_numpy(dtype=float) * f
                wide[f"{lab} {src} Δ%"] = s["rel_diff"].to_numpy(dtype=float) * 100
    return pd.DataFrame(wide, index=t.rows)


def display_table(t: TableComparison) -> Any:
    """The comparison in the paper's units: per quantity the paper's (ADAMS) value, then each source as
    'value (+x.x %)'."""
    import pandas as pd

    cols = {}
    for q in [q for q in QUANTITIES if q in set(t.long["quantity"])]:
        unit, f, lab = QUANTITIES[q]
        sub = t.long[t.long["quantity"] == q]
        first = sub[sub["source"] == sub["source"].iloc[0]]
        cols[f"{lab} [{unit}] ADAMS"] = [f"{v * f:.6g}" for v in first["paper"]]
        for src in t.sources:
            s = sub[sub["source"] == src]
            if len(s):
                cols[f"{lab} {src}"] = [
                    "n/a"
                    if not np.isfinite(v)
                    else f"{v * f:.5g} ({r * 100:+.1f}%)"
                    if np.isfinite(r)
                    else f"{v * f:.5g}"
                    for v, r in zip(s["value"], s["rel_diff"])
                ]
    return pd.DataFrame(cols, index=t.rows)


def fits_table(fits) -> Any:
    """The fits (SI, one row per unreproduced table row) with display headers and values in the paper's units."""
    df = fits.set_index("row")
    out = {}
    for c in df.columns:
        head, dim = FIT_COLUMNS.get(c, (c, ""))
        v = df[c]
        if dim:
            v = display(v.astype(float), dim)
        out[head] = v
    return type(df)(out, index=df.index)


def _fmt(v, q=None) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a" if v is None or math.isnan(v) else str(v)
    if isinstance(v, float):
        return f"{v:.4g}" if q is None else f"{v:.6g}"
    return str(v)


def _markdown_table(df) -> str:
    cols = [str(df.index.name or "")] + [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for idx, row in df.iterrows():
        cells = [str(idx)] + [_fmt(v, True) if isinstance(v, float) else str(v) for v in row.tolist()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _table_markdown(t: TableComparison) -> list[str]:
    parts = [f"## {t.name}: {t.spec.doc.get('description', '')}".rstrip(": "), ""]
    parts.append(_markdown_table(display_table(t)))
    parts.append("")
    parts.append(
        "In brackets: (model - ADAMS) / ADAMS. Reproduced: t_pi/2 within "
        f"{t.tol_t * 100:g} % and R_max within {display(t.tol_R, 'length'):g} mm of the paper's ADAMS value."
    )
    parts.append("")
    parts.append(_markdown_table(t.verdicts))
    if t.fits is not None and len(t.fits):
        parts += ["", "Settings that reproduce the rows (fits):", "", _markdown_table(fits_table(t.fits))]
    if t.checks:
        parts += ["", "The paper's numbers checked against each other:"]
        parts += [f"- {c.text}" for c in t.checks]
    if t.findings:
        parts.append("")
        parts += [f"- {f.text}" for f in t.findings]
    parts.append("")
    return parts


def markdown(c: Comparison) -> str:
    """The whole comparison as markdown: per table its display table, the verdicts, the fits, the paper's
    consistency checks and the findings; then the findings across tables."""
    parts = []
    for t in c.tables.values():
        parts += _table_markdown(t)
    if c.findings:
        parts += ["## Across tables", ""]
        parts += [f"- {f.text}" for f in c.findings]
        parts.append("")
    return "\n".join(parts)


def comparison_dict(c: Comparison) -> dict:
    """The comparison as a JSON-able record (``compare --out FILE.json``): per table its long rows (SI), fits (SI),
    verdicts, checks and findings (their sentences), and the findings across tables."""
    return {
        name: {
            "rows": json.loads(t.long.to_json(orient="records")),
            "fits": json.loads(t.fits.to_json(orient="records")) if t.fits is not None else [],
            "verdicts": json.loads(t.verdicts.to_json(orient="index")),
            "checks": [f.text for f in t.checks],
            "findings": [f.text for f in t.findings],
        }
        for name, t in c.tables.items()
    } | {"findings": [f.text for f in c.findings]}
