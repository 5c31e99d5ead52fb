"""``pdm-sim design``: object and platform parameters whose motion meets targets (checked in the twin)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..core.errors import UsageError
from .common import check_output_path, free_from_flags, start_jax

__all__ = ["register"]


def print_human(d):
    from ..core.params import field_info
    from ..inverse.design import CONSTRAINT_DIMENSIONS
    from ..report.fit import fmt

    print(f"model        {d.model}")
    print(f"status       {d.message}")
    for n, v in d.values.items():
        dim = field_info(n).get("dim", "dimensionless")
        print(f"{n:32s} {fmt(n, dim, v, 7):>14s}")
    for t in d.targets:
        print(f"target       {t['target']}: error {100 * t['error']:.3g}% ({'met' if t['met'] else 'MISSED'})")
    for c in d.constraints:
        dim = CONSTRAINT_DIMENSIONS.get(c["name"], "dimensionless")  # shown in mm, kg like the parameters
        print(
            f"constraint   {c['name']}: {fmt(c['name'], dim, c['value'], 5)} ({c['kind']} "
            f"{fmt(c['name'], dim, c['limit'], 5)}) {'ok' if c['ok'] else 'VIOLATED'}"
        )
    tc = d.twin_check
    if tc.get("available"):
        for t in tc["targets"]:
            print(f"twin check   {t['target']}: error {100 * t['error']:.3g}% ({'ok' if t['met'] else 'OFF'})")
    else:
        print(f"twin check   skipped ({tc.get('reason')})")


def print_robust(rep, metric: str | None = None):
    """The robust stage's lines; ``metric`` (the two-sided requirement's, e.g. R_max) gives the p95 its unit."""
    from ..core.metrics import OUTPUT_DIMENSIONS
    from ..core.params import field_info
    from ..core.units import display_unit
    from ..report.fit import fmt

    unit, k = display_unit(OUTPUT_DIMENSIONS.get(metric, "dimensionless")) if metric else ("", 1.0)

    def dev(v: float) -> str:
        return f"{v * k:.4g} {unit}".rstrip()

    for name, vals, y in (("nominal", rep.nominal, rep.yield_nominal), ("robust", rep.robust, rep.yield_robust)):
        shown = ", ".join(f"{p} {fmt(p, field_info(p).get('dim', 'dimensionless'), v, 6)}" for p, v in vals.items())
        print(
            f"robust       {name}: yield {y[2]:.4f} (95 % interval {y[3]:.4f}-{y[4]:.4f}, {y[1]:,d} fresh samples); {shown}"
        )
    r = rep.optimiser
    if r.objective == "yield":
        what, a, b = "smoothed CRN yield", f"{r.smoothed_start:.4g}", f"{r.smoothed_end:.4g}"
    else:
        what, a, b = f"p95 of |{metric} - target| on the CRN samples", dev(r.smoothed_start), dev(r.smoothed_end)
    print(f"robust       {what} {a} -> {b} in {r.iterations} L-BFGS-B iterations")
    if math.isfinite(rep.p95_nominal):
        print(
            f"robust       p95 of |{metric} - target| on fresh samples: nominal {dev(rep.p95_nominal)}, "
            f"robust {dev(rep.p95_robust)}"
        )


def _two_sided_metric(robust) -> str | None:
    """The metric of the robust plan's one two-sided requirement (its p95 objective), if it has one."""
    from ..core.errors import ConfigError
    from ..inverse.robust import quantile_metric

    try:
        return quantile_metric(robust.tspec).metric
    except (ConfigError, UsageError, ValueError):
        return None


def register(sub):
    p = sub.add_parser("design", help="inverse design: parameters whose motion meets targets")
    p.add_argument("spec", nargs="?", help="design spec YAML (configs/design_*.yaml); or use --base/--target/--free")
    p.add_argument("--base", metavar="CONFIG", help="base config with the fixed parameters")
    p.add_argument("--model", default=None, help="rolling | paper (default rolling)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument(
        "--target",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="R=VALUE, t_quarter=VALUE, R_max=VALUE, heading@T=VALUE, point@T=X,Y",
    )
    p.add_argument("--free", action="append", default=[], metavar="PATH[=INITIAL]")
    p.add_argument("--bounds", action="append", default=[], metavar="PATH=LO,HI")
    p.add_argument("--tolerance", default=None, help="relative target tolerance (default 0.1%%)")
    p.add_argument("--mu-safety", default=None, help="require mu_required_max <= mu_static / SAFETY (e.g. 1.5)")
    p.add_argument("--mass", default=None, metavar="MIN,MAX", help="mass range, e.g. '1 kg,2 kg'")
    p.add_argument("--no-twin", action="store_true", help="skip the twin check")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.add_argument("--plot", metavar="FILE.png", help="the designed path and heading")
    p.add_argument("--out", metavar="DIR", help="write design.json and design.png here")
    p.add_argument("--overwrite", action="store_true", help="replace outputs pdm-sim did not write")
    p.set_defaults(func=cmd_design)


def _problem(args):
    """The design problem of a SPEC.yaml (with --set, --model, --no-twin on top) or of the flags."""
    from ..inverse.design_spec import build_design
    from ..io.config import load_config
    from ..io.specs import load_design_spec

    if args.spec:
        # The spec states targets, free parameters, tolerance and constraints: flags that would silently lose
        # against it are refused (--set, --model and --no-twin do apply on top of a spec).
        given = [
            f
            for f, v in (
                ("--target", args.target),
                ("--free", args.free),
                ("--base", args.base),
                ("--bounds", args.bounds),
                ("--tolerance", args.tolerance),
                ("--mu-safety", args.mu_safety),
                ("--mass", args.mass),
            )
            if v
        ]
        if given:
            raise UsageError(f"design: {', '.join(given)}: not allowed with SPEC.yaml (edit the spec instead)")
        problem = load_design_spec(args.spec, args.overrides)
        if args.model:
            problem.model = args.model
        if args.no_twin:
            problem.twin_check = False
        return problem
    if not args.target:
        raise UsageError("design: give a SPEC.yaml or at least one --target NAME=VALUE")
    if not args.free:
        raise UsageError("design: name at least one --free PATH[=INITIAL]")
    base = load_config(args.base, args.overrides)
    free = free_from_flags(args.free, args.bounds)
    cons: dict[str, Any] = {}
    if args.mu_safety is not None:
        cons["safety"] = args.mu_safety
    if args.mass:
        parts = [s.strip() or None for s in args.mass.split(",")]
        if len(parts) != 2:
            comma = " (a decimal comma? write 1.5 kg, not 1,5 kg)" if len(parts) > 2 else ""
            raise UsageError(f"--mass: {args.mass!r}: must be MIN,MAX{comma}")
        cons["mass"] = parts
    return build_design(
        base,
        args.target,
        free,
        model=args.model or "rolling",
        constraints=cons,
        tolerance=args.tolerance or "0.1%",
        twin_check=not args.no_twin,
    )


def cmd_design(args) -> int:
    from ..core.jsonsafe import fingerprint
    from ..inverse.design import design
    from ..io.files import atomic_write
    from ..io.outputs import claim_folder, stamp_folder
    from ..io.tolerance import load_robust
    from ..report.figures import design_figure
    from ..report.tolerance import robust_figure
    from ..runner import Phases, run_robust

    check_output_path(args.plot, (".png",), "--plot", args.overwrite)
    problem = _problem(args)
    robust = load_robust(args.spec, args.overrides) if args.spec else None  # the robust: block (tolerances)
    if args.out:  # a folder holding another design's results is refused (or replaced with --overwrite)
        claim_folder(args.out, "design", args.overwrite, fingerprint((problem, robust)))
    start_jax()
    with Phases() as phase:
        twin = " and its check in the twin" if problem.twin_check else ""
        phase(f"design: {len(problem.free)} free parameters, {problem.model} model (compiling, optimising){twin}")
        d = design(problem)
    rep = None
    if robust is not None and d.feasible:  # the robust stage reports its own progress
        rep = run_robust(robust, d.values)
    doc = {**d.to_json(), **({"robust": rep.to_json()} if rep is not None else {})}
    if args.out:
        atomic_write(
            Path(args.out) / "design.json",
            json.dumps({"producer": "pdm-sim", **doc}, indent=2, allow_nan=False) + "\n",
        )
        atomic_write(Path(args.out) / "design.png", design_figure(d))
        if rep is not None:
            atomic_write(Path(args.out) / "design_robust.png", robust_figure(rep))
        stamp_folder(args.out, "design", fingerprint((problem, robust)))
    if args.plot:
        atomic_write(args.plot, design_figure(d))
    if args.json:
        print(json.dumps(doc, indent=2, allow_nan=False))
    else:
        print_human(d)
        if rep is not None:
            print_robust(rep, _two_sided_metric(robust))
        for path in (
            ([f"{args.out}/design.json", f"{args.out}/design.png"] if args.out else [])
            + ([f"{args.out}/design_robust.png"] if args.out and rep is not None else [])
            + [args.plot]
        ):
            if path:
                print(f"wrote {path}")
    return 0 if d.feasible else 1
