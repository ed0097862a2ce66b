"""``python -m atn_viz``: the same as the ``atn-viz`` command."""

import sys

from atn_viz.cli import main

sys.exit(main())
