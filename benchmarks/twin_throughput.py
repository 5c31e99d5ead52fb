"""Throughput of the contact twin: MJX (batch 64 ... 4096) vs native MuJoCo (1 and 2 threads) vs bare
``mujoco.rollout``, on the same model, settings and horizon, in one run; plus the accuracy/settings study.

    python benchmarks/twin_throughput.py                 # CPU: MJX batches 64..4096, native 1/2 threads, bare rollout
    python benchmarks/twin_throughput.py --quick         # small batches, short horizon (a minute or two)
    python benchmarks/twin_throughput.py --host-devices 2    # MJX split over 2 XLA host devices (both cores)
    python benchmarks/twin_throughput.py --device gpu --batches 4096,8192,16384,32768
    python benchmarks/twin_throughput.py --study         # settings study of benchmarks/records/twin.md (native + MJX check)

env-steps/s = simulations x physics steps / wall time of the backend's call (records, frame sampling and the
metrics included), best of ``--repeats`` runs; compile time = first call minus a warm call. The horizon is
``--steps`` physics steps of the basic test (paper_basic.yaml) at the default settings (``--set`` changes them).
Every run prints the machine (CPU, cores, load, a two-process parallelism probe) so that numbers from a shared
machine can be judged.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu", choices=["cpu", "gpu"], help="JAX platform for MJX (default cpu)")
    ap.add_argument("--host-devices", type=int, default=1, help="XLA host devices on CPU (MJX chunks split)")
    ap.add_argument("--batches", default="64,256,1024,4096", help="MJX batch sizes, comma-separated")
    ap.add_argument("--chunk", type=int, default=0, help="MJX chunk (vmapped width); 0: twin.chunk_size (default)")
    ap.add_argument(
        "--native-batch", type=int, default=1024, help="batch of the native and bare-rollout runs (0: skip them)"
    )
    ap.add_argument("--steps", type=int, default=1000, help="physics steps per simulation (default 1000 = 0.5 s)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per case; the best is reported")
    ap.add_argument("--quick", action="store_true", help="batches 64,256, native batch 256, 400 steps, 3 repeats")
    ap.add_argument("--study", action="store_true", help="run the settings/accuracy study instead")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    ap.add_argument(
        "--json",
        nargs="?",
        const="-",
        metavar="FILE",
        help="print the results as one JSON object on the last line (and write them to FILE if given)",
    )
    args = ap.parse_args(argv)
    if args.quick:
        args.batches, args.native_batch, args.steps, args.repeats = "64,256", 256, 400, 3
    return args


ARGS = parse_args()
# Both must be set before JAX is imported.
if ARGS.device == "cpu":
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    if ARGS.host_devices > 1:
        os.environ["XLA_FLAGS"] = (
            os.environ.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={ARGS.host_devices}"
        )

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
from _machine import machine as common_machine  # noqa: E402

import pdm  # noqa: E402
from pdm.models import batch as _batch  # noqa: E402
from pdm.models import rows as _rows  # noqa: E402
from pdm.models.twin import mjcf as _mjcf  # noqa: E402
from pdm.models.twin import model as _twin_model  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------------------------- machine
def _work(n):
    s = 0
    for i in range(n):
        s += i
    return s


def parallel_probe(n=4_000_000) -> float:
    """Speed-up of two CPU-bound processes over one (2.0 on two free cores, ~1.0 when one core is busy)."""
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(2) as pool:
        pool.map(_work, [1000, 1000])
        t0 = time.perf_counter()
        pool.map(_work, [n])
        one = time.perf_counter() - t0
        t0 = time.perf_counter()
        pool.map(_work, [n, n])
        two = time.perf_counter() - t0
    return 2 * one / two


def machine() -> dict:
    """The common machine record (benchmarks/_machine.py) plus MuJoCo's versions and a 2-process speedup probe."""
    import mujoco

    info = {
        **common_machine(),
        "mujoco": mujoco.__version__,
        "parallel_probe_2proc_speedup": round(parallel_probe(), 2),
    }
    try:
        from importlib.metadata import version

        info["mujoco_mjx"] = version("mujoco-mjx")
    except Exception:
        pass
    return info


# --------------------------------------------------------------------------------------------------- the cases
def base_params(steps: int, backend: str, overrides=()):
    p = pdm.load_config(ROOT / "configs" / "paper_basic.yaml", list(overrides))
    dt = float(p.twin.timestep)
    frames = max(2, steps // 20)  # a frame every 20 steps (10 ms at the default step)
    return pdm.replace(
        p,
        {"simulation.duration": steps * dt, "simulation.n_frames": frames + 1, "twin.backend": backend},
    )


def batch_of(p, n):
    """n parameter sets (slopes 2..3.5 deg): one compiled model, per-row fields."""
    return pdm.batch(p, {"platform.slope": np.radians(np.linspace(2.0, 3.5, n))})


def steps_of(p):
    spf = _mjcf.frame_timestep(p)[1]
    return spf * (int(p.simulation.n_frames) - 1)


def timed(fn, repeats):
    t0 = time.perf_counter()
    fn()
    first = time.perf_counter() - t0
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return first, best


def bench_mjx(p, n, repeats, chunk=0):
    q = pdm.replace(p, {"twin.chunk_size": chunk}) if chunk else p
    b, ax = batch_of(q, n)
    first, best = timed(lambda: _batch.evaluate(b, ax, "twin"), repeats)
    return {
        "backend": "mjx",
        "batch": n,
        "chunk": min(n, int(q.twin.chunk_size)),
        "devices": len(jax.local_devices()),
        "env_steps_per_s": n * steps_of(q) / best,
        "compile_s": first - best,
    }


def native_case(p, n, threads):
    """The native backend's evaluate on n rows: a closure for interleaved timing."""
    q = pdm.replace(p, {"twin.threads": threads})
    b, ax = batch_of(q, n)
    return lambda: _batch.evaluate(b, ax, "twin")


def bare_rollout_case(p, n, threads):
    """Bare ``mujoco.rollout`` of the same per-row models (fields written into copies of the template), same
    step, horizon and sensors, one call, full states out: the ceiling for the native backend."""
    import copy

    import mujoco
    import mujoco.rollout

    dt = _mjcf.frame_timestep(p)[0]
    nstep = steps_of(p)
    template = _mjcf.compile_model(p, sensors=True, timestep=dt)
    b, ax = batch_of(p, n)
    fields, q0 = _twin_model._native_inputs(b, ax, _rows.stand_in(_rows.first_row(b, ax)))
    fields = {k: np.asarray(v) for k, v in fields.items()}
    models = []
    for i in range(n):
        m = copy.copy(template)
        for k, v in fields.items():
            target, name = (m.opt, k[4:]) if k.startswith("opt.") else (m, k)
            cur = getattr(target, name)
            if isinstance(cur, np.ndarray):
                cur[...] = v[i].reshape(cur.shape)
            else:
                setattr(target, name, float(v[i]))
        models.append(m)
    datas = [mujoco.MjData(template) for _ in range(max(1, threads))]
    nstate = mujoco.mj_stateSize(template, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state0 = np.zeros((n, nstate))
    d = mujoco.MjData(template)
    for i in range(n):
        d.qpos[:] = np.asarray(q0[i])
        d.qvel[:] = 0
        mujoco.mj_getState(template, d, state0[i], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    out = np.empty((n, nstep, nstate))
    sens = np.empty((n, nstep, template.nsensordata))
    pool = mujoco.rollout.Rollout(nthread=threads if threads > 1 else 0)
    return lambda: pool.rollout(models, datas, state0, nstep=nstep, state=out, sensordata=sens)


def bench_native_and_bare(p, n, repeats):
    """Native backend and bare rollout, 1 and 2 threads, timed in interleaved rounds (best of each): on a shared
    machine the load changes from second to second, and interleaving gives every case the same chances."""
    cases = {}
    for threads in (1, 2):
        cases[f"mujoco ({threads} thread{'s' if threads > 1 else ''})"] = (threads, native_case(p, n, threads))
        cases[f"bare mujoco.rollout ({threads} thread{'s' if threads > 1 else ''})"] = (
            threads,
            bare_rollout_case(p, n, threads),
        )
    first, best = {}, dict.fromkeys(cases, float("inf"))
    for name, (_, fn) in cases.items():
        t0 = time.perf_counter()
        fn()
        first[name] = time.perf_counter() - t0
    for _ in range(repeats):
        for name, (_, fn) in cases.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    steps = n * steps_of(p)
    return [
        {
            "backend": name,
            "batch": n,
            "threads": threads,
            "env_steps_per_s": steps / best[name],
            "compile_s": max(0.0, first[name] - best[name]),
        }
        for name, (threads, _) in cases.items()
    ]


def throughput(args):
    p_mjx = base_params(args.steps, "mjx", args.overrides)
    p_nat = base_params(args.steps, "mujoco", args.overrides)
    rows = []
    for n in (int(x) for x in args.batches.split(",")):
        rows.append(bench_mjx(p_mjx, n, args.repeats, args.chunk))
        print(_fmt(rows[-1]), flush=True)
    if args.device == "cpu" and args.native_batch > 0:
        for r in bench_native_and_bare(p_nat, args.native_batch, args.repeats):
            rows.append(r)
            print(_fmt(r), flush=True)
    return rows


def _fmt(r):
    extra = f" (chunk {r['chunk']}, {r['devices']} device{'s' if r['devices'] > 1 else ''})" if "chunk" in r else ""
    return (
        f"{r['backend'] + extra:40s} batch {r['batch']:6d}  {r['env_steps_per_s'] / 1e3:9.1f} k env-steps/s  "
        f"compile {r['compile_s']:6.1f} s"
    )


def ratios(rows):
    out = {}
    by = {r["backend"]: r for r in rows if r["backend"] != "mjx"}
    for t in ("1 thread", "2 threads"):
        nat, bare = by.get(f"mujoco ({t})"), by.get(f"bare mujoco.rollout ({t})")
        if nat and bare:
            out[f"native / bare rollout ({t})"] = nat["env_steps_per_s"] / bare["env_steps_per_s"]
    nat2 = by.get("mujoco (2 threads)")
    for r in rows:
        if r["backend"] == "mjx" and nat2:
            out[f"mjx batch {r['batch']} / native 2 threads"] = r["env_steps_per_s"] / nat2["env_steps_per_s"]
    return out


# ------------------------------------------------------------------------------------------------------ study
REFERENCE = {
    "cone": "elliptic",
    "integrator": "euler",
    "timestep": 2.5e-5,
    "iterations": 100,
    "ls_iterations": 50,
    "noslip_iterations": 20,
}


def _run_native(p, settings):
    q = pdm.replace(p, {f"twin.{k}": v for k, v in settings.items()})
    b, ax = pdm.batch(q, {"platform.slope": [float(q.platform.slope)]})
    m = _batch.evaluate(b, ax, "twin")
    return {k: float(getattr(m, k)[0]) for k in ("t_quarter", "R_max", "mu_required_max")}


def study(args):
    """Accuracy of solver settings on the basic test (6 s) against a converged reference (native MuJoCo), and
    the MJX backend at the default settings against the native one."""
    import itertools

    p = pdm.load_config(ROOT / "configs" / "paper_basic.yaml", list(args.overrides))
    roll = pdm.metrics(p, "rolling")
    print(f"rolling model: t_quarter {float(roll.t_quarter):.5f} s, R_max {float(roll.R_max) * 1e3:.2f} mm")
    refs = {}
    for dt in (1e-4, 5e-5, 2.5e-5):
        refs[dt] = _run_native(p, {**REFERENCE, "timestep": dt})
        r = refs[dt]
        print(f"reference dt {dt:g}: t_quarter {r['t_quarter']:.5f} s, R_max {r['R_max'] * 1e3:.3f} mm", flush=True)
    ref = refs[2.5e-5]
    rows = []
    grid = itertools.product(
        ["elliptic", "pyramidal"], ["euler", "implicitfast"], [(2, 4), (3, 4), (50, 20)], [1e-3, 5e-4, 2.5e-4]
    )
    for cone, integ, (it, ls), dt in grid:
        s = {"cone": cone, "integrator": integ, "iterations": it, "ls_iterations": ls, "timestep": dt}
        r = _run_native(p, s)
        row = {
            **s,
            **r,
            "dt_quarter_pct": 100 * (r["t_quarter"] / ref["t_quarter"] - 1),
            "dR_max_mm": 1e3 * (r["R_max"] - ref["R_max"]),
        }
        row["ok"] = abs(row["dt_quarter_pct"]) <= 0.5 and abs(row["dR_max_mm"]) <= 1.0
        rows.append(row)
        print(
            f"{cone:9s} {integ:12s} it {it:2d} ls {ls:2d} dt {dt:g}: t_quarter {r['t_quarter']:.5f} "
            f"({row['dt_quarter_pct']:+.3f}%), R_max {r['R_max'] * 1e3:.3f} ({row['dR_max_mm']:+.3f} mm) "
            f"{'ok' if row['ok'] else 'FAIL'}",
            flush=True,
        )
    # Both backends at the defaults.
    backends = {}
    for be in ("mujoco", "mjx"):
        q = pdm.replace(p, {"twin.backend": be, "twin.chunk_size": 4})
        b, ax = pdm.batch(q, {"platform.slope": np.radians([2.7, 0.9, 4.5, 1.8])})
        m = _batch.evaluate(b, ax, "twin")
        backends[be] = {k: np.asarray(getattr(m, k)).tolist() for k in ("t_quarter", "R_max", "a0", "mu_required_max")}
        print(be, backends[be], flush=True)
    return {"reference": REFERENCE, "refs": {str(k): v for k, v in refs.items()}, "grid": rows, "backends": backends}


def main(args=ARGS):
    info = machine()
    print(json.dumps(info, indent=1), flush=True)
    if args.study:
        res = {"machine": info, "study": study(args)}
    else:
        rows = throughput(args)
        rat = ratios(rows)
        for k, v in rat.items():
            print(f"{k:40s} {v:6.2f}")
        res = {"machine": info, "steps": args.steps, "rows": rows, "ratios": rat}
    if args.json:
        if args.json != "-":
            Path(args.json).write_text(json.dumps(res, indent=1, default=float))
        print(json.dumps(res, default=float))
    return res


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
