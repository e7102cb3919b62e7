"""Names of a package imported on first use (PEP 562).

A package whose names pull in heavy imports (Qhull, an SQP, MuJoCo) keeps ``import
planner`` light: its ``__init__`` lists them with the module each comes from and installs
the ``__getattr__`` and ``__dir__`` of :func:`lazy_names`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from importlib import import_module
from typing import Any


def lazy_names(namespace: dict[str, Any], table: Mapping[str, str],
               submodules: tuple[str, ...] = ()
               ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module ``__getattr__`` and ``__dir__`` of the package whose globals are
    ``namespace``: a name of ``table`` (name → the module that defines it) is imported on
    first use and kept in the namespace; a name of ``submodules`` is that subpackage."""
    package = namespace["__name__"]

    def __getattr__(name: str) -> Any:
        if name in submodules:  # the subpackage, as when it was imported eagerly
            return import_module(f"{package}.{name}")
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(table) | set(submodules))

    return __getattr__, __dir__


__all__ = ["lazy_names"]
