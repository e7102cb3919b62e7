"""Map and study columns of the classic grasp metrics: one array per metric, one row per pose.

:func:`metrics_columns` takes an analysed batch (a :class:`~planner.analysis.GraspBatch`,
one row per configuration) or the :class:`~planner.analysis.Analyzed` result of
:func:`planner.analysis.analyze` (one row per input pose; a pose that could not be
analysed gets NaN / None and its reason in ``metrics_message``) and returns
:data:`METRICS_COLUMNS` → array:

* float64 (NaN where undefined): ``eps_l1``, ``eps_linf``, ``wrench_volume``,
  ``sigma_min``, ``isotropy``, ``fc_margin`` (:mod:`planner.metrics.closure`);
* nullable bool (object arrays of True / False / None): ``force_closure`` (exact cones),
  ``force_closure_linearized``;
* ``metrics_message``: object array of str (why a value is missing, how a set is
  degenerate; "" when all is well).

With ``limit=True`` also ``eps_l1_exact`` (the exact-cone value) and its certified
bracket ``eps_l1_exact_lower``, ``eps_l1_exact_upper`` (:mod:`planner.metrics.limits`).
"""

from __future__ import annotations

import numpy as np

from planner.analysis import Analyzed, GraspBatch
from planner.metrics.compute import metrics_batch
from planner.metrics.result import MetricsBatch

METRICS_COLUMNS = ("eps_l1", "eps_linf", "force_closure", "force_closure_linearized",
                   "wrench_volume", "sigma_min", "isotropy", "fc_margin", "metrics_message")
LIMIT_COLUMNS = ("eps_l1_exact", "eps_l1_exact_lower", "eps_l1_exact_upper")
METRICS_TYPES = {**{c: "float64" for c in METRICS_COLUMNS + LIMIT_COLUMNS},
                 "force_closure": "bool", "force_closure_linearized": "bool",
                 "metrics_message": "string"}
FLOAT_SOURCES = {"eps_l1": "epsilon_l1", "eps_linf": "epsilon_linf", "wrench_volume": "volume",
                 "sigma_min": "sigma_min", "isotropy": "isotropy", "fc_margin": "margin"}


def _columns(mb: MetricsBatch, limit: bool) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {c: np.asarray(getattr(mb, f), dtype=float).copy()
                                  for c, f in FLOAT_SOURCES.items()}
    out["force_closure"] = mb.force_closure.copy()
    out["force_closure_linearized"] = mb.force_closure_linearized.copy()
    out["metrics_message"] = np.array(mb.messages, dtype=object)
    if limit:
        lims = mb.epsilon_l1_limit
        for c, f in zip(LIMIT_COLUMNS, ("value", "lower", "upper"), strict=True):
            out[c] = np.array([np.nan if x is None else getattr(x, f) for x in lims])
    return out


def metrics_columns(analysed, edges: int = 8, torque_scale=None, linf: bool = True,
                    limit: bool = False) -> dict[str, np.ndarray]:
    """The metrics columns of an analysed batch or of :func:`~planner.analysis.analyze`'s
    result (module docstring); edges, torque_scale, linf, limit as in
    :func:`planner.metrics.metrics_batch` (``limit`` off by default: maps want speed)."""
    if isinstance(analysed, GraspBatch):
        return _columns(metrics_batch(analysed, edges, torque_scale, limit, linf), limit)
    if not isinstance(analysed, Analyzed):
        raise TypeError("metrics_columns takes a GraspBatch or the result of "
                        "planner.analysis.analyze")
    n = len(analysed)
    names = METRICS_COLUMNS + (LIMIT_COLUMNS if limit else ())
    out = {c: (np.full(n, None, dtype=object) if METRICS_TYPES[c] in ("bool", "string")
               else np.full(n, np.nan)) for c in names}
    out["metrics_message"][:] = [e or "" for e in analysed.errors]
    if analysed.batch is not None and len(analysed.batch):
        cols = _columns(metrics_batch(analysed.batch, edges, torque_scale, limit, linf), limit)
        for c in names:
            out[c][analysed.index] = cols[c]
    return out
