"""Sweep specs (validated mappings) and their expansion into combinations: pure, no file access."""

from ..core.lazy import lazy_exports

#: Exported name -> defining module, imported on first use (pdm.core.lazy: `import pdm` stays light).
_EXPORTS = {
    "expand_spec": ".expand",
    "from_unit": ".expand",
    "salib_problem": ".expand",
    "sample_table": ".expand",
    "ParamSpec": ".spec",
    "SweepSpec": ".spec",
    "build_spec": ".spec",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
