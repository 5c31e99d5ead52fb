"""What a person looks at: run figures, the sensitivity report (HTML), fit reports, snapshots. ``render``
functions return text or PNG bytes; writing goes through :mod:`pdm.io`."""

from ..core.lazy import lazy_exports

#: Exported name -> defining module, imported on first use (pdm.core.lazy: `import pdm` stays light).
_EXPORTS = {
    "render": ".html",
    "write_report": ".html",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
