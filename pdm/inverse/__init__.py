"""Inverse problems over the models: calibration against measurements (``fit``) and design for a wanted path
(``design``). The functions live in those modules (``pdm.inverse.fit.fit``, ``pdm.inverse.design.design``; both
re-exported by ``pdm``)."""

from ..core.lazy import lazy_exports

#: Exported name -> defining module, imported on first use (pdm.core.lazy: `import pdm` stays light).
_EXPORTS = {
    "Design": ".design",
    "DesignProblem": ".design",
    "FitProblem": ".fit",
    "FitResult": ".fit",
    "Optimizer": ".optimize",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
