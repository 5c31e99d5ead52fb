"""Vehicles through the batch engine (issue 28): the cost of 10^5 compatible vehicles against 10^5 of the paper's
objects, and the paper's object as a one-axle vehicle against the object itself, in one run.

* cost: ``pdm.evaluate`` of N two-axle vehicles (``configs/vehicle_two_axles.yaml``: a chassis on two copies of the
  paper's object, a 1 kg box), each its own body -- slope 0.9-4.5 deg, payload mass 0.2-3 kg, its centre of
  gravity 60-160 mm above the surface, every wheel's apex at A -- against ``pdm.evaluate`` of N paper objects
  (``configs/paper_basic.yaml``, slope 0.9-4.5 deg), the rolling model both, timed in interleaved rounds
  (``_timing.interleaved``): the ratio is the median of the per-round ratios with its spread (target <= 2x);
* one axle: the object of ``configs/paper_basic.yaml`` written as a one-axle vehicle, evaluated at the same N
  slopes: the largest relative difference of every metric from the object's (the issue's target is bit-identical).

Not measured here (not built): the rolling model against the twin for vehicles, and the twin and penalty
vehicles' scrub (the contact models do not run vehicles yet).

Usage: python benchmarks/vehicle.py [--n 100000] [--rounds 7] [--json]   (last stdout line with --json: one object)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")  # both cores: one device each

import jax

jax.config.update("jax_enable_x64", True)
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from _machine import describe, machine  # noqa: E402
from _timing import interleaved, paired_ratio, summary  # noqa: E402

import pdm  # noqa: E402
from pdm.core.metrics import METRIC_NAMES  # noqa: E402
from pdm.core.params import no_validation  # noqa: E402

ONE_AXLE = """vehicle:
  axles:
    - angle: 0 deg
      object: {r_small: 30 mm, r_big: 37.5 mm, wheel_width: 28 mm, axle_length: 213 mm, axle_radius: 1.5 mm,
               material: steel}
"""


def vehicles(n: int, seed: int = 0):
    """(batch, in_axes) of n two-axle vehicles, each with its own slope, payload mass and payload CoG height."""
    rng = np.random.default_rng(seed)
    p = pdm.load_config(ROOT / "configs" / "vehicle_two_axles.yaml")
    b, axes = pdm.batch(p, {"platform.slope": np.radians(rng.uniform(0.9, 4.5, n))})
    (pay,) = b.vehicle.payloads
    cog = np.tile(np.asarray(pay.cog, float), (n, 1))
    cog[:, 2] = rng.uniform(0.06, 0.16, n)
    mass = rng.uniform(0.2, 3.0, n)
    inertia = np.asarray(pay.inertia, float)[None] * (mass / float(pay.mass))[:, None, None]  # the same box, scaled
    rep = dataclasses.replace
    with no_validation():  # a batch of bodies: the rules were checked on the config's own body
        b = rep(b, vehicle=rep(b.vehicle, payloads=(rep(pay, mass=mass, cog=cog, inertia=inertia),)))
        (pax,) = axes.vehicle.payloads
        axes = rep(axes, vehicle=rep(axes.vehicle, payloads=(rep(pax, mass=0, cog=0, inertia=0),)))
    return b, axes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    n = args.n
    print(describe(machine()))
    vb, vaxes = vehicles(n)
    rng = np.random.default_rng(1)
    slopes = np.radians(rng.uniform(0.9, 4.5, n))
    ob, oaxes = pdm.batch(pdm.load_config(ROOT / "configs" / "paper_basic.yaml"), {"platform.slope": slopes})
    fns = {
        "vehicles": lambda: pdm.evaluate(vb, vaxes, "rolling"),
        "objects": lambda: pdm.evaluate(ob, oaxes, "rolling"),
    }
    mv = fns["vehicles"]()
    ok = float(np.mean(np.asarray(mv.status) == 0))
    ts = interleaved(fns, args.rounds)
    r = paired_ratio(ts["vehicles"], ts["objects"])
    print(
        f"{n:,d} vehicles {summary(ts['vehicles'])['median']:.3f} s, {n:,d} objects "
        f"{summary(ts['objects'])['median']:.3f} s: {r['median']:.2f}x (per-round {r['min']:.2f}-{r['max']:.2f}; "
        f"target <= 2x); vehicles status ok: {100 * ok:.1f} %"
    )

    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "one_axle.yaml"
        f.write_text(ONE_AXLE)
        one = pdm.load_config(f)
    b1, a1 = pdm.batch(one, {"platform.slope": slopes})
    m1, m0 = pdm.evaluate(b1, a1, "rolling"), pdm.evaluate(ob, oaxes, "rolling")
    diffs = {}
    for k in METRIC_NAMES:
        x, y = np.asarray(getattr(m1, k)), np.asarray(getattr(m0, k))
        if x.dtype.kind == "f":
            both = np.isfinite(x) & np.isfinite(y)
            same_nonfinite = bool(np.array_equal(~np.isfinite(x), ~np.isfinite(y)))
            rel = np.abs(x[both] - y[both]) / np.maximum(np.abs(y[both]), 1e-300)
            diffs[k] = {"max_rel": float(rel.max()) if rel.size else 0.0, "bit_identical": bool(np.array_equal(x, y)),
                        "same_nonfinite": same_nonfinite}  # fmt: skip
        else:
            diffs[k] = {"max_rel": 0.0, "bit_identical": bool(np.array_equal(x, y)), "same_nonfinite": True}
    identical = [k for k, d in diffs.items() if d["bit_identical"]]
    worst = max(diffs, key=lambda k: diffs[k]["max_rel"])
    print(
        f"one-axle vehicle vs the object ({n:,d} slopes): {len(identical)} of {len(diffs)} metrics bit-identical; "
        f"largest relative difference {diffs[worst]['max_rel']:.1e} ({worst})"
    )
    record = {
        "script": "vehicle",
        "machine": machine(),
        "n": n,
        "rounds": args.rounds,
        "times_s": {k: summary(v) for k, v in ts.items()},
        "vehicles_over_objects": r["median"],
        "vehicles_over_objects_spread": r,
        "vehicles_status_ok": ok,
        "one_axle": diffs,
        "targets": {"vehicles_over_objects_max": 2.0},
        "met": {"cost": bool(r["median"] <= 2.0), "bit_identical": len(identical) == len(diffs)},
    }
    if args.json:
        print(json.dumps(record))
    return 0


if __name__ == "__main__":
    sys.exit(main())
