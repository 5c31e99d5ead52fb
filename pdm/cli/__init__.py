"""``pdm-sim``: the command line, a thin layer of argparse over the Python API.

One module per subcommand (``run``, ``sweep``, ``sensitivity``/``report``, ``compare``, ``fit``, ``design``,
``examples``, ``track``, ``rig``), each with ``register(subparsers)``. This package is the only place that makes the process-wide JAX
settings (:func:`pdm.setup_jax`). Bad input -> one line on stderr (field, value, rule), exit code 2, nothing
written; stdout carries the result only.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..core.errors import ConfigError, UsageError, one_line
from ..core.version import __version__
from . import compare, design, examples, fit, report, rig, run, sensitivity, sweep, tolerance, track

__all__ = ["build_parser", "main"]

_COMMANDS = (run, sweep, sensitivity, tolerance, report, compare, fit, design, examples, track, rig)


class _Parser(argparse.ArgumentParser):
    """argparse with errors as one line (``pdm-sim: error: ...``, exit 2) instead of a usage block."""

    def error(self, message):
        print(f"{self.prog}: error: {one_line(message)}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pdm-sim", description="Passive dynamic manipulation of a two-wheel object on an incline, simulated."
    )

    parser.add_argument("--version", action="version", version=f"pdm-sim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for mod in _COMMANDS:
        mod.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ConfigError, UsageError) as e:
        print(f"pdm-sim: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pdm-sim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (| head): not an error of ours
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as e:  # the disk said no where no reader or writer named the file (io.files.WriteError does)
        where = f"{e.filename}: " if e.filename else ""
        print(f"pdm-sim: error: {one_line(where + (e.strerror or str(e)))}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
