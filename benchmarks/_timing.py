"""Timing that can tell a regression from noise: interleaved repeats, medians with their spread, paired ratios.

On a shared machine the load drifts during a run, so timing A five times and then B five times measures the load
as much as A / B. :func:`interleaved` runs one call of every function per round (the order rotating from round to
round), so that each round's ratio A / B is taken under the same load; :func:`paired_ratio` summarises those
per-round ratios. A change is called a regression (or a gain) only when it moves a ratio's median by more than the
ratio's own spread (``resolution``, the larger of the relative inter-quartile range of the per-round ratios and
:data:`FLOOR`).

Every function is called once before the rounds (compilation, caches), untimed.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

__all__ = ["FLOOR", "MIN_ROUNDS", "interleaved", "paired_ratio", "summary"]

#: Rounds below which a spread is not worth quoting (the inter-quartile range of fewer samples is mostly luck).
MIN_ROUNDS = 5
#: No ratio is resolved better than this (relative): a timer's and a dispatcher's jitter at the stated sizes.
FLOOR = 0.03


def _block(x):
    import jax

    return jax.block_until_ready(x)


def interleaved(fns: dict[str, Callable], rounds: int = 7, warm: bool = True) -> dict[str, list[float]]:
    """Wall times [s] of every function of ``fns`` over ``rounds`` rounds, one call of each per round in an order
    that rotates by one each round. Returns {name: [time per round]}."""
    names = list(fns)
    if warm:
        for n in names:
            _block(fns[n]())
    out = {n: [] for n in names}
    for r in range(rounds):
        for k in range(len(names)):
            n = names[(r + k) % len(names)]
            t0 = time.perf_counter()
            _block(fns[n]())
            out[n].append(time.perf_counter() - t0)
    return out


def summary(ts) -> dict:
    """{median, min, max, q1, q3, n} of a list of times (or ratios)."""
    a = np.asarray(ts, dtype=float)
    q1, med, q3 = np.percentile(a, [25, 50, 75])
    return {"median": float(med), "min": float(a.min()), "max": float(a.max()), "q1": float(q1), "q3": float(q3),
            "n": int(a.size)}  # fmt: skip


def paired_ratio(num, den) -> dict:
    """Summary of the per-round ratios num[i] / den[i] (times of the same rounds), with ``resolution``: the
    relative change of this ratio that the measurement can resolve (see the module docstring)."""
    r = np.asarray(num, dtype=float) / np.asarray(den, dtype=float)
    s = summary(r)
    s["resolution"] = max(FLOOR, (s["q3"] - s["q1"]) / s["median"])
    s["enough_rounds"] = s["n"] >= MIN_ROUNDS
    return s
