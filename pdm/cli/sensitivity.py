"""``pdm-sim sensitivity``: a sweep with its derivative columns, then its global indices and base-point
derivatives (what ``pdm-sim report`` draws)."""

from __future__ import annotations

from .common import start_jax
from .sweep import add_run_flags

__all__ = ["register"]


def register(sub):
    p = sub.add_parser("sensitivity", help="a sweep plus its local (AD) and global (Sobol/Morris) sensitivity")
    add_run_flags(p)
    p.set_defaults(func=cmd_sensitivity)


def cmd_sensitivity(args) -> int:
    from ..runner import parse_scheduler, sensitivity_run

    parse_scheduler(args.scheduler)
    start_jax()
    run = sensitivity_run(
        args.spec,
        args.out,
        args.overrides,
        resume=args.resume,
        scheduler=args.scheduler,
        progress=False if args.no_progress else None,
        overwrite=args.overwrite,
    )
    done = " (already complete: nothing recomputed)" if run.already_complete else ""
    print(f"results in {run.out}{done}; report: pdm-sim report {run.out}")
    return 0
