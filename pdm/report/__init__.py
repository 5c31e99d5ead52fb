"""What a person looks at: run figures, the sensitivity report (HTML), fit reports, snapshots. ``render``
functions return text or PNG bytes; writing goes through :mod:`pdm.io`."""

from .html import render as render
from .html import write_report as write_report
