"""``pdm-sim tolerance``: fabrication tolerances -> prediction bands, yield and which tolerance matters."""

from __future__ import annotations

import json
import time
from pathlib import Path

from .common import start_jax
from .sweep import add_run_flags

__all__ = ["register"]


def register(sub):
    p = sub.add_parser(
        "tolerance",
        help="Monte Carlo + delta method under fabrication tolerances: bands, yield, ranking (resumable)",
        description="Sample the tolerances of SPEC.yaml (scrambled Sobol', Gaussian copula), evaluate every sample "
        "with the batch engine in resumable chunks, and write per-metric statistics beside the linearised ones, "
        "the yield of the requirements with its interval, variance shares and path bands to DIR. "
        "See docs/tolerances.md.",
    )
    add_run_flags(p, "tolerance spec (e.g. sweeps/tolerance_basic.yaml)")
    p.add_argument(
        "--tolerance",
        dest="tolerances",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="add or replace a tolerance: object.r_small='+/- 0.05 mm'",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object (SI) instead of the summary lines")
    p.set_defaults(func=cmd_tolerance)


def cmd_tolerance(args) -> int:
    from ..core.jsonsafe import json_safe
    from ..core.metrics import OUTPUT_DIMENSIONS
    from ..core.units import display_unit
    from ..io.tolerance import load_tolerance_spec
    from ..runner import parse_scheduler, run_tolerance
    from ..sweep.tolerance import parse_tolerance_flags

    tspec = load_tolerance_spec(args.spec, args.overrides, parse_tolerance_flags(args.tolerances))
    parse_scheduler(args.scheduler)
    out = Path(args.out) if args.out else Path("results") / tspec.sweep.name
    start_jax()
    t0 = time.perf_counter()
    out, df, info = run_tolerance(
        tspec,
        out,
        resume=args.resume,
        scheduler=args.scheduler,
        progress=False if args.no_progress else None,
        overwrite=args.overwrite,
    )
    from ..io.tolerance import read_tolerance_folder

    prod = read_tolerance_folder(out)
    if args.json:
        doc = {
            "results": str(out),
            "info": info,
            "stats": prod.stats.to_dict(orient="records"),
            "yield": prod.yields.to_dict(orient="records"),
            "halving": prod.halving.to_dict(orient="records"),
        }
        print(json.dumps(json_safe(doc), allow_nan=False))
        return 0
    done = " (already complete: nothing recomputed)" if df.attrs.get("pdm_state") == "complete" else ""
    c = info["counts"]
    print(
        f"{tspec.sweep.name}: {info['n_samples']:,d} Monte Carlo samples ({c['ok']:,d} ok, {c['slips']:,d} slip, "
        f"{c['invalid']:,d} invalid, {c['failed']:,d} failed) in {time.perf_counter() - t0:.1f} s{done}"
    )
    for r in prod.stats.itertuples():
        unit, f = display_unit(OUTPUT_DIMENSIONS.get(r.output, "dimensionless"))
        print(
            f"  {r.output:16s} mean {r.mean * f:.5g} std {r.std * f:.3g} (linearised {r.std_lin * f:.3g}) "
            f"p5-p95 [{r.p5 * f:.5g}, {r.p95 * f:.5g}] {unit}"
            + (f"  ! {r.flag}" if isinstance(r.flag, str) and r.flag else "")
        )
    for r in prod.yields.to_dict(orient="records"):
        print(
            f"  yield {r['requirement']}: {r['yield']:.4f} (95 % interval {r['low']:.4f}-{r['high']:.4f}, "
            f"{int(r['k']):,d} of {int(r['n']):,d})"
        )
    if info.get("best_halving"):
        b = info["best_halving"]
        print(f"  halving {b['parameter']} buys the most yield: {b['gain']:+.4f}")
    print(f"wrote {out}")
    return 0
