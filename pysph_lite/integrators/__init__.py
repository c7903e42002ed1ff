"""Time integrators."""

from .base import Integrator, Rates
from .builtin import LeapfrogDKD, SymplecticEuler, VelocityVerlet

__all__ = ["Integrator", "LeapfrogDKD", "Rates", "SymplecticEuler", "VelocityVerlet"]
