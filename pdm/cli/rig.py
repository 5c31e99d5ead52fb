"""``pdm-sim rig sheet RIG.yaml --out targets.pdf|png``: the rig's markers at true scale on A4 (docs/tracking.md)."""

from __future__ import annotations

from .common import check_output_path

__all__ = ["register"]


def register(sub):
    p = sub.add_parser("rig", help="the tracking rig: print its markers at true scale (rig sheet)")
    rs = p.add_subparsers(dest="rig_command", required=True)
    s = rs.add_parser("sheet", help="the markers and targets at true scale on A4 with a scale bar")
    s.add_argument("rig", help="rig file (e.g. rigs/basic.yaml)")
    s.add_argument("--out", required=True, metavar="FILE.pdf|png")
    s.add_argument("--overwrite", action="store_true", help="replace a file pdm-sim did not write")
    s.set_defaults(func=cmd_sheet)


def cmd_sheet(args) -> int:
    from ..io.files import atomic_write
    from ..io.rig import load_rig
    from ..report.sheet import rig_sheet

    check_output_path(args.out, (".pdf", ".png"), "--out", args.overwrite)
    rig = load_rig(args.rig)
    atomic_write(args.out, rig_sheet(rig, "pdf" if args.out.lower().endswith(".pdf") else "png"))
    print(f"wrote {args.out}")
    return 0
