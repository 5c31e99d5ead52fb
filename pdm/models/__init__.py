"""The fidelity levels (paper, rolling, twin, penalty) behind one protocol (:mod:`.protocol`), resolved by name
(:mod:`.registry`, metadata in :mod:`pdm.core.registry`), and the one batch engine (:mod:`.batch`)."""

from ..core.lazy import lazy_exports

#: Exported name -> defining module, imported on first use (pdm.core.lazy: `import pdm` stays light).
_EXPORTS = {
    "ANALYTIC_MODELS": ".batch",
    "MODELS": ".batch",
    "evaluate": ".batch",
    "jacobian": ".batch",
    "metrics": ".batch",
    "simulate": ".batch",
    "state_at": ".batch",
    "model": ".registry",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
