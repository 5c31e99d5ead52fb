"""``pdm-sim plan``: a move from one configuration to another -- the object, slope, release heading and stop that
take the part there with gravity alone, checked in the twin, and handed over (``--out``)."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["register"]


def register(sub):
    p = sub.add_parser("plan", help="plan a move from one configuration to another (rest or stop), checked in the twin")
    p.add_argument("task", help="task YAML (configs/plan_*.yaml; docs/plan.md)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--no-twin", action="store_true", help="skip the twin check")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.add_argument("--out", metavar="DIR", help="write the hand-over here: plan.json, report.md, figures, STL, MJCF")
    p.add_argument("--overwrite", action="store_true", help="replace outputs pdm-sim did not write")
    p.set_defaults(func=cmd_plan)


def print_human(pl) -> None:
    from ..core.params import field_info
    from ..core.units import display_unit
    from ..report.fit import fmt

    mm, k_mm = display_unit("length")
    deg, k_deg = display_unit("angle")
    print(f"status       {pl.message}")
    if pl.material:
        print(f"material     {pl.material}")
    for n, v in pl.values.items():
        dim = (
            field_info(n).get("dim", "dimensionless")
            if not n.startswith("stop.")
            else ("angle" if n == "stop.angle" else "length")
        )
        print(f"{n:32s} {fmt(n, dim, v, 7):>14s}")
    e = pl.end
    how = "at rest" if e["at_rest"] else ("at the stop" if e["hit"] else "not arrived")
    print(
        f"end          {how}: ({e['x'] * k_mm:.2f} {mm}, {e['y'] * k_mm:.2f} {mm}), heading {e['heading'] * k_deg:.3f} {deg}, "
        f"t = {e['time']:.3f} s, speed {e['speed'] * k_mm:.1f} {mm}/s"
    )
    print(f"goal error   {pl.errors['position'] * k_mm:.3g} {mm}, {pl.errors['heading'] * k_deg:.3g} {deg}")
    for c in pl.constraints:
        print(
            f"constraint   {c['name']}: {'ok' if c['ok'] else 'VIOLATED'}{' (active)' if c['active'] and c['ok'] else ''}"
        )
    tc = pl.twin_check
    if tc.get("available"):
        ev, er = tc["errors_vs_goal"], tc["errors_vs_rigid"]
        print(
            f"twin check   {'ok' if tc['ok'] else 'OFF'}: {ev['position'] * k_mm:.3g} {mm}, {ev['heading'] * k_deg:.3g} {deg} from the "
            f"goal ({er['position'] * k_mm:.3g} {mm}, {er['heading'] * k_deg:.3g} {deg} from the rigid model)"
        )
        if tc.get("speed_within_limit") is not None:
            sc = tc.get("speed_correction")
            note = (
                f" (planned again: the first plan met the stop at {sc['first_twin_speed'] * k_mm:.1f} {mm}/s in the "
                f"twin, so the rigid limit became {sc['planned_limit'] * k_mm:.2f} {mm}/s)"
                if sc
                else ""
            )
            print(
                f"twin speed   {tc['end']['speed'] * k_mm:.1f} {mm}/s at the stop: "
                f"{'within' if tc['speed_within_limit'] else 'OVER'} the limit{note}"
            )
    else:
        print(f"twin check   skipped ({tc.get('reason')})")


def cmd_plan(args) -> int:
    from ..core.jsonsafe import fingerprint
    from ..io.files import atomic_write
    from ..io.outputs import claim_folder, stamp_folder
    from ..io.specs import load_plan_spec
    from ..runner import Phases
    from .common import start_jax

    problem = load_plan_spec(args.task, args.overrides)
    if args.no_twin:
        problem.twin_check = False
    if args.out:  # a folder holding another plan's hand-over is refused (or replaced with --overwrite)
        claim_folder(args.out, "plan", args.overwrite, fingerprint(problem))
    start_jax()
    from ..inverse.plan import plan

    with Phases() as phase:
        n = problem.starts * len(problem.materials or [None])
        twin = " and its check in the twin" if problem.twin_check else ""
        phase(f"plan: {len(problem.free)} free parameters, {n} starts (compiling, optimising){twin}")
        pl = plan(problem)
    doc = pl.to_json()
    written = []
    if args.out:
        from ..report.plan import handover

        for name, data in handover(pl).items():
            atomic_write(Path(args.out) / name, data)
            written.append(f"{args.out}/{name}")
        stamp_folder(args.out, "plan", fingerprint(problem))
    if args.json:
        print(json.dumps({k: v for k, v in doc.items()}, indent=2, allow_nan=False))
    else:
        print_human(pl)
        for w in written:
            print(f"wrote {w}")
    return 0 if pl.feasible else 1
