"""Boundary conditions: periodic faces, virtual-particle walls, and open inlets and outlets."""

from .base import BoundaryCondition, is_wall_class, make_wall
from .open import (
    NonReflectingOutlet,
    OpenBoundary,
    ParabolicProfile,
    PressureBoundary,
    VelocityInlet,
)
from .periodic import PeriodicBoundary
from .walls import AdamiWall, AngularPulse, ExtrapolatedWall, FixedWall, WallBoundary

__all__ = ["AdamiWall", "AngularPulse", "BoundaryCondition", "ExtrapolatedWall", "FixedWall",
           "NonReflectingOutlet", "OpenBoundary", "ParabolicProfile", "PeriodicBoundary",
           "PressureBoundary", "VelocityInlet", "WallBoundary", "is_wall_class", "make_wall"]
