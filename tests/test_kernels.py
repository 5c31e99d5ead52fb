"""The kernel store (pdm.core.kernels, pdm.io.kernels): a kept kernel gives the bits of the direct call, a damaged or
stale entry is rebuilt, and nothing under a JAX transformation or without a store goes through it."""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pdm.core import kernels
from pdm.core.params import Params, batch, replace
from pdm.io.kernels import FORMAT, FileKernelStore
from pdm.models import batch as engine

ROOT = Path(__file__).resolve().parents[1]


def _evaluate(model="paper"):
    p = Params()
    b, axes = batch(p, {"platform.slope": [0.03, 0.05]})
    return engine.evaluate(b, axes, model=model)


def _same(a, b):
    for x, y in zip(a, b):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_kept_kernel_is_the_direct_call_to_the_bit_and_a_fresh_store_reads_it(tmp_path):
    direct = _evaluate()
    with kernels.kept(FileKernelStore(tmp_path)):
        cold = _evaluate()
    entries = list(tmp_path.glob("*.bin"))
    assert len(entries) == 1 and entries[0].read_bytes().startswith(FORMAT)
    before = entries[0].stat().st_mtime_ns
    with kernels.kept(FileKernelStore(tmp_path)):  # a new store: what a later process does
        warm = _evaluate()
    assert entries[0].stat().st_mtime_ns == before  # read, not rewritten
    _same(direct, cold)
    _same(direct, warm)


def _small(folder):
    """A small kernel through a fresh store (a later process's view of the folder)."""
    f = jax.jit(lambda x, y: (jnp.sin(x) * y, jnp.cumsum(x)))
    return FileKernelStore(folder).call("test.small", f, "", np.linspace(0.0, 1.0, 7), 3.0)


@pytest.mark.parametrize("damage", ["truncate", "flip", "stale_key", "garbage"])
def test_a_damaged_or_stale_entry_is_rebuilt_never_trusted(tmp_path, damage):
    good = _small(tmp_path)
    (entry,) = tmp_path.glob("*.bin")
    blob = entry.read_bytes()
    if damage == "truncate":
        entry.write_bytes(blob[: len(blob) // 2])
    elif damage == "flip":
        entry.write_bytes(blob[:-100] + bytes([blob[-100] ^ 0xFF]) + blob[-99:])
    elif damage == "stale_key":  # a valid entry of another key under this file name (e.g. another pdm version)
        head, _, rest = blob.partition(b"\n")
        header, _, payload = rest.partition(b"\n")
        h = json.loads(header)
        h["key"] = h["key"].replace('"pdm_source": "', '"pdm_source": "0')
        entry.write_bytes(head + b"\n" + json.dumps(h).encode() + b"\n" + payload)
    else:
        entry.write_bytes(b"\x00" * 64)
    _same(good, _small(tmp_path))
    assert entry.read_bytes().startswith(FORMAT)  # rewritten whole (and verified: see the next line)
    _same(good, _small(tmp_path))  # and the rebuilt entry reads back
    x = np.linspace(0.0, 1.0, 7)
    np.testing.assert_allclose(good[0], np.sin(x) * 3.0, rtol=1e-15)  # the kernel's own values, not a stale program's
    np.testing.assert_allclose(good[1], np.cumsum(x), rtol=1e-15)


def test_the_key_follows_shapes_statics_and_weak_types(tmp_path):
    s = FileKernelStore(tmp_path)
    a = s.entry_path("k", "x=1", np.zeros(3))
    assert a == s.entry_path("k", "x=1", np.zeros(3))
    assert a != s.entry_path("k", "x=2", np.zeros(3))
    assert a != s.entry_path("k", "x=1", np.zeros(4))
    assert a != s.entry_path("k", "x=1", np.zeros(3, np.float32))
    assert s.entry_path("k", "", 1.0) != s.entry_path("k", "", np.float64(1.0))  # a Python float is weakly typed


def test_traced_inputs_and_no_store_bypass_it(tmp_path):
    # under jax.grad the engine inlines the kernel: nothing is exported, the gradient is the plain one
    def loss(slope):
        p = Params()
        b, axes = batch(p, {"platform.slope": [0.03]})
        b = replace(b, {"platform.slope": jnp.reshape(slope, (1,))})
        return engine.evaluate(b, axes, model="paper").t_quarter[0]

    with kernels.kept(FileKernelStore(tmp_path)):
        g = jax.grad(loss)(0.03)
    assert not list(tmp_path.glob("*.bin"))
    assert np.isfinite(g) and g < 0  # steeper: sooner
    assert kernels.call("k", lambda x: x + 1, "", 1.0) == 2.0  # no store installed


def test_a_read_only_folder_still_runs(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with kernels.kept(FileKernelStore(ro / "k")):
            _same(_evaluate(), engine.evaluate(*batch(Params(), {"platform.slope": [0.03, 0.05]}), "paper"))
    finally:
        ro.chmod(0o700)


def test_pdm_sim_run_cold_then_warm_prints_the_same_document(tmp_path):
    """Two processes over one empty cache: the first keeps the kernels, the second loads them; the documents are
    the same bytes, and the same as with the store off (PDM_KERNEL_CACHE=0)."""
    cmd = [sys.executable, "-m", "pdm.cli", "run", "configs/paper_basic.yaml", "--model", "paper", "--json"]

    def run(**env):
        # not the test process's XLA_FLAGS (a benchmark module imported by another test may have split the CPU into
        # two XLA devices, where no kernel is kept)
        e = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
        e.update({"PDM_JAX_CACHE": str(tmp_path / "cache"), **env})
        r = subprocess.run(cmd, cwd=ROOT, env=e, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        return r.stdout

    cold = run()
    kept = sorted((tmp_path / "cache" / "pdm-kernels").glob("*.bin"))
    assert len(kept) == 2  # the chunk's metrics and the mass/inertia
    assert run() == cold
    assert run(PDM_KERNEL_CACHE="0") == cold
    # Entries lost while JAX's compilation cache keeps the programs: the next process's compile is answered by the
    # cache, whose executable serialises without its code on CPU; the store verifies what it writes, compiles
    # afresh, and the process after reads a working entry.
    for f in kept:
        f.write_bytes(b"garbage")
    assert run() == cold
    rebuilt = sorted((tmp_path / "cache" / "pdm-kernels").glob("*.bin"))
    assert rebuilt == kept and all(f.read_bytes().startswith(FORMAT) for f in rebuilt)
    stamp = [f.stat().st_mtime_ns for f in rebuilt]
    assert run() == cold
    assert [f.stat().st_mtime_ns for f in rebuilt] == stamp  # read, not rebuilt again
