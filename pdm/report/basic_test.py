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
from ..core.units import display
from ..io.config import load_config
from ..io.examples import examples_root
from ..io.tables import read_reference
from ..models.batch import evaluate

__all__ = ["Adams", "BasicTest", "ModelRow", "basic_test", "basic_test_table"]

MODELS = ("paper", "rolling", "twin")  # the README's columns, before the paper's ADAMS values


class ModelRow(NamedTuple):
    """One model's numbers of the basic test, SI: R (eq. 7) [m], R_max over the window [m], t_quarter [s],
    mu_required_max [-]."""

    R: float
    R_max: float
    t_quarter: float
    mu_required_max: float


class Adams(NamedTuple):
    """The paper's ADAMS values at the basic test's slope (its Table 1), SI: R = R_max - d_max [m], R_max [m],
    t_quarter [s]."""

    R: float
    R_max: float
    t_quarter: float


class BasicTest(NamedTuple):
    """The basic test's numbers, SI: ``models[name]`` the :class:`ModelRow` of each model of :data:`MODELS`,
    ``adams`` the paper's ADAMS values, ``duration`` the simulated time [s] (R_max is the largest distance from P
    over it)."""

    models: dict[str, ModelRow]
    adams: Adams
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
        models[m] = ModelRow(*(float(np.asarray(getattr(r, k))[0]) for k in ModelRow._fields))
    row = int(np.argmin(np.abs(np.asarray(ref["platform.slope"]) - slope)))
    if not math.isclose(float(ref["platform.slope"][row]), slope, rel_tol=1e-9):
        raise ValueError(f"the reference has no row at the config's slope {display(slope, 'angle'):g} deg")
    adams = Adams(
        R=float(ref["R_max"][row] - ref["d_max"][row]),
        R_max=float(ref["R_max"][row]),
        t_quarter=float(ref["t_quarter"][row]),
    )
    return BasicTest(models, adams, float(p.simulation.duration))


def basic_test_table(t: BasicTest) -> str:
    """The README's Markdown table of :func:`basic_test` (display units: mm, s; mu to 3 decimals)."""

    def mm(v):
        return f"{display(v, 'length'):.1f} mm"

    def s(v):
        return f"{v:.3f} s" if v >= 0.1 else f"{v:.2f} s"

    m, a = t.models, t.adams
    lines = [
        "| | paper model | rolling model | twin (MuJoCo) | paper's ADAMS |",
        "|---|---|---|---|---|",
        f"| R (eq. 7) | {mm(m['paper'].R)} | {mm(m['rolling'].R)} | {mm(m['twin'].R)} | {display(a.R, 'length'):.0f} mm |",
        f"| R_max over {t.duration:g} s | {mm(m['paper'].R_max)} | {mm(m['rolling'].R_max)} | {mm(m['twin'].R_max)} | "
        f"{mm(a.R_max)} |",
        f"| t_π/2 | {s(m['paper'].t_quarter)} | {s(m['rolling'].t_quarter)} | {s(m['twin'].t_quarter)} | "
        f"{a.t_quarter:.2f} s |",
        f"| μ required | {m['paper'].mu_required_max:.3f} (eq. 49) | {m['rolling'].mu_required_max:.3f} | "
        f"{m['twin'].mu_required_max:.3f} (used, not least) | — |",
    ]
    return "\n".join(lines) + "\n"
