"""Fuzzy name suggestions for error messages (one implementation: difflib)."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["did_you_mean"]


def did_you_mean(word, valid: Iterable[str], n: int = 1) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``valid`` to ``word`` (up to ``n`` names), or ``''``."""
    # the word itself is never suggested: "'parameters' (did you mean 'parameters'?)" misleads where the name is
    # right but not allowed in that place
    near = difflib.get_close_matches(
        str(word)[:200], sorted(str(v) for v in valid if str(v) != str(word)), n=n, cutoff=0.5
    )
    return f" (did you mean {', '.join(repr(x) for x in near)}?)" if near else ""
