"""The tangency hooks of spatial point contacts for the interior-point method.

The NLP of a spatial hand tracks, per contact, the N_BRANCHES lowest local minima of the
margin function h(φ) (:mod:`planner.search.nlp`: a local reduction of the exact
semi-infinite test).  A solver point can still violate a minimum the NLP did not track; the
hooks (:class:`~planner.search.solvers.interface.SolverHooks`) close that gap inside the
interior-point loop:

* :func:`exact_hooks` — ``accept``: every trial point passes the exact cone test (all
  local minima of h, :func:`planner.dynamics.friction.spatial_margins`) with the rows'
  guard; ``refresh``: after every step the tracked tangency points move to the lowest
  local minima at the new point.  Every iterate is then exactly feasible.
* :func:`sampled_hooks` — the cheap first passes: the tracked points move to the lowest
  *sampled* minima (:func:`planner.dynamics.friction.sampled_tangent_angles`) at every
  trial point, which must stay strictly inside its rows with them; no exact test (the
  caller tests the end points), and a start whose barrier problem stalls stops.

Both read the problem data from the parameter rows (σ-scaled units) and come as Python
functions (the numpy loop) and as the ``layout`` of the same hooks in ``cone.c`` (the C
loop).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from planner.dynamics import friction
from planner.search.nlp import GUARD
from planner.search.problem import N_BRANCHES, Structure, param_table
from planner.search.solvers import SolverHooks
from planner.search.solvers.interface import Hook


@dataclass(frozen=True)
class _Functions:
    """The hooks of one structure as Python functions, and their layout for cone.c."""

    accept: Hook
    refresh: Hook
    track: Hook
    layout: np.ndarray


@cache
def _functions(st: Structure) -> _Functions:
    table = param_table(st)
    k = st.k

    def ellipsoids(X, P):
        v = table.unpack(P)
        f = X[:, :k]
        s2 = np.maximum(1.0 - np.einsum("ni,nij,nj->n", f, v["R"], f), 0.0)
        centres = v["c0"] + np.einsum("nick,nk->nic", v["Cf"], f)
        return v, centres, s2[:, None, None, None] * v["G0"]

    def accept(X, P):
        v, c, G = ellipsoids(X, P)
        return friction.spatial_margins(c, G, v["nrm"], v["mu"]).min(axis=-1) > GUARD

    def refresh(X, P):
        v, c, G = ellipsoids(X, P)
        v["phi0"] = friction.tangent_angles(c, G, v["nrm"], v["mu"], N_BRANCHES)
        return table.pack(v)

    def track(X, P):
        v, c, G = ellipsoids(X, P)
        v["phi0"] = friction.sampled_tangent_angles(c, G, v["nrm"], v["mu"], N_BRANCHES)
        return table.pack(v)

    off = table.offsets
    layout = np.array([st.n, k, N_BRANCHES] + [off[name][0] for name in
                                               ("R", "c0", "Cf", "G0", "nrm", "mu", "phi0")])
    layout.flags.writeable = False
    return _Functions(accept=accept, refresh=refresh, track=track, layout=layout)


def exact_hooks(st: Structure) -> SolverHooks:
    """Every trial point exactly feasible, the tracked points at the lowest exact minima
    (module docstring)."""
    fn = _functions(st)
    return SolverHooks(accept=fn.accept, refresh=fn.refresh, layout=fn.layout, guard=GUARD)


def sampled_hooks(st: Structure, problem) -> SolverHooks:
    """The first passes' hooks for ``problem`` (module docstring): the tracked points at
    the lowest sampled minima, every trial point strictly inside its rows with them
    (:func:`track_accept`), stalled barrier problems stopped."""
    fn = _functions(st)
    return SolverHooks(accept=track_accept(problem, fn.track), refresh=fn.track,
                       layout=fn.layout, guard=GUARD, sampled=True, stall=True)


def track_accept(problem, track: Hook) -> Hook:
    """The numpy twin of the C loop's sampled test of a trial point: with the tracked
    tangency points moved by ``track``, every row of g strictly inside its bounds."""
    lo, hi = problem.lbg, problem.ubg

    def accept(X, P):
        _, g = problem.fg(X, track(X, P))
        g = g.reshape(len(X), -1)
        with np.errstate(invalid="ignore"):
            return ((g - lo > 0) | ~np.isfinite(lo)).all(axis=1) & \
                ((hi - g > 0) | ~np.isfinite(hi)).all(axis=1)

    return accept


__all__ = ["exact_hooks", "sampled_hooks", "track_accept"]
