"""Every file pdm reads or writes: configs and specs (strict YAML), measurement CSVs, the paper's reference
tables, the shipped examples, and the results store. Nothing else in pdm touches files."""

from .config import load_config as load_config
from .measurements import read_data as read_data
from .measurements import read_summary as read_summary
from .measurements import read_trajectory as read_trajectory
from .specs import load_spec as load_spec
from .store import load_results as load_results
