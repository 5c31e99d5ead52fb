"""Numbers for JSON: a non-finite value is "undefined" (``null``), never a number, and never ``NaN`` text that
strict JSON readers refuse. One rule for every ``--json`` output and results record (``json.dumps(...,
allow_nan=False)`` then proves it)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping

import numpy as np

__all__ = ["fingerprint", "json_number", "json_safe"]


def json_number(v) -> float | None:
    """``float(v)``, or None where it is NaN or infinite (a Python, NumPy or 0-d JAX scalar)."""
    v = float(v)
    return v if math.isfinite(v) else None


def json_safe(x):
    """``x`` with every number made JSON-safe, recursively: mappings (keys as strings), lists and tuples; bools,
    strings and None as they are; integers (also NumPy's) stay integers; other numbers through
    :func:`json_number`; anything else as its ``str``."""
    if isinstance(x, Mapping):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_safe(v) for v in x]
    if isinstance(x, bool | str) or x is None:
        return x
    if isinstance(x, int) or getattr(getattr(x, "dtype", None), "kind", "") in ("i", "u"):
        return int(x)
    try:
        return json_number(x)
    except (TypeError, ValueError):
        return str(x)


def _canonical(x):
    """A JSON-able form of a run's inputs: dataclasses and NamedTuples by field, arrays (NumPy or JAX) by the
    SHA-256 of their bytes with shape and dtype, mappings sorted by key."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _canonical(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, tuple) and hasattr(x, "_fields"):
        return {k: _canonical(v) for k, v in zip(x._fields, x)}
    if isinstance(x, Mapping):
        return {str(k): _canonical(v) for k, v in sorted(x.items(), key=lambda kv: str(kv[0]))}
    if isinstance(x, list | tuple):
        return [_canonical(v) for v in x]
    if callable(x):  # a function's repr holds its address: name it instead, the same in every process
        return f"{getattr(x, '__module__', '')}.{getattr(x, '__qualname__', type(x).__qualname__)}"
    if hasattr(x, "__array__") and not isinstance(x, bool | int | float | str):
        a = np.ascontiguousarray(np.asarray(x))
        return {"sha256": hashlib.sha256(a.tobytes()).hexdigest(), "shape": list(a.shape), "dtype": str(a.dtype)}
    return x


def fingerprint(obj) -> str:
    """SHA-256 (hex) of everything in ``obj`` (a problem, a spec: dataclasses, NamedTuples, mappings, arrays):
    equal for equal inputs, so an output folder can tell its own run's results from another's."""
    return hashlib.sha256(json.dumps(_canonical(obj), sort_keys=True, default=str).encode()).hexdigest()
