"""The results store: the only reader and writer of a results folder (chunks, manifest, summary, grid.nc and the
sensitivity products), and the keeper of its safety rules.

Layout of ``DIR``: ``manifest.json`` (written first: it marks the folder as the tool's own, and records the spec,
its hash, versions and a SHA-256 per finished chunk), ``chunks/chunk-NNNNNN.parquet`` (the truth: one atomic file
per finished chunk, with Parquet page checksums), ``summary.parquet`` / ``summary.csv`` (every row in sample order,
assembled from the chunks the same way after an uninterrupted run and after any number of ``kill -9`` +
``--resume``), ``grid.nc`` (grid sweeps), and the sensitivity products (``base_sensitivity.csv``,
``sobol.csv``/``morris.csv``, ``paths.parquet``), plus copies of what the report needs (``spec.yaml`` as run,
``reference.csv``) so that editing or deleting the spec later changes nothing.

Safety: the folder must be new, empty, or the tool's own (a manifest of this format); anything else is refused
unless ``overwrite`` -- and even then no file the tool did not make is deleted. A lock file
(``.pdm-sim.lock``, :mod:`filelock`) refuses a second writer at once. On resume every chunk is verified (its
manifest SHA-256 -- a chunk the manifest does not vouch for is recomputed --, page checksums, schema, sample range,
parameter values and spec hash) and a bad one is recomputed with a message, never used.

The modules: :mod:`~pdm.io.store.layout` (file names, output units, shared helpers), :mod:`~pdm.io.store.manifest`
(the manifest: made, checked, compared), :mod:`~pdm.io.store.arrow` (a chunk as an Arrow table, its Parquet
bytes), :mod:`~pdm.io.store.verify` (what is wrong with a folder or a chunk, before anything is trusted),
:mod:`~pdm.io.store.folder` (:class:`ResultsStore`: opening under the safety rules, every write),
:mod:`~pdm.io.store.sink` (the summary streamed in sample order), :mod:`~pdm.io.store.grid` (``grid.nc``) and
:mod:`~pdm.io.store.readers` (a finished folder read back). Every name is re-exported here:
``from pdm.io.store import ResultsStore`` keeps working.
"""

from .arrow import ChunkResult, chunk_table, parquet_bytes
from .folder import Opened, ResultsStore
from .grid import grid_netcdf, netcdf_engine
from .layout import (
    COPIES,
    KEEP_IN_MEMORY_ROWS,
    LOCK,
    MANIFEST,
    OUTPUT_UNITS,
    OWN_FILES,
    SENSITIVITY_FILES,
    SUMMARIES,
    chunk_path,
    free_space,
    versions,
)
from .manifest import MANIFEST_FIELDS, REQUIRED_FIELDS, STATUSES, check_manifest, new_manifest, spec_differences
from .readers import SweepFolder, load_results, read_folder
from .sink import Sink

_netcdf_engine = netcdf_engine  # the name tests/test_sensitivity_report.py imports (before the split)

__all__ = [
    "COPIES",
    "KEEP_IN_MEMORY_ROWS",
    "LOCK",
    "MANIFEST",
    "MANIFEST_FIELDS",
    "OUTPUT_UNITS",
    "OWN_FILES",
    "REQUIRED_FIELDS",
    "SENSITIVITY_FILES",
    "STATUSES",
    "SUMMARIES",
    "ChunkResult",
    "Opened",
    "ResultsStore",
    "Sink",
    "SweepFolder",
    "check_manifest",
    "chunk_path",
    "chunk_table",
    "free_space",
    "grid_netcdf",
    "load_results",
    "netcdf_engine",
    "new_manifest",
    "parquet_bytes",
    "read_folder",
    "spec_differences",
    "versions",
]
