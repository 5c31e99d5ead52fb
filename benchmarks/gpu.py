"""The GPU numbers of issue 30 in one script: the rolling model at 10^7 rows, the MJX twin's env-steps/s at batch
1,024-65,536, and the twin's 20 x 20 map (slope x big-wheel radius), on whatever JAX devices the machine has.

    python benchmarks/gpu.py --json                                   # a GPU machine: the issue's sizes (< 5 min)
    python benchmarks/gpu.py --device cpu --host-devices 2 --quick --json   # CPU, two XLA host devices, small sizes

Every section runs through the user's path (``pdm.evaluate``: fixed-size chunks dealt round-robin to the local
devices, a lone MJX chunk sharded over them), float64, one warm-up call untimed (its compile time stated), then the
best of ``--repeats``. On CPU the numbers are the machinery's check, not a GPU measurement. The last stdout line
with ``--json`` is one JSON object: ``{"machine", "devices", "rolling", "mjx", "map" (None with ``--map 0``),
"wall_s"}``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="auto", choices=["auto", "cpu", "gpu"], help="JAX platform (default: auto)")
    ap.add_argument("--host-devices", type=int, default=1, help="XLA host devices on CPU")
    ap.add_argument("--rows", type=int, default=None, help="rolling-model rows (10^7; --quick 10^4)")
    ap.add_argument(
        "--batches", default=None, help="MJX batch sizes, comma-separated (1024,4096,16384,65536; --quick 64,128)"
    )
    ap.add_argument(
        "--steps", type=int, default=None, help="physics steps per MJX simulation (1000 = 0.5 s; --quick 100)"
    )
    ap.add_argument(
        "--map", type=int, default=None, help="the twin map's side, slope x r_big (20; --quick 3); 0: no map"
    )
    ap.add_argument("--repeats", type=int, default=None, help="timed calls per case, the best kept (2; --quick 1)")
    ap.add_argument("--quick", action="store_true", help="the small sizes (each given option still wins)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    sizes = (
        dict(rows=10_000, batches="64,128", steps=100, map=3, repeats=1)
        if args.quick
        else dict(rows=10_000_000, batches="1024,4096,16384,65536", steps=1000, map=20, repeats=2)
    )
    for k, v in sizes.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    return args


ARGS = parse_args()
if ARGS.device == "cpu":  # before JAX is imported
    os.environ["JAX_PLATFORMS"] = "cpu"
    if ARGS.host_devices > 1:
        os.environ["XLA_FLAGS"] = (
            os.environ.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={ARGS.host_devices}"
        )
elif ARGS.device == "gpu":
    os.environ["JAX_PLATFORMS"] = "cuda"

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from _machine import describe, machine  # noqa: E402

import pdm  # noqa: E402
from pdm.models.twin import mjcf as _mjcf  # noqa: E402


def _timed(fn, repeats: int) -> tuple[float, float]:
    """(first call, best of ``repeats`` later calls) [s]."""
    t0 = time.perf_counter()
    fn()
    first = time.perf_counter() - t0
    best = float("inf")
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return first, best


def rolling(n: int, repeats: int) -> dict:
    p = pdm.load_config(ROOT / "configs" / "paper_basic.yaml")
    rng = np.random.default_rng(0)
    b, axes = pdm.batch(
        p,
        {"platform.slope": np.radians(rng.uniform(0.5, 5.0, n)), "object.r_small": rng.uniform(0.024, 0.034, n)},
    )
    out = {}
    first, best = _timed(lambda: out.setdefault("m", pdm.evaluate(b, axes, "rolling")), repeats)
    ok = float(np.mean(np.isfinite(np.asarray(out["m"].t_quarter))))
    return {"rows": n, "first_s": first, "best_s": best, "rows_per_s": n / best, "finite_t_quarter": ok}


def _twin_params(steps: int):
    p = pdm.load_config(ROOT / "configs" / "paper_basic.yaml")
    dt = float(p.twin.timestep)
    frames = max(2, steps // 20)
    return pdm.replace(p, {"simulation.duration": steps * dt, "simulation.n_frames": frames + 1, "twin.backend": "mjx"})


def mjx(batches: list[int], steps: int, repeats: int) -> list[dict]:
    rows = []
    for n in batches:
        p = pdm.replace(_twin_params(steps), {"twin.chunk_size": n})  # one compiled call per batch
        b, axes = pdm.batch(p, {"platform.slope": np.radians(np.linspace(2.0, 3.5, n))})
        spf = _mjcf.frame_timestep(p)[1] * (int(p.simulation.n_frames) - 1)
        first, best = _timed(lambda b=b, axes=axes: pdm.evaluate(b, axes, "twin"), repeats)
        rows.append({"batch": n, "steps": spf, "first_s": first, "best_s": best, "env_steps_per_s": n * spf / best})
        print(f"  MJX batch {n:6d}: {n * spf / best:12,.0f} env-steps/s (first call {first:.1f} s)", file=sys.stderr)
    return rows


def twin_map(side: int, repeats: int) -> dict:
    """The twin (MJX) over a side x side grid of slope 1-5 deg x r_big 36-45 mm, the whole run of the basic test."""
    p = pdm.replace(pdm.load_config(ROOT / "configs" / "paper_basic.yaml"), {"twin.backend": "mjx"})
    s, r = np.meshgrid(np.radians(np.linspace(1.0, 5.0, side)), np.linspace(0.036, 0.045, side), indexing="ij")
    b, axes = pdm.batch(p, {"platform.slope": s.ravel(), "object.r_big": r.ravel()})
    out = {}
    first, best = _timed(lambda: out.setdefault("m", pdm.evaluate(b, axes, "twin")), repeats)
    status = np.asarray(out["m"].status)
    return {"side": side, "rows": side * side, "first_s": first, "best_s": best, "ok": int(np.sum(status == 0))}


def main() -> int:
    args = ARGS
    start = time.perf_counter()
    devs = jax.local_devices()
    print(describe(machine()), file=sys.stderr)
    print(f"devices: {[str(d) for d in devs]}", file=sys.stderr)
    roll = rolling(args.rows, args.repeats)
    print(
        f"rolling: {roll['rows']:,d} rows in {roll['best_s']:.2f} s ({roll['rows_per_s']:,.0f} rows/s)", file=sys.stderr
    )
    mj = mjx([int(x) for x in args.batches.split(",") if x.strip()], args.steps, args.repeats)
    mp = twin_map(args.map, args.repeats) if args.map > 0 else None
    if mp is not None:
        print(
            f"twin map {mp['side']} x {mp['side']}: {mp['best_s']:.1f} s (first {mp['first_s']:.1f} s), {mp['ok']} ok",
            file=sys.stderr,
        )
    record = {
        "script": "gpu",
        "machine": machine(),
        "devices": [{"platform": d.platform, "kind": d.device_kind} for d in devs],
        "quick": bool(args.quick),
        "rolling": roll,
        "mjx": mj,
        "map": mp,
        "wall_s": time.perf_counter() - start,
    }
    if args.json:
        print(json.dumps(record))
    return 0


if __name__ == "__main__":
    sys.exit(main())
