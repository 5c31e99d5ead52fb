"""Reading a finished results folder (what ``pdm-sim report`` and ``pdm-sim compare`` see): every file is first
checked against the SHA-256 its run recorded."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ...core.errors import ConfigError
from .layout import MANIFEST
from .manifest import read_manifest
from .verify import finished_problem, layout_problem

__all__ = ["SweepFolder", "load_results", "read_folder", "read_table"]


def load_results(out: str | Path):
    """``DIR/summary.parquet`` of a finished sweep as a pandas DataFrame."""
    path = Path(out) / "summary.parquet"
    if not path.is_file():
        raise ConfigError("results", str(out), "has no summary.parquet (run or --resume the sweep first)")
    return read_table(path, "parquet")


def read_table(path: Path, kind: str):
    """A product table of a results folder as a DataFrame; a damaged or empty one is a one-line ConfigError."""
    import pandas as pd

    try:
        return pd.read_parquet(path) if kind == "parquet" else pd.read_csv(path)
    except Exception as e:  # pyarrow / pandas raise many types for a damaged file
        raise ConfigError(
            "results", str(path), f"does not read ({type(e).__name__}): damaged? rerun the sweep with --resume"
        ) from None


@dataclasses.dataclass(frozen=True)
class SweepFolder:
    """A finished results folder as the report and the comparison read it (every file checked against its SHA-256).

    ``manifest`` is the folder's own record (``manifest.json``: the spec as run, versions, chunk checksums);
    ``summary`` the per-combination table (pandas DataFrame, SI); the sensitivity products are DataFrames or None
    where the spec had no ``sensitivity:`` block (``sobol`` / ``morris``: whichever method it named);
    ``reference_file`` the copied reference table or None; ``sensitivity_complete`` False only when a
    sensitivity stage was asked for and did not finish."""

    path: Path
    manifest: Mapping[str, Any]
    summary: Any
    base_sensitivity: Any = None
    sobol: Any = None
    morris: Any = None
    paths: Any = None
    reference_file: Path | None = None
    sensitivity_complete: bool = True

    @property
    def indices(self) -> tuple[str | None, Any]:
        """(method, table) of the global indices: ("sobol", DataFrame), ("morris", DataFrame) or (None, None)."""
        if self.morris is not None:
            return "morris", self.morris
        if self.sobol is not None:
            return "sobol", self.sobol
        return None, None


def read_folder(results: str | Path) -> SweepFolder:
    """Everything a report or a comparison reads from a finished results folder, without the spec's files
    (:class:`SweepFolder`). Every file is first checked against the SHA-256 the run recorded: an edited or damaged
    one is a one-line :class:`ConfigError` with the way out (``--resume`` rebuilds it)."""
    results = Path(results)
    if not results.is_dir():
        raise ConfigError("results", str(results), "is not a folder")
    man = read_manifest(results / MANIFEST)
    if man is None:
        raise ConfigError("results", str(results), "is not a pdm-sim results folder (no manifest.json)")
    if man.get("status") != "complete" or not (results / "summary.parquet").is_file():
        raise ConfigError("results", str(results), "holds an unfinished run: finish it with --resume before a report")
    problem = layout_problem(man) or finished_problem(results, man)[0]
    if problem is not None:
        raise ConfigError("results", str(results), f"{problem}: rerun its sweep with --resume to rebuild it")
    files = man.get("files") or {}
    tables = {
        name: read_table(results / f"{name}.csv", "csv")
        for name in ("base_sensitivity", "sobol", "morris")
        if (results / f"{name}.csv").is_file()
    }
    if (results / "paths.parquet").is_file():
        tables["paths"] = read_table(results / "paths.parquet", "parquet")
    ref = results / files.get("reference", "reference.csv")
    info = man.get("sensitivity_results") or {}
    return SweepFolder(
        path=results,
        manifest=man,
        summary=read_table(results / "summary.parquet", "parquet"),
        reference_file=ref if ref.is_file() else None,
        sensitivity_complete=bool(info.get("complete")) or not man.get("sensitivity"),
        **tables,
    )
