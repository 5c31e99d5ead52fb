"""``pdm-sim sweep``: a YAML sweep, chunked and resumable, in-process or on Dask (and its sensitivity stage when
the spec has a ``sensitivity:`` block)."""

from __future__ import annotations

import math
import time
from pathlib import Path

from .common import start_jax

__all__ = ["add_run_flags", "register"]


def add_run_flags(p, spec_help: str = "sweep spec (e.g. sweeps/table1_slope.yaml)"):
    """Flags shared by ``sweep``, ``sensitivity`` and ``tolerance``: the spec, the results folder and how to run."""
    p.add_argument("spec", help=spec_help)
    p.add_argument("--out", metavar="DIR", help="results folder (default results/<name>)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run in DIR (same spec only)")
    p.add_argument("--overwrite", action="store_true", help="write into a non-empty folder that is not pdm-sim's")
    p.add_argument("--scheduler", metavar="ADDRESS|local:N", help="Dask scheduler address, or local:N worker processes")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="model=twin, seed=1, platform.slope='1.8 deg', ...",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress output")


def register(sub):
    p = sub.add_parser(
        "sweep",
        help="run a parameter sweep from a YAML spec (chunked, resumable, Dask-ready)",
        description="Expand SPEC.yaml into combinations, evaluate them in fixed-size chunks and write "
        "DIR/summary.parquet, DIR/summary.csv (and DIR/grid.nc for grids). See docs/sweeps.md.",
    )
    add_run_flags(p)
    p.add_argument("--dry-run", action="store_true", help="validate the spec and print the plan, run nothing")
    p.set_defaults(func=cmd_sweep)


def _describe_parameter(p) -> str:
    """A swept parameter in the paper's units (mm, deg, ...) with its unit, as a user wrote it."""
    from ..core.params import field_info
    from ..core.units import format_quantity

    if p.categorical:
        return f"{len(p.values)} values ({', '.join(map(str, p.values))})"
    dim = field_info(p.path)["dim"]

    def q(v):
        return format_quantity(v, dim, 6)

    if p.values is not None:
        vals = [q(v) for v in p.values]
        return f"{len(vals)} values ({', '.join(vals) if len(vals) <= 6 else f'{vals[0]} ... {vals[-1]}'})"
    if p.mu is not None:
        return f"{p.distribution}, mu {q(p.mu)}, sigma {q(p.sigma)}"
    num = f", {p.num} points" if p.num else ""
    return f"{p.distribution} [{q(p.low)}, {q(p.high)}]{num}"


def cmd_sweep(args) -> int:
    from ..core.metrics import STATUS
    from ..io.specs import load_spec
    from ..io.store import ResultsStore
    from ..runner import parse_scheduler, run_sensitivity_stage, run_sweep

    spec = load_spec(args.spec, args.overrides)
    parse_scheduler(args.scheduler)
    out = Path(args.out) if args.out else Path("results") / spec.name
    n = spec.n_rows
    size = max(1, min(spec.chunk_size, n))
    if args.dry_run:
        k = math.ceil(n / size)
        print(
            f"sweep {spec.name}: model {spec.model}, method {spec.method}, {n:,} combination{'s' * (n != 1)} in "
            f"{k:,} chunk{'s' * (k != 1)} of {size:,}"
        )
        for p in spec.parameters:
            print(f"  {p.path}: {_describe_parameter(p)}")
        print(f"  outputs: {', '.join(spec.outputs)}; results -> {out}")
        return 0
    start_jax()
    progress = False if args.no_progress else None
    t0 = time.perf_counter()
    df = run_sweep(
        spec, out=out, resume=args.resume, scheduler=args.scheduler, progress=progress, overwrite=args.overwrite
    )
    if spec.sensitivity and (spec.sensitivity.get("local") or spec.sensitivity.get("global")):
        with ResultsStore.reopen(out) as store:
            run_sensitivity_stage(store, spec, df, progress)
    counts = df["status"].value_counts()
    parts = ", ".join(f"{int(counts[s])} {s}" for s in STATUS if s in counts)
    done = " (already complete: nothing recomputed)" if df.attrs.get("pdm_state") == "complete" else ""
    print(f"{spec.name}: {len(df)} combinations ({parts}) in {time.perf_counter() - t0:.1f} s{done}")
    files = ["summary.parquet", "summary.csv"] + (["grid.nc"] if (out / "grid.nc").is_file() else [])
    print(f"wrote {', '.join(str(out / f) for f in files)}")
    return 0
