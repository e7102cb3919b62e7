"""Optional column groups of a study file (``metrics``, ``capability``): one reader.

A group is switched on by ``KEY = true`` or a ``[KEY]`` table of options, before the
first ``[table]`` of the file (TOML puts a key written after a header inside that table,
which is refused with the fix); its libraries are checked before any work.
"""

from __future__ import annotations

from planner.errors import ModelFileError
from planner.optional import first_missing
from planner.options import show


def option_value(file: str, data: dict, key: str, form: str, keys: tuple[str, ...]
                 ) -> bool | dict:
    """The group's value in a parsed study file: True / False, or its table (only
    ``keys``).

    Raises
    ------
    ModelFileError
        Naming the field, the value and the fix.
    """
    for table in ("grid", "workspace", "run"):
        if isinstance(data.get(table), dict) and key in data[table]:
            raise ModelFileError(f"{file}: {table}.{key} is not a key of [{table}]; write "
                                 f"{key} = true before the first [table] of the file, or a "
                                 f"[{key}] table")
    value = data.get(key, False)
    if isinstance(value, bool):
        return value
    if not isinstance(value, dict):
        raise ModelFileError(f"{file}: {key} must be true, false or a table, got "
                             f"{show(value)}; write {form}")
    bad = sorted(set(value) - set(keys))
    if bad:
        raise ModelFileError(f"{file}: {key}.{bad[0]} is not a key of [{key}] (keys: "
                             f"{', '.join(keys)})")
    return value


def check_available(file: str, key: str, what: str, modules: tuple[str, ...],
                    extra: str) -> None:
    """Refuse a study whose ``what`` columns need a module of ``modules`` that is not
    installed, with the extra that installs them."""
    name = first_missing(modules)
    if name is not None:
        raise ModelFileError(f"{file}: {key}: the {what} columns need the module {name!r}: "
                             f"pip install \"dmgrasp[{extra}]\" (or remove {key} from the "
                             "study file)")
