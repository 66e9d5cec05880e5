"""``python -m chasecam``: the same as the ``chasecam`` console script."""

import sys

from chasecam.app.cli import main

sys.exit(main())
