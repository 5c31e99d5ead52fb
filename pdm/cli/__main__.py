"""``python -m pdm.cli``: the same as the ``pdm-sim`` command."""

import sys

from . import main

sys.exit(main())
