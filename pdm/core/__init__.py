"""The bottom layer: parameters, units, geometry, metric definitions, the motion integrals, errors.

Nothing here imports another layer of pdm; everything is a pure function or an immutable type (see
``docs/architecture.md``).
"""

from .errors import ConfigError as ConfigError
from .errors import UsageError as UsageError
from .geometry import paper_geometry as paper_geometry
from .geometry import path_radius as path_radius
from .geometry import tilted_geometry as tilted_geometry
from .jaxsetup import setup_jax as setup_jax
from .metrics import METRIC_NAMES as METRIC_NAMES
from .metrics import STATUS as STATUS
from .metrics import Metrics as Metrics
from .metrics import describe_flags as describe_flags
from .params import ContactParams as ContactParams
from .params import ObjectParams as ObjectParams
from .params import Params as Params
from .params import PlatformParams as PlatformParams
from .params import SimulationParams as SimulationParams
from .params import TwinParams as TwinParams
from .params import batch as batch
from .params import get as get
from .params import leaf_paths as leaf_paths
from .params import replace as replace
from .params import violations as violations
from .trajectory import Trajectory as Trajectory
from .units import parse_quantity as parse_quantity
