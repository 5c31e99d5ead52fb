"""Reading the sensitivity products of a results folder the way every section of the page needs them: the
base-point table (``base_sensitivity.csv``: its end-point columns, note cells, comparable ranges) and the global
indices (``sobol.csv`` / ``morris.csv``: the imputed fraction of each output, which outputs are reported).

These are tables written by :mod:`pdm.analysis.sensitivity` through the results store; their columns are the
folder's file format (old folders lack some of them, hence the checks)."""

from __future__ import annotations

from ..analysis.sensitivity import MAX_IMPUTED_FRACTION
from .formatting import fmt, param_display

__all__ = ["has_ends", "imputed", "note", "range_text", "sobol_reported"]


def note(v) -> str:
    """A note column's text ('' for an empty cell, which a CSV round trip turns into NaN)."""
    return v if isinstance(v, str) else ""


def range_text(r) -> str:
    """'2.43-2.97 deg' : a base-table row's comparable range in display units."""
    up, fp = param_display(r.parameter)
    return f"{fmt(r.range_low * fp, 3)}-{fmt(r.range_high * fp, 3)} {up}".strip()


def has_ends(base) -> bool:
    """Whether a base-sensitivity table has the end-point evaluations (folders made since issue 22)."""
    return {"y_low", "y_high", "y_base"} <= set(base)


def imputed(sob) -> dict:
    """{output: fraction of its design points replaced by the mean} (folders made before the column existed:
    n_replaced / n_model_runs)."""
    out = {}
    for o, s in sob.groupby("output", sort=False):
        if "imputed_fraction" in s:
            out[o] = float(s["imputed_fraction"].iloc[0])
        else:
            out[o] = float(s["n_replaced"].iloc[0]) / float(s["n_model_runs"].iloc[0])
    return out


def sobol_reported(sob):
    """(the rows of outputs whose indices are reported, {output: imputed fraction} of those that are not): an
    output with more than MAX_IMPUTED_FRACTION of its design points replaced by the mean is not reported."""
    frac = imputed(sob)
    over = {o: f for o, f in frac.items() if f > MAX_IMPUTED_FRACTION}
    return sob[~sob["output"].isin(list(over))], over
