"""``python -m chasecam``: the same as the ``chasecam`` console script."""

import sys

from chasecam.app.cli import main

if __name__ == "__main__":  # not when a spawned child (the recorder's writer) imports it
    sys.exit(main())
