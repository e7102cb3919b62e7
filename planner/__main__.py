"""`python -m planner` is the `dmgrasp` command."""

from planner.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
