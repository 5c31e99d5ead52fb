"""Which parameters matter (local AD, Sobol/Morris) and the paper's tables beside our models: pure analyses."""

from .sensitivity import global_indices as global_indices
from .sensitivity import local_sensitivity as local_sensitivity
from .sensitivity import morris_indices as morris_indices
from .sensitivity import sobol_indices as sobol_indices
