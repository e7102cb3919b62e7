"""Progress bars for long work (tqdm): a bar on a terminal, a few log lines elsewhere."""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress(total: int, label: str, quiet: bool = False, unit: str = "pose"):
    """A tqdm bar over ``total`` items (``with progress(n, "map") as bar: bar.update(k)``);
    nothing when ``quiet``.  On a non-terminal stream it refreshes at most every 10 s."""
    tty = sys.stderr.isatty()
    return tqdm(total=total, desc=label, unit=unit, disable=quiet, file=sys.stderr,
                mininterval=0.2 if tty else 10.0, dynamic_ncols=tty, leave=tty)
