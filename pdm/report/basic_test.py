"""The README's table of the paper's basic test (Sec. 5.1), computed: ``pdm-sim compare --readme-table``.

The paper model, the rolling model and the twin are evaluated on ``configs/paper_basic.yaml`` (30/37.5 mm wheels,
b = 28 mm, L0 = 213 mm, steel, 2.7 deg) through the one batch engine; the paper's MSC.ADAMS values are read from
its Table 1 (``sweeps/table1_slope.csv``, the 2.7 deg row; R there is R_max - d_max). ``tests/test_readme.py``
checks that the README carries exactly this text, so the numbers the README quotes are the ones the code prints.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..core.params import Params, batch
from ..io.config import load_config
from ..io.examples import examples_root
from ..io.tables import read_reference
from ..models.batch import evaluate

__all__ = ["BasicTest", "basic_test", "basic_test_table"]

MODELS = ("paper", "rolling", "twin")  # the README's columns, before the paper's ADAMS values


class BasicTest(NamedTuple):
    """The basic test's numbers, SI: ``models[name]`` = {R, R_max, t_quarter, mu_required_max} of each model,
    ``adams`` = the paper's ADAMS values {R, R_max, t_quarter} (its Table 1 at the basic test's slope),
    ``duration`` the simulated time [s] (R_max is the largest distance from P over it)."""

    models: dict
    adams: dict
    duration: float


def basic_test(config: str | Path | None = None, reference: str | Path | None = None) -> BasicTest:
    """Evaluate the basic test with every model and read the paper's ADAMS values (defaults: the shipped
    ``configs/paper_basic.yaml`` and ``sweeps/table1_slope.csv``)."""
    root = examples_root()
    p: Params = load_config(config or root / "configs" / "paper_basic.yaml")
    ref = read_reference(reference or root / "sweeps" / "table1_slope.csv")
    slope = float(p.platform.slope)
    models = {}
    for m in MODELS:
        b, axes = batch(p, {"platform.slope": [slope]})
        r = evaluate(b, axes, m)
        models[m] = {k: float(np.asarray(getattr(r, k))[0]) for k in ("R", "R_max", "t_quarter", "mu_required_max")}
    row = int(np.argmin(np.abs(np.asarray(ref["platform.slope"]) - slope)))
    if not math.isclose(float(ref["platform.slope"][row]), slope, rel_tol=1e-9):
        raise ValueError(f"the reference has no row at the config's slope {math.degrees(slope):g} deg")
    adams = {
        "R": float(ref["R_max"][row] - ref["d_max"][row]),
        "R_max": float(ref["R_max"][row]),
        "t_quarter": float(ref["t_quarter"][row]),
    }
    return BasicTest(models, adams, float(p.simulation.duration))


def basic_test_table(t: BasicTest) -> str:
    """The README's Markdown table of :func:`basic_test` (display units: mm, s; mu to 3 decimals)."""

    def mm(v):
        return f"{v * 1e3:.1f} mm"

    def s(v):
        return f"{v:.3f} s" if v >= 0.1 else f"{v:.2f} s"

    m = t.models
    lines = [
        "| | paper model | rolling model | twin (MuJoCo) | paper's ADAMS |",
        "|---|---|---|---|---|",
        f"| R (eq. 7) | {mm(m['paper']['R'])} | {mm(m['rolling']['R'])} | {mm(m['twin']['R'])} | "
        f"{t.adams['R'] * 1e3:.0f} mm |",
        f"| R_max over {t.duration:g} s | {mm(m['paper']['R_max'])} | {mm(m['rolling']['R_max'])} | {mm(m['twin']['R_max'])} | "
        f"{mm(t.adams['R_max'])} |",
        f"| t_π/2 | {s(m['paper']['t_quarter'])} | {s(m['rolling']['t_quarter'])} | {s(m['twin']['t_quarter'])} | "
        f"{t.adams['t_quarter']:.2f} s |",
        f"| μ required | {m['paper']['mu_required_max']:.3f} (eq. 49) | {m['rolling']['mu_required_max']:.3f} | "
        f"{m['twin']['mu_required_max']:.3f} (used, not least) | — |",
    ]
    return "\n".join(lines) + "\n"
