"""The opt-in metrics columns of a study: the classic grasp metrics of every row's pose.

Study file (top level, before the first ``[table]``, or as its own table)::

    metrics = true                   # GraspIt!'s conventions: 8 edges, torques / the
                                     # object's largest radius
    # or
    [metrics]
    edges = 16                       # edges of the linearized cones, 3 … 256 (spatial)
    torque_scale = 0.05              # ρ [m], or "object" (default: the largest radius)
    limit = true                     # also the exact-cone ε_L1 and its certified bracket

``metrics.torque_scale`` is the metrics' length ρ [m] that torques are divided by; the
grid key ``torque_scale`` (and the table column of that name) is the factor on the hand's
torque limits — two different things.

Every row then carries :data:`planner.metrics.columns.METRICS_COLUMNS` (with ``limit``
also :data:`~planner.metrics.columns.LIMIT_COLUMNS`) — ``eps_l1``, ``eps_linf``,
``force_closure``, ``force_closure_linearized``, ``wrench_volume``, ``sigma_min``,
``isotropy``, ``fc_margin``, ``metrics_message`` — of its pose with the variant's object
and μ (:func:`planner.metrics.columns.metrics_columns`, the numbers of ``dmgrasp metrics``
there).  They are a property of the contacts, not of the search: every method, objective,
friction safety and gravity case of a pose has the same values, and a pose without a
feasible internal force keeps them.  A pose that cannot be analysed has null metrics and
its reason in ``metrics_message``; so does a chunk whose metrics fail (the rows keep their
search results).

The option is part of the study's digest (only when on: studies without it keep their
digest), so a results folder is never resumed with columns it does not have; the manifest
records it for the schema check of every chunk (:mod:`planner.studies.folder`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from planner.analysis import analyze
from planner.errors import InvalidInputError, ModelFileError
from planner.maps.grid import metric_cells
from planner.metrics.columns import LIMIT_COLUMNS, METRICS_COLUMNS, METRICS_TYPES, metrics_columns
from planner.metrics.wrenches import parse_edges, parse_torque_scale
from planner.options import show
from planner.studies.column_options import check_available as check_columns
from planner.studies.column_options import option_value

KEY = "metrics"
KEYS = ("edges", "torque_scale", "limit")
DEPENDENCIES = ("scipy", "clarabel")  # the optional group dmgrasp[metrics]
FORM = ("metrics = true, or a [metrics] table with edges = N (3 … 256), torque_scale = "
        "ρ [m] or \"object\", limit = true | false")


@dataclass(frozen=True)
class MetricsOption:
    """The metrics columns of a study (module docstring): edges N, torque_scale ρ [m]
    (None: the object's largest radius), limit (the exact-cone ε_L1 columns)."""

    edges: int = 8
    torque_scale: float | None = None
    limit: bool = False

    @property
    def columns(self) -> tuple[str, ...]:
        return METRICS_COLUMNS + (LIMIT_COLUMNS if self.limit else ())

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict | None) -> MetricsOption | None:
        """The option a manifest records (None: no metrics columns)."""
        return None if d is None else cls(**d)


def types(option: MetricsOption | None) -> dict[str, str]:
    """Column → Arrow type alias of the option's columns (none when off)."""
    return {} if option is None else {c: METRICS_TYPES[c] for c in option.columns}


def parse_option(file: str, data: dict) -> MetricsOption | None:
    """The metrics option of a parsed study file, or None (off).

    Raises
    ------
    ModelFileError
        Naming the field, the value and the fix (also for ``metrics`` written inside
        another table, which TOML does when it follows a ``[table]`` header).
    """
    value = option_value(file, data, KEY, FORM, KEYS)
    if isinstance(value, bool):
        return MetricsOption() if value else None
    edges = value.get("edges", 8)
    rho = value.get("torque_scale", "object")
    limit = value.get("limit", False)
    for name, v in (("edges", edges), ("torque_scale", rho)):
        if name == "torque_scale" and v == "object":
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ModelFileError(f"{file}: {KEY}.{name} must be a number, got {show(v)}"
                                 + ("; or \"object\" (the object's largest radius)"
                                    if name == "torque_scale" else ""))
    if not isinstance(limit, bool):
        raise ModelFileError(f"{file}: {KEY}.limit must be true or false, got {show(limit)}")
    try:
        return MetricsOption(parse_edges(edges),
                             None if rho == "object" else parse_torque_scale(rho), limit)
    except InvalidInputError as exc:
        raise ModelFileError(f"{file}: {KEY}.{exc}") from None


def check_available(file: str) -> None:
    """Refuse a study with metrics columns before any work when their libraries are
    missing."""
    check_columns(file, KEY, "metrics", DEPENDENCIES, "metrics")


def chunk_metrics(hand, points: np.ndarray, gravity, option: MetricsOption,
                  analysed=None) -> list[dict]:
    """The metrics cells of every point of a chunk (column → value; floats, True / False,
    str; None where undefined); ``analysed``: the chunk's poses as the searches analysed
    them (:attr:`planner.maps.poses.PoseResults.analysed`; analysed here when None).
    Never raises: a failure is null metrics and the reason."""
    try:
        an = analyze(hand, points, gravity=gravity) if analysed is None else analysed
        cols = metrics_columns(an, option.edges, option.torque_scale, limit=option.limit)
    except Exception as exc:  # noqa: BLE001 - e.g. Qhull or a solver: recorded in the rows
        return [null_cells(option, f"internal error: {type(exc).__name__}: {exc}")
                for _ in range(len(points))]
    return [metric_cells(cols, i, option.columns) for i in range(len(points))]


def null_cells(option: MetricsOption, message: str) -> dict:
    """The cells of a row without metrics, with the reason."""
    return {c: (message if c == "metrics_message" else None) for c in option.columns}


__all__ = ["KEY", "METRICS_COLUMNS", "MetricsOption", "check_available",
           "chunk_metrics", "null_cells", "parse_option", "types"]
