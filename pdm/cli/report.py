"""``pdm-sim report``: the self-contained HTML report of a results folder."""

from __future__ import annotations

from .common import start_jax

__all__ = ["register"]


def register(sub):
    r = sub.add_parser("report", help="an HTML report (figures embedded) of a results folder")
    r.add_argument("results", help="results folder of pdm-sim sweep / sensitivity")
    r.add_argument("--out", help="HTML file (default RESULTS/report.html); PNG figures are written beside it")
    r.add_argument("--overwrite", action="store_true", help="replace files of the same names pdm-sim did not write")
    r.set_defaults(func=cmd_report)


def cmd_report(args) -> int:
    from ..report.html import write_report

    start_jax()
    path = write_report(args.results, args.out, overwrite=args.overwrite)
    print(f"wrote {path}")
    return 0
