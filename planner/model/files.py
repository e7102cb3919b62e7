"""Output folders: checked before any work is done, so an unwritable folder costs nothing."""

from __future__ import annotations

import os
from pathlib import Path

from planner.errors import InvalidInputError


def writable_folder(path, field: str = "out") -> Path:
    """Create ``path`` if needed and check that files can be written in it.

    Raises :class:`InvalidInputError` naming the field, the path and the fix.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InvalidInputError(f"{field} {p}: is a file, not a folder; give a folder path")
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / f".dmgrasp-write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise InvalidInputError(f"{field} {p}: cannot write there ({exc.strerror or exc}); "
                                "choose a writable folder") from None
    return p
