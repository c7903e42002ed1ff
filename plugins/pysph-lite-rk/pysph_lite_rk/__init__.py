"""Explicit Runge-Kutta integrators, as a pysph_lite plugin."""

from .integrators import RK4, SSPRK3, ExplicitRungeKutta

__all__ = ["RK4", "SSPRK3", "ExplicitRungeKutta"]
