"""Standard-output hygiene: C libraries that print on file descriptor 1 (OSQP's setup
errors, qpOASES's banner) would corrupt a ``--json`` output."""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def quiet_stdout():
    """Redirect file descriptor 1 to the null device for the block (Python's own
    ``sys.stdout`` is flushed first and restored after, also on exceptions)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):  # no real stdout: nothing to protect
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
