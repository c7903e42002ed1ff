"""Boundary conditions: periodic faces and virtual-particle walls."""

from .base import BoundaryCondition
from .periodic import PeriodicBoundary
from .walls import AdamiWall, ExtrapolatedWall, FixedWall, WallBoundary

__all__ = ["AdamiWall", "BoundaryCondition", "ExtrapolatedWall", "FixedWall",
           "PeriodicBoundary", "WallBoundary"]
