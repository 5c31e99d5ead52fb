"""``pdm-sim``: the command line, a thin layer of argparse over the Python API.

One module per subcommand (``run``, ``sweep``, ``sensitivity``/``report``, ``compare``, ``fit``, ``design``,
``plan``, ``examples``, ``tolerance``, ``track``, ``rig``), each with ``register(subparsers)``, listed in :data:`COMMANDS` and imported only when used. This package is the only place that makes the process-wide JAX
settings (:func:`pdm.setup_jax`). Bad input -> one line on stderr (field, value, rule), exit code 2, nothing
written; stdout carries the result only.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys

from ..core.errors import ConfigError, UsageError, one_line
from ..core.version import __version__

__all__ = ["COMMANDS", "build_parser", "main"]

#: The subcommands, in the order ``--help`` lists them: name -> (module under pdm.cli, one-line help). A module has
#: ``register(subparsers)``. Adding a subcommand is one line here; its module is imported only when that command
#: is used, so ``pdm-sim --help`` and an argument error never load JAX, MuJoCo, pandas or matplotlib.
COMMANDS = {
    "run": ("run", "simulate one object (paper model, rolling model, twin or penalty model)"),
    "sweep": ("sweep", "run a parameter sweep from a YAML spec (chunked, resumable, Dask-ready)"),
    "sensitivity": ("sensitivity", "a sweep plus its local (AD) and global (Sobol/Morris) sensitivity"),
    "report": ("report", "an HTML report (figures embedded) of a results folder"),
    "compare": ("compare", "the paper's Tables 1-3 beside the paper model, the rolling model and the twin"),
    "fit": ("fit", "fit model parameters to tracked trajectories or summary tables"),
    "design": ("design", "inverse design: parameters whose motion meets targets"),
    "plan": ("plan", "plan a move from one configuration to another (rest or stop), checked in the twin"),
    "tolerance": (
        "tolerance",
        "Monte Carlo + delta method under fabrication tolerances: bands, yield, ranking (resumable)",
    ),
    "track": ("track", "track a video of a run (ArUco rig) into a tracked-run CSV for pdm-sim fit"),
    "rig": ("rig", "the tracking rig: print its markers at true scale (rig sheet)"),
    "examples": ("examples", "list the shipped configs and sweep specs, or copy them into a folder"),
}


class _Parser(argparse.ArgumentParser):
    """argparse with errors as one line (``pdm-sim: error: ...``, exit 2) instead of a usage block."""

    def error(self, message):
        print(f"{self.prog}: error: {one_line(message)}", file=sys.stderr)
        raise SystemExit(2)


def _chosen(argv) -> str | None:
    """The subcommand named on the command line (the first word that is not an option), if it is one of ours."""
    for a in argv:
        if not a.startswith("-"):
            return a if a in COMMANDS else None
    return None


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The parser; with ``argv`` only the named subcommand's module is imported and registered in full (the others
    appear in ``--help`` by name and help line); without, every subcommand is registered."""
    parser = _Parser(
        prog="pdm-sim", description="Passive dynamic manipulation of a two-wheel object on an incline, simulated."
    )

    parser.add_argument("--version", action="version", version=f"pdm-sim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    chosen = _chosen(argv) if argv is not None else None
    for name, (module, help_line) in COMMANDS.items():
        if argv is None or name == chosen:
            importlib.import_module(f".{module}", __name__).register(sub)
        else:
            sub.add_parser(name, help=help_line, add_help=False)
    return parser


@contextlib.contextmanager
def _native_writes_to_stderr():
    """While a command runs, file descriptor 1 points at stderr and Python's ``sys.stdout`` at a private copy of
    the real stdout: a message a native library writes straight to fd 1 (XLA, MuJoCo, a GL driver; subprocesses
    inherit it too) lands on stderr, and stdout carries the result only. Only for a real process whose
    ``sys.stdout`` is the interpreter's own (a test's capture, a caller's redirect are left as they are)."""
    out = sys.stdout
    try:
        fd = out.fileno() if out is not None and out is sys.__stdout__ else None
        err = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real descriptors (an embedded interpreter)
        fd = None
    if fd is None:
        yield
        return
    out.flush()
    saved = os.dup(fd)
    os.dup2(err, fd)
    sys.stdout = open(saved, "w", encoding=out.encoding, errors=out.errors, closefd=False, buffering=1)
    try:
        yield
    finally:
        with contextlib.suppress(OSError, ValueError):  # a reader of stdout that went away (| head)
            sys.stdout.flush()
        sys.stdout = out
        os.dup2(saved, fd)
        os.close(saved)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(argv).parse_args(argv)
    try:
        with _native_writes_to_stderr():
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
