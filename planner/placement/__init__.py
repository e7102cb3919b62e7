"""Grasp placement (``dmgrasp place``): the object pose that maximizes the optimal w̄_G*,
by an SQP on the outer problem with the inner full search's exact sensitivities.

:mod:`~planner.placement.region` (the pose set Θ), :mod:`~planner.placement.outer` (the
outer problem and :func:`place`), :mod:`~planner.placement.sqp` (the SQP),
:mod:`~planner.placement.result` (:class:`Placement`, its statuses and certificate),
:mod:`~planner.placement.report` (its files).
"""

from planner.placement.outer import place
from planner.placement.region import Region
from planner.placement.result import PlaceCertificate, Placement, PlaceStatus

__all__ = ["place", "Placement", "PlaceCertificate", "PlaceStatus", "Region"]
