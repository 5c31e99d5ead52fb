"""The machine a benchmark ran on, one definition for every script's ``--json`` record and header line."""

from __future__ import annotations

import os
import platform


def machine() -> dict:
    """CPU model, logical CPUs and those this process may use, load average, Python, JAX and its devices."""
    import jax

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {
        "cpu": cpu,
        "logical_cpus": os.cpu_count(),
        "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jax_devices": [str(d) for d in jax.devices()],
    }


def describe(m: dict) -> str:
    """One line for a report header."""
    load = f"{m['load_average'][0]:.1f}" if m["load_average"] else "n/a"
    return (
        f"{m['cpu']}; {m['logical_cpus']} logical CPUs (affinity {m['cores']}); Python {m['python']}; "
        f"jax {m['jax']}, devices {len(m['jax_devices'])}; load average at start {load}"
    )
