"""Viscous terms of the momentum equation."""

from .base import ViscosityModel
from .builtin import MorrisViscosity, StrainRateViscosity

__all__ = ["MorrisViscosity", "StrainRateViscosity", "ViscosityModel"]
