"""Build the manual: ``python scripts/build_docs.py [--clean]`` (docs/README.md).

Runs ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` with this
interpreter (install the ``docs`` extra first: ``pip install ".[docs]"``); ``--clean``
removes the build and the generated pages first, so that every example and notebook runs
again.  Exit status: Sphinx's.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clean", action="store_true",
                    help="remove docs/_build and docs/_generated first")
    args = ap.parse_args(argv)
    if args.clean:
        for d in ("_build", "_generated"):
            shutil.rmtree(ROOT / "docs" / d, ignore_errors=True)
    env = dict(os.environ, MPLBACKEND="Agg")
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html",
           str(ROOT / "docs"), str(ROOT / "docs" / "_build" / "html")]
    rc = subprocess.call(cmd, cwd=ROOT, env=env)
    if rc == 0:
        print(f"the manual: {ROOT / 'docs' / '_build' / 'html' / 'index.html'}")
    return rc


if __name__ == "__main__":
    sys.exit(main())
