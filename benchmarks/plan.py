"""Where a run ends: the rigid rolling model against the native MuJoCo twin over random tasks (issue 27).

Random stop tasks (release heading 0-60 deg, slope 1.5-5 deg, r_big 36-45 mm, an edge normal to the path at a random
heading of the first swing, or a 5-15 mm post on the path) and random rest tasks (c_rr 0.002-0.006, slope 2-5 deg,
release heading 0-40 deg): each task's end configuration (the small wheel centre's x, y and the heading) by
:func:`pdm.core.ending.end_state` and by :func:`pdm.models.twin.scene.simulate_end` (the stop as geometry, rolling
friction for the rest). Prints a table per task and the medians; ``--json`` prints one JSON object last.

    python benchmarks/plan.py [--stops 20] [--rests 10] [--seed 27] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import pdm

pdm.setup_jax()

import jax  # noqa: E402

from pdm.core.ending import STOP_EDGE, STOP_POST, Stop, end_state, part_cylinders  # noqa: E402
from pdm.core.params import Params, replace  # noqa: E402
from pdm.models.twin.scene import simulate_end  # noqa: E402


def _task(rng, kind: str):
    if kind == "rest":
        p = replace(
            Params(),
            {
                "contact.rolling_resistance": rng.uniform(0.002, 0.006),
                "platform.slope": math.radians(rng.uniform(2.0, 5.0)),
                "release.heading": math.radians(rng.uniform(0.0, 40.0)),
            },
        )
        return p, None
    psi = math.radians(rng.uniform(0.0, 60.0))
    p = replace(
        Params(),
        {
            "platform.slope": math.radians(rng.uniform(1.5, 5.0)),
            "release.heading": psi,
            "object.r_big": rng.uniform(0.036, 0.045),
        },
    )
    th = psi + rng.uniform(0.3, 0.9) * (math.pi - 2 * psi)  # a heading the first swing passes
    big = np.asarray(part_cylinders(p, th)[1].c[:2])
    e1 = np.array([math.cos(th), math.sin(th)])
    if rng.uniform() < 0.5:  # an edge along the axle, just ahead of the big wheel
        e2 = np.array([-e1[1], e1[0]])
        at = big + e2 * (float(p.object.r_big) + 0.005)
        return p, Stop(STOP_EDGE, float(at[0]), float(at[1]), th, 0.0)
    r = rng.uniform(0.005, 0.015)  # a post on the small wheel's circle, ahead of it
    small = np.asarray(part_cylinders(p, th)[0].c[:2])
    e2 = np.array([-e1[1], e1[0]])
    at = small + e2 * (float(p.object.r_small) + r + 0.01)
    return p, Stop(STOP_POST, float(at[0]), float(at[1]), 0.0, r)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stops", type=int, default=20)
    ap.add_argument("--rests", type=int, default=10)
    ap.add_argument("--seed", type=int, default=27)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    end = jax.jit(end_state)
    rows = []
    t0 = time.perf_counter()
    for kind, n in (("stop", a.stops), ("rest", a.rests)):
        for i in range(n):
            p, stop = _task(rng, kind)
            e = end(p, stop)
            te = simulate_end(p, stop, duration=8.0 if stop is not None else min(float(e.t_stop), 180.0) + 15.0)
            arrived = (bool(e.hit) and te.hit) if stop is not None else (bool(e.at_rest) and te.at_rest)
            row = {
                "kind": kind if stop is None else ("edge" if stop.kind == STOP_EDGE else "post"),
                "task": i,
                "release_deg": math.degrees(float(p.release.heading)),
                "slope_deg": math.degrees(float(p.platform.slope)),
                "arrived_both": arrived,
                "position_mm": 1e3 * math.hypot(te.x - float(e.x), te.y - float(e.y)),
                "heading_deg": math.degrees(abs(te.heading - float(e.heading))),
                "time_ms": 1e3 * abs(te.time - float(e.time)),
                "speed_pct": 100 * (te.speed / float(e.speed) - 1) if stop is not None and float(e.speed) > 0 else None,
                "twin_mu_used": te.mu_used,
            }
            rows.append(row)
            print(
                f"{row['kind']:5s} {i:2d} release {row['release_deg']:5.1f} deg slope {row['slope_deg']:4.2f} deg: "
                f"{'both arrive' if arrived else 'NOT BOTH'}  {row['position_mm']:7.3f} mm {row['heading_deg']:7.4f} deg "
                f"{row['time_ms']:8.1f} ms"
            )
    out = {"seed": a.seed, "wall_s": time.perf_counter() - t0, "tasks": rows}
    for kind in ("stop", "rest"):
        sel = [r for r in rows if (r["kind"] != "rest") == (kind == "stop") and r["arrived_both"]]
        if sel:
            out[f"median_{kind}"] = {
                "n": len(sel),
                "position_mm": float(np.median([r["position_mm"] for r in sel])),
                "heading_deg": float(np.median([r["heading_deg"] for r in sel])),
                "max_position_mm": float(np.max([r["position_mm"] for r in sel])),
                "max_heading_deg": float(np.max([r["heading_deg"] for r in sel])),
            }
            if kind == "stop":
                out[f"median_{kind}"]["max_speed_pct"] = float(np.max([abs(r["speed_pct"]) for r in sel]))
            m = out[f"median_{kind}"]
            print(
                f"{kind}: {m['n']} tasks, median {m['position_mm']:.3f} mm {m['heading_deg']:.4f} deg, "
                f"max {m['max_position_mm']:.3f} mm {m['max_heading_deg']:.4f} deg"
            )
    if a.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
