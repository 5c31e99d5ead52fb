"""``pdm-sim compare``: the paper's Tables 1-3 beside the paper model, the rolling model and the twin."""

from __future__ import annotations

import json

from ..core.errors import UsageError
from .common import check_output_path, start_jax

__all__ = ["register"]


def register(sub):
    p = sub.add_parser(
        "compare",
        help="the paper's Tables 1-3 beside the paper model, the rolling model and the twin",
        description="Compare the paper's tables (MSC.ADAMS values) with our models; fit the settings that "
        "reproduce rows that are not reproduced at their stated settings.",
    )
    p.add_argument(
        "paths",
        nargs="*",
        metavar="DIR|SPEC",
        help="results folders and/or table specs (default: the shipped Tables 1-3)",
    )
    p.add_argument("--models", default=None, help="models to evaluate here (default: paper,rolling,twin)")
    p.add_argument("--no-fit", action="store_true", help="skip the fits")
    p.add_argument("--tol-t", default="0.02", help="relative tolerance on t_pi/2 (default 0.02, or e.g. '2 %%')")
    p.add_argument("--tol-r", default="5 mm", help="tolerance on R_max (default '5 mm')")
    p.add_argument("--out", metavar="FILE", help="also write the comparison (.md or .json)")
    p.add_argument("--overwrite", action="store_true", help="replace --out even if pdm-sim did not write it")
    p.add_argument(
        "--readme-table",
        action="store_true",
        help="print only the README's table of the paper's basic test (paper model, rolling model, twin, ADAMS)",
    )
    p.set_defaults(func=cmd_compare)


def cmd_compare(args) -> int:
    from ..core.registry import names
    from ..core.units import parse_quantity
    from ..io.files import atomic_write
    from ..io.tables import compare, default_models

    MODELS = names()  # at call time: a model registered after import is a choice too
    from ..report.compare import comparison_dict, markdown
    from ..runner import Phases

    if args.readme_table:
        if args.paths or args.out:
            raise UsageError("--readme-table: takes no DIR|SPEC and no --out (it prints the README's table)")
        start_jax()
        from ..report.basic_test import basic_test, basic_test_table

        print(basic_test_table(basic_test()), end="")
        return 0
    models = default_models() if args.models is None else [m.strip() for m in args.models.split(",") if m.strip()]
    if not models:
        raise UsageError(f"--models: {args.models!r}: name at least one model ({', '.join(MODELS)})")
    for m in models:
        if m not in MODELS:
            raise UsageError(f"--models: {m!r}: must be among {', '.join(MODELS)}")
    tol_R = parse_quantity(args.tol_r, "length", "--tol-r")
    tol_t = parse_quantity(args.tol_t, "dimensionless", "--tol-t")  # the strict grammar: '0,02' is refused
    if not 0 < tol_t < 1 or not tol_R > 0:
        raise UsageError("--tol-t/--tol-r: tolerances must be positive (--tol-t a fraction below 1)")
    check_output_path(args.out, (".md", ".json"), "--out", args.overwrite)
    start_jax()
    with Phases() as phase:
        c = compare(args.paths, models=models, fit=not args.no_fit, tol_t=tol_t, tol_R=tol_R, progress=phase)
    text = markdown(c)
    print(text)
    if args.out:
        if args.out.endswith(".md"):
            atomic_write(args.out, text)  # marked as the tool's own by its extended attribute (pdm.io.outputs)
        else:
            atomic_write(args.out, json.dumps({"producer": "pdm-sim", **comparison_dict(c)}, indent=1, default=str))
        print(f"wrote {args.out}")
    return 0
