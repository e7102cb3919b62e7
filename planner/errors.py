"""Exception hierarchy of dmgrasp.

Every error the planner raises on purpose derives from :class:`PlannerError`, and every
message says what was wrong and what to change.  Callers that only want to know *whether*
something went wrong catch ``PlannerError``; the CLI turns it into a one-line message and a
non-zero exit status.
"""

from __future__ import annotations


class PlannerError(Exception):
    """Root of every error raised deliberately by dmgrasp."""


class ModelFileError(PlannerError, ValueError):
    """A hand/object spec file or URDF is missing, malformed or inconsistent.

    The message names the file and the offending field (e.g. ``fingers[1].torque_limits``).
    """


class InvalidInputError(PlannerError, ValueError):
    """A numerical input (position, gravity, f̂_I, ...) is out of its valid range."""


class UnreachablePoseError(PlannerError):
    """No joint configuration of a finger reaches the contact required by an object pose."""


class JointLimitError(UnreachablePoseError):
    """The contact is reachable only by violating a joint limit or the chosen elbow branch."""


class SingularGraspError(PlannerError):
    """A matrix that the method must invert is (numerically) rank deficient.

    Attributes
    ----------
    matrix:
        Name of the rank-deficient matrix (e.g. ``"Gamma_F Gamma_F^T"``).
    condition:
        Its condition number (``inf`` when exactly singular).
    """

    def __init__(self, message: str, matrix: str = "", condition: float = float("inf")):
        super().__init__(message)
        self.matrix = matrix
        self.condition = condition


class OverconstrainedGraspError(SingularGraspError):
    """The contacts constrain the hand–object system so much that the object cannot be
    accelerated in every direction (e.g. three 3-joint fingers with soft-finger contacts).

    Attributes
    ----------
    mobility: degrees of freedom the grasp leaves the object (< m).
    status: "over-constrained" (what the CLI and the tables report).
    """

    status = "over-constrained"

    def __init__(self, message: str, mobility: int = 0):
        super().__init__(message, "D_B", float("inf"))
        self.mobility = mobility


class UnderactuatedGraspError(SingularGraspError):
    """The actuation cannot accelerate the object in every direction (rank Γ_B N < m) or
    produce every internal force (rank Γ_F < k) at this configuration — a hand with
    passive joints or too few actuators (:mod:`planner.dynamics.reach`).

    Attributes
    ----------
    reach: the :class:`~planner.dynamics.reach.Reach` (ranks and bases);
    status: "under-actuated".
    """

    status = "under-actuated"

    def __init__(self, message: str, reach=None):
        super().__init__(message, "Gamma_B N", float("inf"))
        self.reach = reach


class InfeasibleFrictionError(PlannerError):
    """No internal force makes every fingertip-force ellipsoid lie inside its friction cone."""


class MissingDependencyError(PlannerError, ImportError):
    """An optional dependency a feature needs is not installed; the message names the
    ``pip install`` command (:func:`planner.optional.require_optional`)."""


class SolverError(PlannerError):
    """A numerical solver failed; ``stats`` holds the solver's raw statistics."""

    def __init__(self, message: str, stats: dict | None = None):
        super().__init__(message)
        self.stats = stats or {}


def error_status(reason: str | None) -> str:
    """The status of a row whose configuration could not be analysed, from its reason
    ("ErrorType: message"): "over-constrained" or "under-actuated" for those grasps,
    else "error"."""
    for cls in (OverconstrainedGraspError, UnderactuatedGraspError):
        if reason and reason.startswith(cls.__name__):
            return cls.status
    return "error"


def is_unreachable(reason: str | None) -> bool:
    """True when a row's reason ("ErrorType: message") is a pose the hand cannot reach
    (:class:`UnreachablePoseError`, :class:`JointLimitError`) — a fact of the workspace,
    not a failure of the analysis."""
    return reason is not None and reason.startswith((UnreachablePoseError.__name__,
                                                 JointLimitError.__name__))
