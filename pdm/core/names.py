"""Fuzzy name suggestions for error messages (one implementation: difflib)."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["check_choice", "did_you_mean"]


def did_you_mean(word, valid: Iterable[str], n: int = 1) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``valid`` to ``word`` (up to ``n`` names), or ``''``."""
    # the word itself is never suggested: "'parameters' (did you mean 'parameters'?)" misleads where the name is
    # right but not allowed in that place
    near = difflib.get_close_matches(
        str(word)[:200], sorted(str(v) for v in valid if str(v) != str(word)), n=n, cutoff=0.5
    )
    return f" (did you mean {', '.join(repr(x) for x in near)}?)" if near else ""


def check_choice(field: str, value, choices) -> str:
    """``value`` if it is one of ``choices``; else a one-line ConfigError naming ``field``, the value, the choices
    and the closest of them (the one message for every closed set of names a spec or config offers)."""
    from .errors import ConfigError

    if value in choices:
        return value
    raise ConfigError(field, value, f"must be one of {', '.join(choices)}{did_you_mean(str(value), choices)}")
