"""``python -m atn_viz.cli``: the same as the ``atn-viz`` command."""

import sys

from atn_viz.cli import main

sys.exit(main())
