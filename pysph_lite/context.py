"""What every component sees during one force evaluation."""

from __future__ import annotations

from typing import TYPE_CHECKING

import attrs
import numpy as np

from .pairs import Pairs
from .particles import Particles

if TYPE_CHECKING:
    from .boundaries.base import BoundaryCondition
    from .eos.base import EquationOfState
    from .kernels.base import Kernel
    from .neighbours import Box


@attrs.define(eq=False)
class Evaluation:
    """The state of one right-hand-side evaluation.

    Built by :class:`~pysph_lite.simulation.Simulation` after the neighbour
    update and handed, in turn, to the boundary conditions, the density
    scheme, the equation of state and the viscosity model.

    Attributes
    ----------
    particles:
        The particle set; positions are those of the evaluation (for a
        leapfrog step, the half-step positions).
    pairs:
        Interacting pairs and their kernel values (None on the compiled fast
        path, whose pair loops keep their own lists).
    kernel, h:
        The kernel and the smoothing length (m).
    t:
        Time of the evaluation, s.
    body_force:
        Acceleration applied to the fluid, shape (d,), m/s².
    eos:
        The equation of state.
    box:
        Periodic axes of the domain.
    boundaries:
        The boundary conditions, in the order they were given.
    fast:
        True when the evaluation runs on the compiled fast path.
    """

    particles: Particles
    pairs: Pairs | None
    kernel: Kernel
    h: float
    t: float
    body_force: np.ndarray
    eos: EquationOfState
    box: Box
    boundaries: tuple[BoundaryCondition, ...] = ()
    fast: bool = False

    @property
    def volume(self) -> np.ndarray:
        """Particle volumes m/ρ."""
        return self.particles.m / self.particles.rho
