"""Output hygiene for ``--json``: values JSON can hold (:func:`json_safe`: numbers or
null, never NaN/∞) and a stdout that C libraries cannot write into (:func:`quiet_stdout`:
OSQP's setup errors, qpOASES's banner print on file descriptor 1)."""

from __future__ import annotations

import contextlib
import math
import os
import sys

import numpy as np


def json_safe(x):
    """Numbers or null (never NaN/∞), arrays → lists, recursively."""
    if isinstance(x, np.ndarray):
        return [json_safe(v) for v in x.tolist()]
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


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
