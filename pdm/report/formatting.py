"""How the report writes numbers, units and names: :func:`fmt` (a table's number), :func:`ratio_unit` (a
derivative's unit), the display unit of a parameter or an output (:func:`param_display`, :func:`output_display`,
both from the one table :data:`pdm.core.units.DISPLAY`) and the axis labels built from them.

Every page of :mod:`pdm.report` (the sweep report, the tolerance report) writes its numbers through these, so that
a value in mm or deg reads the same in a table, a finding and a figure."""

from __future__ import annotations

import html
import math

from ..core.metrics import OUTPUT_DIMENSIONS
from ..core.params import field_info
from ..core.units import display_unit

__all__ = ["SHOW", "fmt", "output_display", "output_label", "param_display", "param_label", "ratio_unit"]

#: Outputs shown in the report, in this order, with their labels (dimensions: core.metrics.OUTPUT_DIMENSIONS).
SHOW = {
    "t_quarter": "t_quarter (time to turn by 90 deg)",
    "R_max": "R_max (largest distance from P)",
    "d_max": "d_max (deviation from the eq. (7) circle)",
    "R": "R (eq. 7)",
    "slip_margin": "slip margin (mu_static - mu_required)",
    "mu_required_max": "mu_required_max",
    "a0": "a0 (initial acceleration)",
    "d_max_half_turn": "d_max over the first half turn",
}


def _param_dim(path: str) -> str:
    try:
        return field_info(path).get("dim", "dimensionless")
    except KeyError:
        return "dimensionless"


def param_display(path: str) -> tuple[str, float]:
    """(unit, factor SI -> display) of the parameter at dotted ``path`` in the paper's units (``'mm'``, 1e3 for a
    length); ``('', 1.0)`` for a dimensionless or unknown one."""
    return display_unit(_param_dim(path))


def output_display(o: str) -> tuple[str, float]:
    """(unit, factor SI -> display) of the output ``o`` (its dimension in core.metrics.OUTPUT_DIMENSIONS)."""
    return display_unit(OUTPUT_DIMENSIONS.get(o, "dimensionless"))


def param_label(path: str) -> str:
    """``'platform.slope [deg]'``: an axis label of a parameter."""
    unit, _ = param_display(path)
    return f"{path} [{unit}]" if unit else path


def output_label(o: str) -> str:
    """``'R_max (largest distance from P) [mm]'``: an axis label of an output (its :data:`SHOW` name)."""
    unit, _ = output_display(o)
    name = SHOW.get(o, o)
    return f"{name} [{unit}]" if unit else name


def fmt(v, digits: int = 4, scale: float = 1.0) -> str:
    """A number for a table: ``digits`` significant figures in plain notation with thousands separators
    (``1,560``, ``3.337``, ``0.0123``), scientific only below 1e-4 or from 1e9 on; '' for NaN, 'inf' kept,
    round-off noise as 0, trailing zeros dropped (as ``%g`` does)."""
    try:
        v = float(v)
    except (TypeError, ValueError):
        return html.escape(str(v))
    if math.isnan(v):
        return ""
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if abs(v) < 1e-12 * max(1.0, abs(scale)):
        return "0"
    if not 1e-4 <= abs(v) < 1e9:
        return f"{v:.{digits}g}"
    decimals = digits - 1 - math.floor(math.log10(abs(float(f"{v:.{digits}g}"))))
    if decimals <= 0:
        return f"{round(v, decimals):,.0f}"
    text = f"{v:,.{decimals}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def ratio_unit(num: str, den: str) -> str:
    """The unit of a derivative d(num)/d(den), readable: ``mm/deg``, ``mm/(kg/m^3)``, ``s`` per dimensionless is
    ``s``, dimensionless per dimensionless ``''`` (dimensionless), ``1/deg``, ``(mm/s)/mm``."""
    num, den = num or "", den or ""
    if not den:
        return num
    if any(c in den for c in "/*^ "):
        den = f"({den})"
    if not num:
        return f"1/{den}"
    if any(c in num for c in "/ "):
        num = f"({num})"
    return f"{num}/{den}"
