"""Shared test setup: float64 everywhere, one tree comparison helper, shared fixtures."""

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import pdm  # noqa: E402

CONFIGS = __import__("pathlib").Path(__file__).resolve().parents[1] / "configs"

#: What "the same number" means between two batch shapes (a chunk of 5 rows vs one call of 12; vmap over 1 row vs
#: many): XLA promises no bit-identical float64 results across shapes -- the vectorised loop's remainder and the
#: order of a fused reduction change with the shape -- and on a 2-core AMD EPYC 1 ulp (4.4e-16 relative) was
#: seen. 8 ulp is "a few" with room; anything a model gets wrong is orders of magnitude above it. The same shape
#: in another process (resume, Dask workers) stays bit-identical and is compared exactly.
ULP_RTOL = 8 * float(np.finfo(np.float64).eps)


def tree_allclose(a, b, rtol=1e-7, atol=0.0):
    """True when two pytrees have the same structure and all leaves are close (NaNs equal)."""
    la, ta = jax.tree_util.tree_flatten(a)
    lb, tb = jax.tree_util.tree_flatten(b)
    if ta != tb:
        return False
    return all(np.allclose(np.asarray(x), np.asarray(y), rtol=rtol, atol=atol, equal_nan=True) for x, y in zip(la, lb))


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_code():
    """Drop JAX's compiled executables after each test module.

    JAX keeps every executable and trace it made for the life of the process (the jit, pjit and lowering
    caches), so one pytest process grows with every module: about 3.8 GB resident a fifth into the suite, 2.0 GB
    with this (4.6 GB at most over the whole suite; 2-core AMD EPYC, 2026-12-22). Two clean-clone CI runs died
    inside an XLA compile of the MJX twin, one of the last modules (exit 134, then 139), after the process had
    grown for 20 minutes; the cause was not seen (the log was cut), and the suite has not failed that way since
    this fixture and the two-process run (-n 2) came in. Nothing compiled in one module is needed by the next
    that the persistent compilation cache (on from collection: test_ending and test_plan call pdm.setup_jax)
    cannot give back; only traces are redone. Measured on 2 cores: five modules that share kernels took 171 s
    with it and 162 s without, but the whole two-process suite took 871 s clearing after every module and 926 s
    clearing only above 3 GiB resident (with the longest modules scheduled first), hence after every module.
    """
    yield
    jax.clear_caches()
    __import__("gc").collect()


@pytest.fixture(scope="session")
def basic():
    """The paper's basic test (Sec. 5.1) from the shipped config."""
    return pdm.load_config(CONFIGS / "paper_basic.yaml")


__all__ = ["CONFIGS", "ULP_RTOL", "tree_allclose"]
