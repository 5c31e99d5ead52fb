"""Sweep machinery overhead and end-to-end sweep timings (results in benchmarks/records/sweep.md).

    python benchmarks/sweep_overhead.py            # everything (~10 min on 2 cores, the twin sweeps dominate)
    python benchmarks/sweep_overhead.py --quick    # smaller twin sweep, fewer repeats
    python benchmarks/sweep_overhead.py --only overhead|e2e|dask

1. Overhead, in-process, warm compilation: the shipped design-space sweep (rolling model, 131,072 combinations,
   chunks of 16,384) against ONE bare batched ``pdm.evaluate`` over the same combinations. Three numbers:
   * machinery -- chunking + padding + dispatch + progress + the resumable store (one Parquet file per chunk,
     manifest), with the summary export switched off (monkeypatched here, for the measurement only);
   * export -- what summary.parquet + summary.csv add on top (streamed on the store thread);
   * total -- ``run_sweep`` as users run it.
   Wall time is the minimum of interleaved repeats; CPU time (user + sys) is reported beside it because the machine
   may be shared (wall-clock ratios are then noisy, CPU-time ratios much less so).
2. End to end (``pdm-sim sweep`` in a fresh process): design_space (rolling, 131,072) and twin_design (twin, 1,024),
   cold (empty JAX compilation cache) and warm (the same cache again).
3. Dask: the same sweeps in-process vs ``--scheduler local:2`` (warm cache), with a check that the results agree.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import describe, machine

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "sweeps"


def cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def overhead(repeats: int):
    import jax
    import numpy as np

    import pdm
    from pdm import runner as _runner
    from pdm.io import store as _store
    from pdm.sweep.expand import expand_spec

    pdm.setup_jax()
    spec = pdm.load_spec(SWEEPS / "design_space.yaml")
    exp = expand_spec(spec)
    tmp = Path(tempfile.mkdtemp(prefix="pdm-bench-"))

    def bare():
        t, c = time.perf_counter(), cpu_s()
        m = pdm.evaluate(exp.params, exp.in_axes, spec.model)
        jax.block_until_ready(m)
        return time.perf_counter() - t, cpu_s() - c, m

    real_append, real_close = _store.Sink._append, _store.Sink.close

    def no_export(self, t):  # count rows only: no summary.parquet / summary.csv
        self.rows += len(t)
        self.next_rows = self.rows
        if self.keep:
            self.tables.append(t)

    def close_no_export(self, complete):  # the store's wait, without the summary files
        while self.futures:
            self.futures.popleft().result()
        self.pool.submit(self._drain).result()
        self.pool.shutdown(wait=True)
        import pyarrow as pa

        for name in _store.SUMMARIES:  # empty stand-ins: the store checksums the summaries when it finishes
            (self.store.out / name).touch()

        return pa.concat_tables(self.tables)

    def sweep(export: bool, k: int):
        out = tmp / f"run-{export}-{k}"
        _store.Sink._append = real_append if export else no_export
        _store.Sink.close = real_close if export else close_no_export
        try:
            t, c = time.perf_counter(), cpu_s()
            df = _runner.run_sweep(spec, out=out, progress=False)
            wall, cpu = time.perf_counter() - t, cpu_s() - c
        finally:
            _store.Sink._append = real_append
            _store.Sink.close = real_close
        shutil.rmtree(out)
        return wall, cpu, df

    _, _, m = bare()  # compile the 131,072-row shape
    _, _, df = sweep(True, -1)  # compile the 16,384-row chunk shape
    for k in ("R_max", "t_quarter"):
        assert np.array_equal(df[k].to_numpy(), np.asarray(getattr(m, k)), equal_nan=True), k
    rows = {"bare": [], "machinery": [], "total": []}
    for k in range(repeats):
        rows["bare"].append(bare()[:2])
        rows["machinery"].append(sweep(False, k)[:2])
        rows["total"].append(sweep(True, k)[:2])
    shutil.rmtree(tmp, ignore_errors=True)
    best = {name: (min(w for w, _ in v), min(c for _, c in v)) for name, v in rows.items()}
    n = spec.n_rows
    print(
        f"\n## Overhead: design_space, rolling, {n} combinations, chunks of {spec.chunk_size}, warm, min of {repeats}"
    )
    print("| run | wall [s] | CPU [s] | wall / bare | CPU / bare | us per combination (wall) |")
    print("|---|---|---|---|---|---|")
    for name in ("bare", "machinery", "total"):
        w, c = best[name]
        print(
            f"| {name} | {w:.3f} | {c:.3f} | {w / best['bare'][0]:.3f} | {c / best['bare'][1]:.3f} | {w / n * 1e6:.2f} |"
        )
    w_m, c_m = best["machinery"]
    print(
        f"machinery overhead: {100 * (w_m / best['bare'][0] - 1):+.1f} % wall, {100 * (c_m / best['bare'][1] - 1):+.1f} % CPU"
        f" (target <= 10 %); export adds {best['total'][0] - w_m:.3f} s wall"
        f" ({(best['total'][0] - w_m) / n * 1e6:.2f} us/combination: summary.parquet + summary.csv)"
    )
    return best


def run_cli(spec: Path, out: Path, cache: Path, extra=(), timeout=3600):
    env = dict(os.environ, PDM_JAX_CACHE=str(cache))
    cmd = [sys.executable, "-m", "pdm.cli", "sweep", str(spec), "--out", str(out), "--no-progress", *extra]
    t = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - t
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stderr[-3000:]}")
    man = json.loads((out / "manifest.json").read_text())
    return wall, man


def e2e(quick: bool):
    tmp = Path(tempfile.mkdtemp(prefix="pdm-bench-e2e-"))
    results = {}
    twin_extra = ["--set", "n_samples=256"] if quick else []
    for name, extra in (("design_space", []), ("twin_design", twin_extra)):
        cache = tmp / f"cache-{name}"
        cache.mkdir()
        for label in ("cold", "warm"):
            wall, man = run_cli(SWEEPS / f"{name}.yaml", tmp / f"{name}-{label}", cache, extra)
            results[(name, label)] = (wall, man)
    print("\n## End to end (`pdm-sim sweep`, fresh process; cold = empty JAX cache, warm = same cache again)")
    print("| sweep | model | combinations | cold [s] | warm [s] | warm: chunks [s] | warm: combinations/s |")
    print("|---|---|---|---|---|---|---|")
    for name in ("design_space", "twin_design"):
        (wc, _), (ww, mw) = results[(name, "cold")], results[(name, "warm")]
        n = mw["n_rows"]
        print(
            f"| {name} | {mw['model']} | {n} | {wc:.1f} | {ww:.1f} | {mw['timing']['chunks_s']:.1f} | {n / ww:,.0f} |"
        )
    return tmp, results


def dask_compare(tmp: Path, quick: bool):
    import numpy as np
    import pandas as pd

    print("\n## In-process vs Dask LocalCluster of 2 spawned worker processes (1 thread each)")
    print(
        "first local:2 = the workers' first run (their XLA flags differ from the driver's, so they compile once into "
        "the shared persistent cache); local:2 = a second run; both include starting the cluster"
    )
    print(
        "| sweep | combinations | in-process [s] | first local:2 [s] | local:2 [s] | local:2 / in-process | identical |"
    )
    print("|---|---|---|---|---|---|---|")
    twin_extra = ["--set", "n_samples=256"] if quick else []
    twin = ROOT / "pdm" / "models" / "twin" / "native.py"
    for name, extra in (("design_space", []), ("twin_design", twin_extra)):
        cache = tmp / f"cache-{name}"
        if not cache.exists():  # run alone (--only dask): warm the driver's entries of the cache first
            cache.mkdir()
            run_cli(SWEEPS / f"{name}.yaml", tmp / f"{name}-warmup", cache, extra)
        stamp = twin.stat().st_mtime if twin.exists() else None
        w_first, _ = run_cli(SWEEPS / f"{name}.yaml", tmp / f"{name}-dask0", cache, [*extra, "--scheduler", "local:2"])
        w_local, man = run_cli(SWEEPS / f"{name}.yaml", tmp / f"{name}-local", cache, extra)
        w_dask, _ = run_cli(SWEEPS / f"{name}.yaml", tmp / f"{name}-dask", cache, [*extra, "--scheduler", "local:2"])
        a = pd.read_parquet(tmp / f"{name}-local" / "summary.parquet")
        b = pd.read_parquet(tmp / f"{name}-dask" / "summary.parquet")
        same = str(a.equals(b))
        if not a.equals(b):
            num = a.select_dtypes("number").columns
            diff = np.nanmax(np.abs(a[num].to_numpy(float) - b[num].to_numpy(float)))
            same += f" (max abs diff {diff:.3g})"
        if stamp is not None and twin.stat().st_mtime != stamp:
            same += " (pdm/models/twin/native.py changed during the runs)"
        print(
            f"| {name} | {man['n_rows']} | {w_local:.1f} | {w_first:.1f} | {w_dask:.1f} | {w_dask / w_local:.2f} | {same} |"
        )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="twin sweeps of 256 combinations, 3 repeats")
    ap.add_argument("--only", choices=("overhead", "e2e", "dask"))
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--json", action="store_true", help="print one JSON object (the results) as the last line")
    args = ap.parse_args()
    info = machine()
    print(f"machine: {describe(info)}", flush=True)
    out = {"machine": info}
    if args.only in (None, "overhead"):
        out["overhead"] = overhead(args.repeats or (3 if args.quick else 5))
    tmp = Path(tempfile.mkdtemp(prefix="pdm-bench-"))
    if args.only in (None, "e2e"):
        tmp, out["e2e"] = e2e(args.quick)
    if args.only in (None, "dask"):
        out["dask"] = dask_compare(tmp, args.quick)
    shutil.rmtree(tmp, ignore_errors=True)
    if args.json:
        import json

        print(json.dumps(out, default=str))


if __name__ == "__main__":
    main()
