"""The sensitivity run's drawn paths (``paths.parquet``, SI from :func:`pdm.analysis.sensitivity.path_table`) in
the paper's units for the paths figure: ``x_mm``, ``y_mm``, ``heading_deg``, ``R_mm`` through
:data:`pdm.core.units.DISPLAY`."""

from __future__ import annotations

from typing import Any

from ..core.units import display

__all__ = ["PATH_DISPLAY", "paths_in_display_units"]

#: SI column of ``paths.parquet`` -> (display column, dimension).
PATH_DISPLAY = {
    "x": ("x_mm", "length"),
    "y": ("y_mm", "length"),
    "heading": ("heading_deg", "angle"),
    "R": ("R_mm", "length"),
}


def paths_in_display_units(paths) -> Any:
    """``paths`` (a DataFrame with the SI columns of :data:`PATH_DISPLAY`) with those columns replaced by their
    display columns (mm, deg), in place of each. A folder written before the paths were SI already holds the
    display columns: it is returned as it is."""
    if "x_mm" in paths:
        return paths
    return paths.rename(columns={c: d for c, (d, _) in PATH_DISPLAY.items()}).assign(
        **{d: display(paths[c], dim) for c, (d, dim) in PATH_DISPLAY.items() if c in paths}
    )
