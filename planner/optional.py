"""Optional dependencies: one check, one message.

dmgrasp's core needs numpy, CasADi, pinocchio and qpsolvers; the rest lives in extras
(``pip install 'dmgrasp[EXTRA]'``: plots, study, view, capability, trajectory, mujoco,
metrics).  :func:`require_optional` imports one of them where it is needed and turns its
absence into a :class:`~planner.errors.PlannerError` (by default
:class:`~planner.errors.MissingDependencyError`) whose one line says what needs it and the
command that installs it.
"""

from __future__ import annotations

from importlib import import_module
from types import ModuleType

from planner.errors import MissingDependencyError, PlannerError


def require_optional(module: str, purpose: str, install: str,
                     error: type[PlannerError] = MissingDependencyError) -> ModuleType:
    """Import ``module`` (e.g. "mujoco", "scipy.spatial") or raise ``error`` with
    "{purpose}: {module} is not installed; {install}"."""
    try:
        return import_module(module)
    except ImportError:
        raise error(f"{purpose}: {module.split('.')[0]} is not installed; {install}") from None


def has_optional(module: str) -> bool:
    """True when ``module`` can be imported."""
    try:
        import_module(module)
    except ImportError:
        return False
    return True


def first_missing(modules) -> str | None:
    """The first of ``modules`` that cannot be imported, or None."""
    return next((m for m in modules if not has_optional(m)), None)
