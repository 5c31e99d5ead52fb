"""Inverse problems over the models: calibration against measurements (``fit``) and design for a wanted path
(``design``). The functions live in those modules (``pdm.inverse.fit.fit``, ``pdm.inverse.design.design``; both
re-exported by ``pdm``)."""

from .design import Design as Design
from .design import DesignProblem as DesignProblem
from .fit import FitProblem as FitProblem
from .fit import FitResult as FitResult
from .optimize import Optimizer as Optimizer
