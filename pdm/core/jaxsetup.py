"""The process-wide JAX settings pdm needs, made in one documented place.

Library functions never change global JAX state behind the caller's back: the entry points call
:func:`setup_jax` -- the command line (:mod:`pdm.cli`), the Dask worker start-up (:mod:`pdm.runner`), and library
users themselves, before their first computation::

    import pdm
    pdm.setup_jax()               # float64 + the persistent compilation cache
    pdm.setup_jax(host_devices=2) # also split the CPU into 2 XLA devices (only before JAX's first use)
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["default_cache_dir", "setup_jax"]


def default_cache_dir() -> str:
    """``$PDM_JAX_CACHE``, else ``~/.cache/pdm-sim/jax`` ('' disables the cache)."""
    return os.environ.get("PDM_JAX_CACHE", str(Path.home() / ".cache" / "pdm-sim" / "jax"))


def setup_jax(x64: bool = True, cache_dir: str | None = None, host_devices: int | None = None):
    """Make the JAX settings pdm's numbers are specified for; returns the ``jax`` module.

    * ``x64`` -- float64 everywhere (every tolerance in the docs and tests assumes it);
    * ``cache_dir`` -- the persistent compilation cache (default :func:`default_cache_dir`; '' for none): later
      processes and Dask workers reuse compiled code (every compiled function, however quick to compile); point
      it only at a directory you trust;
    * ``host_devices`` -- split the CPU into N XLA host devices (``--xla_force_host_platform_device_count``) so
      that batches are sharded over N cores; only effective before JAX initialises its backends.
    """
    if host_devices:
        flags = os.environ.get("XLA_FLAGS", "")
        if "xla_force_host_platform_device_count" not in flags:
            os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={int(host_devices)}".strip()
    import jax

    jax.config.update("jax_enable_x64", bool(x64))
    cache = default_cache_dir() if cache_dir is None else cache_dir
    if cache:
        jax.config.update("jax_compilation_cache_dir", cache)
        # Every compiled function is kept, not only those over 0.5 s: a fit or a single run compiles dozens of
        # 0.05-0.3 s functions, together seconds of every process on 2 cores; reading one back takes milliseconds.
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return jax
