"""A chunk as an Arrow table (the schema of every chunk file and of the summary): sample, parameters (SI),
outputs, extra columns, status, reason; and the Parquet bytes the store writes (page checksums on)."""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from ...core.config import MATERIAL_PATH
from ...core.flags import Status
from ...core.metrics import STATUS, describe_flags
from ...sweep.spec import SweepSpec

__all__ = ["ChunkResult", "chunk_table", "parquet_bytes"]


class ChunkResult(NamedTuple):
    """What the evaluation of one chunk of n rows hands the store (:func:`chunk_table`; picklable, so a Dask
    worker returns it too): ``metrics`` every metric of :data:`pdm.core.metrics.METRIC_NAMES` -> (n,) array (SI;
    ``status`` codes and ``flags`` bitmasks as integers); ``errors`` None, or an (n,) object array holding None or
    the one-line message of each row that could not be evaluated (those rows become 'failed'); ``extra`` the
    extra columns, name -> (n,) float array (the derivative columns), or None."""

    metrics: Mapping[str, np.ndarray]
    errors: np.ndarray | None = None
    extra: Mapping[str, np.ndarray] | None = None


def chunk_table(spec: SweepSpec, cols: Mapping[str, np.ndarray], start: int, stop: int, res: ChunkResult):
    """Rows [start, stop) as an Arrow table: sample, parameters (SI, ``cols`` the whole sample table), outputs,
    extra columns, status, reason; ``res`` the rows' results."""
    import pyarrow as pa

    data: dict[str, Any] = {"sample": pa.array(np.arange(start, stop, dtype=np.int64))}
    for c in spec.parameter_columns:
        v = cols[c][start:stop]
        data[c] = pa.array(
            v.tolist() if c == MATERIAL_PATH else np.asarray(v, dtype=float),
            pa.string() if c == MATERIAL_PATH else pa.float64(),
        )
    for o in spec.outputs:
        v = np.asarray(res.metrics[o])
        if o in ("slips", "window_limited"):
            data[o] = pa.array(v.astype(bool))
        elif o == "flags":
            data[o] = pa.array(v.astype(np.int64))
        else:
            data[o] = pa.array(v.astype(np.float64))
    for k, v in (res.extra or {}).items():
        data[k] = pa.array(np.asarray(v, dtype=np.float64))
    codes = np.asarray(res.metrics["status"]).astype(np.int64)
    flags = np.asarray(res.metrics["flags"]).astype(np.int64)
    uniq, inv = np.unique(flags, return_inverse=True)
    reasons = [describe_flags(int(f)) for f in uniq]
    inv = inv.reshape(-1).astype(np.int32)
    errors = res.errors
    failed = None if errors is None else np.array([e is not None for e in errors], bool)
    if failed is not None and failed.any():
        codes = np.where(failed, Status.FAILED, codes)
        for i in np.flatnonzero(failed):  # one dictionary entry per distinct failure message
            if errors[i] not in reasons:
                reasons.append(errors[i])
            inv[i] = reasons.index(errors[i])
    data["status"] = pa.DictionaryArray.from_arrays(pa.array(codes.astype(np.int32)), pa.array(list(STATUS))).cast(
        pa.string()
    )
    data["reason"] = pa.DictionaryArray.from_arrays(pa.array(inv), pa.array(reasons, pa.string())).cast(pa.string())
    return pa.table(data).replace_schema_metadata({"pdm.spec_hash": spec.spec_hash})


def parquet_bytes(table, compression="none") -> bytes:
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(
        table,
        buf,
        compression=compression,
        use_dictionary=[c for c in ("status", "reason", MATERIAL_PATH) if c in table.column_names],
        write_page_checksum=True,
    )
    return buf.getvalue()
