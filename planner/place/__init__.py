"""Grasp placement (``dmgrasp place``): the object pose that maximizes the optimal w̄_G*,
by an SQP on the outer problem with the inner full search's exact sensitivities."""

from planner.place.placement import PlaceCertificate, Placement, Region, place

__all__ = ["place", "Placement", "PlaceCertificate", "Region"]
