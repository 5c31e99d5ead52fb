"""A fit spec run from its file (``pdm-sim fit SPEC``)."""

from __future__ import annotations

from ..inverse.fit import fit
from ..io import specs as _specs

__all__ = ["fit_spec"]


def fit_spec(path, overrides=None):
    """Load a fit spec (``configs/fit_*.yaml``) and run it: a :class:`~pdm.inverse.fit.FitResult`."""

    return fit(_specs.load_fit_spec(path, overrides))
