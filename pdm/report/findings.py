"""The sweep report's plain-language findings (:func:`findings`), each computed from the folder's files: the
status counts, the window-limited rows, the base point's strongest drivers as the output's actual change over each
parameter's comparable range (end points evaluated, never derivative x range), each swept parameter's change over
its swept range, and the global indices (or why they are withheld)."""

from __future__ import annotations

import numpy as np

from ..analysis.sensitivity import MAX_IMPUTED_FRACTION, WINDOW_OUTPUTS
from ..core.metrics import WINDOW_TOL
from .formatting import fmt, output_display, param_display
from .products import has_ends, imputed, note, range_text, sobol_reported

__all__ = ["effect_findings", "findings"]


def findings(df, base, sob, method, outputs) -> list[str]:
    """Plain-language statements, each computed from the results files: the summary ``df``, the base-point table
    ``base`` and the global indices ``sob`` of ``method`` (either may be None), about ``outputs``."""
    out = _status_findings(df)
    if base is not None and len(base) and has_ends(base):
        out += effect_findings(base, outputs)
    if sob is not None and len(sob):
        out += _index_findings(sob, method, outputs)
    return out


def _status_findings(df) -> list[str]:
    """How many rows have each status, and how many do not cover a half turn within the window."""
    out = []
    n = len(df)
    if "status" in df:
        counts = df["status"].value_counts()
        out.append(
            "Status of the combinations: "
            + ", ".join(f"{k} {v:,d} ({v / n * 100:.1f}%)" for k, v in counts.items())
            + "."
        )
    if "window_limited" in df:
        k = int(df["window_limited"].astype(bool).sum())
        if k:
            out.append(
                f"{k:,d} of {n:,d} rows do not cover a half turn within simulation.duration: their R_max and d_max "
                f"reach less than {100 * (1 - WINDOW_TOL):.0f}% of the half-turn deviation, so they describe the "
                "window, not the path. They are left out of the R_max/d_max maps (dotted) and statements."
            )
        else:
            out.append("Every row covers its first half turn within simulation.duration (R_max, d_max saturated).")
    return out


def _index_findings(sob, method, outputs) -> list[str]:
    """The outputs whose global indices are withheld (too much imputed) and, for Sobol, each reported output's
    strongest parameter."""
    out = []
    reported, over = sobol_reported(sob)
    if over:
        n_runs = int(sob["n_model_runs"].iloc[0])
        parts = [f"{o} ({f * 100:.0f} % of {n_runs:,d})" for o, f in over.items()]
        window = any(o in WINDOW_OUTPUTS for o in over)
        out.append(
            f"Global ({method}) indices not reported for " + ", ".join(parts) + ": that share of the design "
            "points was window-limited, invalid or not finite and would have been replaced by the mean, above "
            f"the {MAX_IMPUTED_FRACTION * 100:g} % this report accepts -- the indices would describe the "
            "imputation, not the model. "
            + (
                "To get them, narrow the ranges to where the run covers a half turn (away from the small slopes "
                "and large small-wheel radii of the window-limited region) or lengthen simulation.duration."
                if window
                else "To get them, narrow the ranges to where every run is valid and finite."
            )
        )
    frac = imputed(reported)
    if method == "sobol":
        for o in [o for o in dict.fromkeys(reported["output"]) if o in outputs]:
            s = reported[reported["output"] == o].sort_values("ST", ascending=False)
            r = s.iloc[0]
            out.append(
                f"Over the sweep's ranges, {r.parameter} explains {r.S1 * 100:.0f}% of the variance of {o} alone "
                f"({r.ST * 100:.0f}% with interactions; imputed {frac[o] * 100:.1f} % of "
                f"{int(r.n_model_runs):,d} runs)."
            )
    return out


def effect_findings(base, outputs) -> list[str]:
    """The base point's strongest drivers of each output, as the output's actual change over each parameter's
    comparable range (end points evaluated), and each swept parameter's change over its swept range."""
    out = _outside_findings(base) if "swept_low" in base else []
    for o in outputs:
        b = base[base["output"] == o].copy()
        if not len(b):
            continue
        out += _driver_findings(b, o)
        if "swept_effect" in b:
            out += _swept_findings(b, o)
    return out


def _outside_findings(base) -> list[str]:
    """A statement for each parameter whose base value lies outside its swept range."""
    out = []
    first = base.drop_duplicates("parameter")
    outside = first[(first["value"] < first["swept_low"]) | (first["value"] > first["swept_high"])]
    for r in outside.itertuples():
        up, fp = param_display(r.parameter)
        out.append(
            f"The base point (the spec's base config) lies outside the swept range of {r.parameter}: "
            f"{fmt(r.value * fp, 4)} {up} against {fmt(r.swept_low * fp, 3)} to {fmt(r.swept_high * fp, 3)} "
            f"{up}; the base-point statements below are about that point.".replace("  ", " ").replace(" ;", ";")
        )
    return out


def _driver_findings(b, o: str) -> list[str]:
    """The three parameters that change output ``o`` most over their comparable ranges (rows ``b`` of the base
    table for ``o``), and those whose change cannot be stated (a note)."""
    out = []
    unit, f = output_display(o)
    y0 = float(b["y_base"].iloc[0]) * f
    ok = b[np.isfinite(b["range_effect"].astype(float))].copy()
    ok["abs"] = ok["range_effect"].abs()
    top = ok[ok["abs"] > 0].sort_values("abs", ascending=False).head(3)
    parts = [
        f"{r.parameter} ({fmt(r.y_low * f, 4)} to {fmt(r.y_high * f, 4)} {unit} over {range_text(r)}, "
        f"{r.range_source})".replace(" ,", ",").replace("  ", " ")
        for r in top.itertuples()
    ]
    if parts:
        out.append(
            f"At the base point ({o} = {fmt(y0, 4)} {unit}), {o} changes most with ".replace(" )", ")")
            + "; ".join(parts)
            + "."
        )
    notes = b[[bool(note(v)) for v in b["range_note"]]] if "range_note" in b else b.iloc[:0]
    if len(notes):
        out.append(
            f"Not ranked for {o}: "
            + ", ".join(f"{r.parameter} ({r.range_note} of {range_text(r)})" for r in notes.itertuples())
            + "; within simulation.duration its change there cannot be stated."
        )
    return out


def _swept_findings(b, o: str) -> list[str]:
    """Each swept parameter's change of output ``o`` across its whole swept range, other parameters at the base."""
    out = []
    unit, f = output_display(o)
    for r in b[np.isfinite(b["swept_low"].astype(float))].itertuples():
        if not note(r.swept_note) and abs(r.swept_effect) <= 1e-12 * max(abs(r.swept_y_low), 1e-300):
            continue  # the output does not depend on it (mu_static and t_quarter): nothing to state
        up, fp = param_display(r.parameter)
        rng = f"{fmt(r.swept_low * fp, 3)} to {fmt(r.swept_high * fp, 3)} {up}".strip()
        if note(r.swept_note):
            out.append(
                f"Across its swept range ({rng}), other parameters at the base, the change of {o} with "
                f"{r.parameter} cannot be stated: {note(r.swept_note)}."
            )
        else:
            out.append(
                f"Across its swept range, other parameters at the base, {r.parameter} takes {o} from "
                f"{fmt(r.swept_y_low * f, 4)} {unit} at {fmt(r.swept_low * fp, 3)} {up} to "
                f"{fmt(r.swept_y_high * f, 4)} {unit} at {fmt(r.swept_high * fp, 3)} {up} "
                f"({fmt(r.swept_effect * f, 3)} {unit}).".replace("  ", " ").replace(" )", ")")
            )
    return out
