"""Density schemes: summation (eq. 11) or continuity."""

from .base import DensityScheme
from .builtin import ContinuityDensity, SummationDensity

__all__ = ["ContinuityDensity", "DensityScheme", "SummationDensity"]
