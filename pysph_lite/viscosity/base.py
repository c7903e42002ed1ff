"""The :class:`ViscosityModel` abstraction.

Contract
--------
``acceleration(ctx)`` returns the viscous acceleration of every particle,
shape (N, d), m/s², computed from ``ctx.particles`` (with virtual particles'
velocities already set by the boundary conditions) and ``ctx.pairs``. Called
once per force evaluation, after the equation of state. ``max_kinematic(rho)``
gives the largest kinematic viscosity (m²/s) for the viscous time-step limit
``dt <= 0.125 h²/ν``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import attrs
import numpy as np

from ..context import Evaluation
from ..validators import positive


@attrs.frozen
class ViscosityModel(ABC):
    """A discretisation of the viscous term of the momentum equation.

    Parameters
    ----------
    mu:
        Dynamic viscosity, Pa·s (the paper's μ = 10⁻³ for water).
    """

    mu: float = attrs.field(validator=positive)

    @abstractmethod
    def acceleration(self, ctx: Evaluation) -> np.ndarray:
        """Viscous acceleration, shape (N, d), m/s²."""

    def max_kinematic(self, rho: np.ndarray) -> float:
        """Largest μ/ρ over the given densities, m²/s."""
        return float(self.mu / np.min(rho))
