"""Which parameters matter (local AD, Sobol/Morris) and the paper's tables beside our models: pure analyses."""

from ..core.lazy import lazy_exports

#: Exported name -> defining module, imported on first use (pdm.core.lazy: `import pdm` stays light).
_EXPORTS = {
    "global_indices": ".sensitivity",
    "local_sensitivity": ".sensitivity",
    "morris_indices": ".sensitivity",
    "sobol_indices": ".sensitivity",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
