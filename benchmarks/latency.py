"""First answers: the wall and CPU time of the commands a new user runs first, each as a separate process.

Runs every command as a user would (``python -m pdm.cli ...`` with ``PYTHONPATH`` set to the tree measured, from
that tree's root) with a cold JAX compilation cache (a new empty ``PDM_JAX_CACHE`` per command) and a warm one (the
same command run once before, untimed, into a shared cache). The CPU time (user + system of the child) is given
beside the wall time: on a shared 2-core machine the wall time of one command depends on the others' load, its
CPU time much less. ``--repo`` measures another tree (e.g. ``git worktree``/``git archive`` of the base commit), so
before and after are measured in the same run, one after the other.

    python benchmarks/latency.py --json                                  # every command, cold and warm
    python benchmarks/latency.py --only help,argerror,run_paper --cache warm
    python benchmarks/latency.py --repo /tmp/base --repo . --only run_paper --json   # before and after

The last stdout line with ``--json`` is one JSON object: ``{"machine", "pythonpath", "goals_s", "results": [{"repo", "name",
"cache", "wall_s", "cpu_s", "rc", "load_before"}]}``. Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: The README's Python example (its plot replaced by nothing: no display), as a user runs it from the repository.
PYTHON_EXAMPLE = """
import numpy as np
import jax, pdm

pdm.setup_jax()
p = pdm.load_config("configs/paper_basic.yaml")
slopes = np.radians(np.linspace(0.5, 10.0, 10_000))
batch, in_axes = pdm.batch(p, {"platform.slope": slopes})
m = pdm.evaluate(batch, in_axes, model="rolling")
dt_dslope = jax.grad(lambda s: pdm.metrics(pdm.replace(p, {"platform.slope": s})).t_quarter)(p.platform.slope)
print(float(np.nanmean(m.t_quarter)), float(dt_dslope))
"""

#: name -> (argv after the interpreter, goal in s with a warm cache on 2 cores; issue 21).
COMMANDS = {
    "help": (["-m", "pdm.cli", "--help"], 0.5),
    "argerror": (["-m", "pdm.cli", "run"], 0.5),
    # issue 30's goals for the two first answers (issue 21's were 2.0 s)
    "run_paper": (["-m", "pdm.cli", "run", "configs/paper_basic.yaml", "--model", "paper", "--json"], 1.0),
    "run_rolling": (["-m", "pdm.cli", "run", "configs/paper_basic.yaml", "--model", "rolling", "--json"], 1.5),
    "fit": (["-m", "pdm.cli", "fit", "configs/fit_tracked_basic.yaml"], 20.0),
    "design": (["-m", "pdm.cli", "design", "configs/design_point.yaml"], 20.0),
    "compare": (["-m", "pdm.cli", "compare"], 30.0),
    "python_example": (["-c", PYTHON_EXAMPLE], 10.0),
}


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_once(repo: Path, argv: list[str], cache: str, timeout: float, prefix: str = "") -> dict:
    # Bytecode is written (into the tree's __pycache__), as an installed package has it: without it every process
    # compiles pdm's ~150 modules from source (~0.2 s on 2 cores), which no user pays twice.
    path = os.pathsep.join(p for p in (prefix, str(repo)) if p)
    env = {**os.environ, "PYTHONPATH": path, "PDM_JAX_CACHE": cache}
    env.pop("CI", None)
    load = os.getloadavg()[0]
    c0, t0 = _child_cpu(), time.perf_counter()
    try:
        r = subprocess.run([sys.executable, *argv], cwd=repo, env=env, capture_output=True, text=True, timeout=timeout)
        rc = r.returncode
    except subprocess.TimeoutExpired:
        rc = None
    return {
        "wall_s": round(time.perf_counter() - t0, 3),
        "cpu_s": round(_child_cpu() - c0, 3),
        "rc": rc,
        "load_before": round(load, 2),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repo", action="append", default=None, help="tree to measure (repeatable; default: this one)")
    ap.add_argument("--only", default=None, help=f"comma-separated subset of {','.join(COMMANDS)}")
    ap.add_argument("--cache", choices=("cold", "warm", "both"), default="both")
    ap.add_argument("--repeat", type=int, default=1, help="timed runs per command and cache state (median kept)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per command")
    ap.add_argument(
        "--pythonpath",
        default="",
        help="folders put before every tree on PYTHONPATH (e.g. another release of a dependency, to time it)",
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    names = list(COMMANDS) if args.only is None else [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = [n for n in names if n not in COMMANDS]
    if unknown:
        ap.error(f"--only: unknown command {unknown[0]!r} (known: {', '.join(COMMANDS)})")
    repos = [Path(r).resolve() for r in (args.repo or [str(HERE.parent)])]
    states = ("cold", "warm") if args.cache == "both" else (args.cache,)
    results = []
    with tempfile.TemporaryDirectory(prefix="pdm-latency-") as tmp:
        for k, repo in enumerate(repos):
            warm_cache = str(Path(tmp) / f"warm{k}")
            for name in names:
                cmd, goal = COMMANDS[name]
                for state in states:
                    if state == "warm":
                        run_once(repo, cmd, warm_cache, args.timeout, args.pythonpath)  # fills the cache (untimed)
                    runs = []
                    for i in range(max(1, args.repeat)):
                        cache = warm_cache if state == "warm" else str(Path(tmp) / f"cold{k}-{name}-{i}")
                        runs.append(run_once(repo, cmd, cache, args.timeout, args.pythonpath))
                    runs.sort(key=lambda r: r["wall_s"])
                    res = {"repo": str(repo), "name": name, "cache": state, "goal_s": goal, **runs[len(runs) // 2]}
                    results.append(res)
                    print(
                        f"{repo.name:>12s} {name:15s} {state:5s} wall {res['wall_s']:7.2f} s  cpu {res['cpu_s']:7.2f} s"
                        f"  rc {res['rc']}  load {res['load_before']}",
                        file=sys.stderr,
                        flush=True,
                    )
    sys.path.insert(0, str(HERE))
    from _machine import machine

    record = {
        "machine": machine(),
        "pythonpath": args.pythonpath,
        "goals_s": {n: COMMANDS[n][1] for n in names},
        "results": results,
    }
    if args.json:
        print(json.dumps(record))
    else:
        for r in results:
            print(f"{r['repo']} {r['name']} {r['cache']}: {r['wall_s']} s wall, {r['cpu_s']} s CPU (rc {r['rc']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
