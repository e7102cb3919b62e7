"""``python -m planner.cli`` is the ``dmgrasp`` command."""

import sys

from planner.cli import main

if __name__ == "__main__":
    sys.exit(main())
