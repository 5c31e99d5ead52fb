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


#: Resident size above which a finished module's compiled code is dropped (see _release_compiled_code).
RELEASE_ABOVE_BYTES = 3 << 30


def _resident_bytes() -> int:
    """This process's resident set size (Linux /proc; 0 where it cannot be read: nothing is dropped)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * __import__("os").sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_code():
    """After a module, drop JAX's compiled executables when the process holds more than 3 GiB.

    JAX keeps every executable and trace it made for the life of the process (the jit, pjit and lowering
    caches), so one pytest process grows with every module: about 3.8 GB resident a fifth into the suite, where
    clearing after every module kept it at 2.0 GB (4.6 GB at most over the whole suite; 2-core AMD EPYC,
    2026-12-22). Two clean-clone CI runs died inside an XLA compile of the MJX twin, one of the last modules
    (exit 134, then 139), after the process had grown for 20 minutes; the cause was not seen (the log was cut),
    and the suite has not failed that way since this fixture and the two-process run (-n 2) came in. Clearing
    after every module cost 6 % of the time of five modules that share kernels (171 s against 162 s: their
    traces are redone), hence only above the threshold.
    """
    yield
    if _resident_bytes() > RELEASE_ABOVE_BYTES:
        jax.clear_caches()
        __import__("gc").collect()


@pytest.fixture(scope="session")
def basic():
    """The paper's basic test (Sec. 5.1) from the shipped config."""
    return pdm.load_config(CONFIGS / "paper_basic.yaml")


#: The modules that took longest in the clean-clone CI run (2-core AMD EPYC, 2026-12-22, cold compilation cache;
#: each 40-130 s), longest first. The two-process run (``-n 2 --dist loadfile``) hands whole modules to its
#: workers in collection order; starting these first lets the many short modules fill the end, instead of one
#: worker running test_twin.py alone while the other has finished.
LONGEST_FIRST = (
    "test_twin.py",
    "test_sensitivity_report.py",
    "test_plan.py",
    "test_tolerance.py",
    "test_gradients.py",
    "test_report_browser.py",
    "test_bad_input.py",
    "test_fit.py",
    "test_ending.py",
)


def pytest_collection_modifyitems(config, items):
    """Modules of :data:`LONGEST_FIRST` first, in that order; every other test keeps its place (a stable sort)."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


__all__ = ["CONFIGS", "ULP_RTOL", "tree_allclose"]
