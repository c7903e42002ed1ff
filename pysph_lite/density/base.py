"""The :class:`DensityScheme` abstraction.

Contract
--------
``evaluate(ctx)`` is called once per force evaluation, after the boundary
conditions have set their virtual particles' velocities. A *summation*
scheme (``integrated = False``) returns the density ρ (kg/m³, shape (N,)) of
every particle; the simulation keeps it for the fluid particles. An
*integrated* scheme (``integrated = True``) returns dρ/dt (kg/m³/s, shape
(N,)), which the integrator advances.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import attrs
import numpy as np

from ..context import Evaluation


@attrs.frozen
class DensityScheme(ABC):
    """How particle densities are obtained."""

    #: True if :meth:`evaluate` returns dρ/dt to be integrated, False if it returns ρ.
    integrated: ClassVar[bool] = False

    @abstractmethod
    def evaluate(self, ctx: Evaluation) -> np.ndarray:
        """ρ (summation) or dρ/dt (integrated) for every particle, shape (N,)."""
