"""Every file pdm reads or writes: configs and specs (strict YAML), measurement CSVs, the paper's reference
tables, the shipped examples, and the results store. Nothing else in pdm touches files."""

from ..core.lazy import lazy_exports

#: Exported name -> defining module, imported on first use (pdm.core.lazy: `import pdm` stays light).
_EXPORTS = {
    "load_config": ".config",
    "read_data": ".measurements",
    "read_summary": ".measurements",
    "read_trajectory": ".measurements",
    "load_spec": ".specs",
    "load_results": ".store",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
