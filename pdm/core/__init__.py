"""The bottom layer: parameters, units, geometry, metric definitions, the motion integrals, errors.

Nothing here imports another layer of pdm; everything is a pure function or an immutable type (see
``docs/architecture.md``).
"""

from .lazy import lazy_exports

#: Exported name -> defining module, imported on first use (pdm.core.lazy: `import pdm` stays light).
_EXPORTS = {
    "ConfigError": ".errors",
    "UsageError": ".errors",
    "paper_geometry": ".geometry",
    "path_radius": ".geometry",
    "tilted_geometry": ".geometry",
    "Flag": ".flags",
    "Status": ".flags",
    "setup_jax": ".jaxsetup",
    "METRIC_NAMES": ".metrics",
    "STATUS": ".metrics",
    "Metrics": ".metrics",
    "describe_flags": ".metrics",
    "ContactParams": ".params",
    "ObjectParams": ".params",
    "Params": ".params",
    "PlatformParams": ".params",
    "SimulationParams": ".params",
    "TwinParams": ".params",
    "batch": ".params",
    "bounds_of": ".params",
    "get": ".params",
    "leaf_paths": ".params",
    "replace": ".params",
    "violations": ".params",
    "Trajectory": ".trajectory",
    "parse_quantity": ".units",
    "Axle": ".vehicle",
    "Collar": ".vehicle",
    "Payload": ".vehicle",
    "Vehicle": ".vehicle",
    "Wheel": ".vehicle",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
