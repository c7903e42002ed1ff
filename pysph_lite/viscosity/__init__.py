"""Viscous terms of the momentum equation."""

from .base import ViscosityModel
from .builtin import CorrectedStrainRateViscosity, MorrisViscosity, StrainRateViscosity

__all__ = ["CorrectedStrainRateViscosity", "MorrisViscosity", "StrainRateViscosity",
           "ViscosityModel"]
