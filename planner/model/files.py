"""Files in and out: input files that must exist, output paths checked before any work
(so an unwritable folder or file costs nothing), and the outputs of an earlier run.

The rule for an output folder that was used before: a command's outputs in it are exactly
the files its summary lists.  When a command writes into the folder again, the files the
earlier summary listed that the new run did not write are removed
(:func:`replace_outputs`); files no summary lists (the user's own) are never touched.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

from planner.errors import InvalidInputError


def missing_file(path) -> str | None:
    """Why ``path`` cannot be read as a file — "does not exist" or "is a folder, not a
    file" — or None when it is an existing file."""
    p = Path(path)
    if p.is_dir():
        return "is a folder, not a file"
    if not p.is_file():
        return "does not exist"
    return None


def output_path(path, field: str = "out") -> Path:
    """An output path as given: an empty or blank name (which would mean the current
    folder) is refused."""
    if path is None or (isinstance(path, str) and not path.strip()):
        raise InvalidInputError(f"{field} {path!r} is empty; give a folder or file name")
    return Path(path)


def _replaceable(p: Path, field: str) -> None:
    """An existing output file can be written over (opened for appending, not changed)."""
    if p.is_dir():
        raise InvalidInputError(f"{field} {p}: is a folder where a file will be written; "
                                "move it or choose another output path")
    if not p.exists():
        return
    try:
        with open(p, "a"):
            pass
    except OSError as exc:
        raise InvalidInputError(f"{field} {p}: cannot write over it ({exc.strerror or exc}); "
                                "make it writable or choose another output path") from None


def writable_folder(path, field: str = "out", files: Iterable[str] = ()) -> Path:
    """Create ``path`` if needed and check that files can be written in it, and that the
    existing ones among ``files`` (names in it) can be written over.

    Raises :class:`InvalidInputError` naming the field, the path and the fix.
    """
    p = output_path(path, field)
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
    for name in files:
        _replaceable(p / name, field)
    return p


def writable_file(path, field: str = "path", example: str = "out.html") -> Path:
    """Check an output file name before any work: not empty, not a folder, its folder
    writable (created if missing), an existing file writable."""
    p = output_path(path, field)
    if p.is_dir():
        raise InvalidInputError(f"{field} {p}: is a folder; give a file name such as "
                                f"{p / example}")
    writable_folder(p.parent if str(p.parent) else ".", field)
    _replaceable(p, field)
    return p


def listed_outputs(folder, summary: str = "summary.json") -> list[str]:
    """The files the summary of an earlier run in ``folder`` lists: the strings of its
    "files" and "figures" entries (lists, or dictionaries of lists); paths relative to
    the folder.  An unreadable or foreign summary lists nothing."""
    try:
        data = json.loads((Path(folder) / summary).read_text())
    except (OSError, ValueError):
        return []
    if not isinstance(data, dict):
        return []
    names: list[str] = []
    for key in ("files", "figures"):
        v = data.get(key)
        groups = v.values() if isinstance(v, dict) else [v]
        for g in groups:
            if isinstance(g, list):
                names += [x for x in g if isinstance(x, str)]
    return names


def replace_outputs(folder, written: Iterable[str], summary: str = "summary.json"
                    ) -> list[str]:
    """Remove the files the earlier summary in ``folder`` lists that this run did not
    write (``written``: the new run's files, relative paths); call it before the new
    summary is written.  Only regular files inside the folder are removed; returns them."""
    root = Path(folder).resolve()
    keep = {os.path.normpath(w) for w in written} | {summary}
    removed = []
    for name in listed_outputs(folder, summary):
        if os.path.normpath(name) in keep:
            continue
        raw = root / name
        p = raw.resolve()
        if raw.is_symlink() or root not in p.parents or not p.is_file():
            continue
        try:
            p.unlink()
        except OSError:
            continue
        removed.append(name)
    return removed


def snapshot(folder) -> dict[str, tuple[int, int, int]]:
    """(mtime [ns], size [B], inode) of every file below ``folder`` by relative path —
    with :func:`written_since`, the files a run wrote."""
    root = Path(folder)
    out = {}
    for p in root.rglob("*"):
        try:
            if p.is_file():
                st = p.stat()
                out[p.relative_to(root).as_posix()] = (st.st_mtime_ns, st.st_size, st.st_ino)
        except OSError:
            continue
    return out


def written_since(folder, before: dict[str, tuple[int, int, int]]) -> list[str]:
    """Files below ``folder`` created or changed since the :func:`snapshot` ``before``."""
    now = snapshot(folder)
    return sorted(k for k, v in now.items() if before.get(k) != v)
