"""The opt-in capability columns of a study: the exact acceleration capability set of every
row, at the internal force that row's search chose.

Study file (top level, before the first ``[table]``, or as its own table)::

    capability = true                # linear cones (planar: exact edges; spatial: 8 facets)
    # or
    [capability]
    cones = "exact"                  # linear | linear:N (3 … 256) | exact

Every row then carries :data:`planner.capability.columns.CAPABILITY_COLUMNS` —
``guaranteed_linear`` [m/s²], ``guaranteed_angular`` [rad/s²], ``capability_radius``
(normalized) — of the capability set with box torques, the true friction cones (μ, not
μ(1 − friction safety)) and f_I held at the row's own ``f_I`` (the basis or the full
search result of that row): :func:`planner.capability.columns.configuration_columns`.
A row that is not feasible has no internal force, hence null columns; a feasible row
whose set cannot be computed has null columns and ``capability: <reason>`` in ``error``.

The option is part of the study's digest (only when on: studies without it keep their
digest), so a results folder is never resumed with columns it does not have; the
manifest records it for the schema check of every chunk (:mod:`planner.studies.folder`).
"""

from __future__ import annotations

import numpy as np

from planner.analysis import analyze
from planner.capability.columns import (
    CAPABILITY_COLUMNS,
    CAPABILITY_TYPES,
    DEPENDENCIES,
    CapabilityColumns,
    configuration_columns,
)
from planner.capability.problem import parse_cones
from planner.errors import InvalidInputError, ModelFileError
from planner.studies.column_options import check_available as check_columns
from planner.studies.column_options import option_value

KEY = "capability"
DEFAULT_CONES = "linear"
FORM = ('capability = true, or a [capability] table with cones = "linear" | "linear:N" | '
        '"exact"')


def normalized_cones(text) -> str:
    """A cone model as one canonical string ("exact" or "linear:N"; planar hands use their
    two exact edges whatever N is)."""
    c = parse_cones(text)
    return "exact" if c.kind == "exact" else f"linear:{c.facets}"


def parse_option(file: str, data: dict) -> str | None:
    """The capability option of a parsed study file → canonical cones, or None (off).

    Raises
    ------
    ModelFileError
        Naming the field, the value and the fix (also for ``capability`` written inside
        another table, which TOML does when it follows a ``[table]`` header).
    """
    value = option_value(file, data, KEY, FORM, ("cones",))
    if isinstance(value, bool):
        return normalized_cones(DEFAULT_CONES) if value else None
    try:
        return normalized_cones(value.get("cones", DEFAULT_CONES))
    except InvalidInputError as exc:
        raise ModelFileError(f"{file}: {KEY}.{exc}") from None


def check_available(file: str) -> None:
    """Refuse a study with capability columns before any work when the optional
    libraries are missing."""
    check_columns(file, KEY, "capability", DEPENDENCIES, "capability")


def chunk_capability(hand, points: np.ndarray, gravity, results: dict, cones: str
                     ) -> dict[tuple, dict[int, CapabilityColumns]]:
    """The capability columns of every feasible row of a chunk.

    results: the chunk's search results, key (safety, "basis") or (safety, "full",
    objective) → one :class:`~planner.search.result.SolveResult` (or None) per point.
    Returns key → {point index → :class:`CapabilityColumns`} for the feasible rows (the
    others have null columns).  A configuration is computed once per distinct f_I.
    """
    an = analyze(hand, points, gravity=gravity)
    where = {int(i): j for j, i in enumerate(an.index)}
    done: dict[tuple, CapabilityColumns] = {}
    out: dict[tuple, dict[int, CapabilityColumns]] = {}
    for key, res in results.items():
        cols = out.setdefault(key, {})
        for i, r in enumerate(res):
            if r is None or not r.feasible or r.f_I is None:
                continue
            f_I = tuple(float(v) for v in r.f_I)
            if (i, f_I) not in done:
                done[(i, f_I)] = _one(an, where.get(i), i, cones, f_I)
            cols[i] = done[(i, f_I)]
    return out


def _one(an, j: int | None, i: int, cones: str, f_I: tuple) -> CapabilityColumns:
    """The columns of point i (batch index j) at f_I; a failure is recorded, never raised
    (the row keeps its search result)."""
    if j is None:
        return CapabilityColumns(None, None, None, f"the pose could not be analysed again "
                                 f"({an.errors[i]})")
    try:
        return configuration_columns(an.batch.one(j), cones, f_I)
    except Exception as exc:  # noqa: BLE001 - e.g. Qhull or LAPACK: recorded in the row
        return CapabilityColumns(None, None, None, f"internal error: {type(exc).__name__}: "
                                 f"{exc}")


__all__ = ["CAPABILITY_COLUMNS", "CAPABILITY_TYPES", "KEY", "chunk_capability", "check_available",
           "normalized_cones", "parse_option"]
