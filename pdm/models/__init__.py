"""The fidelity levels (paper, rolling, twin) behind one interface, and the one batch engine."""

from .batch import ANALYTIC_MODELS as ANALYTIC_MODELS
from .batch import MODELS as MODELS
from .batch import evaluate as evaluate
from .batch import jacobian as jacobian
from .batch import metrics as metrics
from .batch import simulate as simulate
from .batch import state_at as state_at
