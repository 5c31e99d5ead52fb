"""The two kinds of bad input, both printed by the CLI as one line and exit code 2.

* :class:`ConfigError` -- a value in a config, spec, data file or ``--set`` breaks a rule: ``str(err)`` names the
  field, the value (quoted briefly: a 3M-element list is not printed whole) and the rule;
* :class:`UsageError` -- a command-line combination that cannot work (a missing argument, a folder that is not the
  tool's, ...).

Failures *inside* a batch are never exceptions: they are data (``status``/``flags`` of :class:`pdm.Metrics`).
"""

from __future__ import annotations

import reprlib

__all__ = ["ConfigError", "UsageError", "brief"]

_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6
_REPR.maxlevel = 3
_REPR.fillvalue = "..."


def brief(value) -> str:
    """A short repr of ``value`` for an error message (reprlib: bounded in length and depth, never the whole of
    a huge or deeply nested value)."""
    return _REPR.repr(value)


def one_line(text: str) -> str:
    """``text`` with every non-printable character (newlines included) escaped: a key or a folder name from the
    user cannot break an error message into several lines."""
    text = str(text)
    return text if text.isprintable() else "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class ConfigError(ValueError):
    """Bad input. ``str(err)`` is one line naming the field, the value and the rule it breaks."""

    def __init__(self, field: str, value, rule: str):
        self.field, self.value, self.rule = field, value, rule
        field_s = field if len(str(field)) <= 120 else str(field)[:117] + "..."
        super().__init__(one_line(f"{field_s}: {brief(value)}: {rule}"))


class UsageError(Exception):
    """A bad command-line combination found after parsing (exit 2)."""

    def __init__(self, message: str = ""):
        super().__init__(one_line(message))
