"""Numbers for JSON: a non-finite value is "undefined" (``null``), never a number, and never ``NaN`` text that
strict JSON readers refuse. One rule for every ``--json`` output and results record (``json.dumps(...,
allow_nan=False)`` then proves it)."""

from __future__ import annotations

import math
from collections.abc import Mapping

__all__ = ["json_number", "json_safe"]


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
