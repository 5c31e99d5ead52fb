"""``grid.nc`` of a grid sweep (xarray, netCDF): one dimension per swept parameter, every other column a
variable, the units of the manifest as attributes."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...core.config import MATERIAL_PATH
from ...core.params import field_info
from ...core.units import DIMENSIONS
from ...sweep.spec import SweepSpec
from .layout import OUTPUT_UNITS

__all__ = ["grid_netcdf", "netcdf_engine"]


def netcdf_engine() -> str | None:
    """The netCDF engine xarray can write with here (h5netcdf, else netCDF4), None without one."""
    import importlib.util

    if importlib.util.find_spec("h5netcdf") and importlib.util.find_spec("h5py"):
        return "h5netcdf"
    if importlib.util.find_spec("netCDF4"):
        return "netcdf4"
    return None


def grid_netcdf(spec: SweepSpec, summary) -> bytes | None:
    """The bytes of ``grid.nc`` for a grid sweep's summary (an Arrow table in sample order, C order of the
    grid): one dimension per swept parameter (coordinates SI; a material's density and friction as coordinates
    along its dimension), every output, derivative, sample, status and reason as variables. None when no netCDF
    engine is installed."""
    import xarray as xr

    engine = netcdf_engine()
    if engine is None:
        return None
    dims = list(spec.swept_paths)
    shape = spec.grid_shape()
    coords: dict[str, Any] = {}
    for p in spec.parameters:
        v = p.grid_values()
        coords[p.path] = (p.path, np.asarray(v, dtype=str) if p.categorical else np.asarray(v, dtype=float))
    if MATERIAL_PATH in dims:
        for path in spec.parameter_columns:
            if path not in dims:
                vals = [spec.materials[m][path] for m in spec.parameters[dims.index(MATERIAL_PATH)].values]
                coords[path] = (MATERIAL_PATH, np.asarray(vals, dtype=float))
    data = {}
    for name in [c for c in summary.column_names if c not in spec.parameter_columns]:
        col = summary.column(name).to_numpy(zero_copy_only=False)
        if name in ("status", "reason"):
            col = np.asarray(col, dtype=str)
        data[name] = (dims, col.reshape(shape))
    ds = xr.Dataset(data, coords=coords)
    for c in spec.numeric_columns:
        if c in ds:
            ds[c].attrs["units"] = DIMENSIONS[field_info(c)["dim"]][1] or "1"
    for o in spec.outputs:
        ds[o].attrs["units"] = OUTPUT_UNITS[o]
    ds.attrs.update({"sweep": spec.name, "model": spec.model, "spec_hash": spec.spec_hash, "producer": "pdm-sim sweep"})
    return bytes(ds.to_netcdf(engine=engine))
