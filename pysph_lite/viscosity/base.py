"""The :class:`ViscosityModel` abstraction.

Contract
--------
A viscosity model contributes :class:`~pysph_lite.pipeline.terms.Term`
objects (:meth:`ViscosityModel.terms`) that add the viscous acceleration
(m/s²) to ``P.a`` in the ``"force"`` phase, reading the virtual particles'
velocities as the boundary conditions set them. A model that needs the
velocity gradient first computes it in the ``"gradient"`` phase into the
field ``grad_v`` (``[a, k, l] = ∂v_l/∂x_k``), which the boundary conditions
may then replace for their virtual particles
(``BoundaryCondition.set_velocity_gradient``). ``max_kinematic(rho)`` gives
the largest kinematic viscosity (m²/s) for the viscous time-step limit
``dt <= 0.125 h²/ν``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import ClassVar

import attrs
import numpy as np

from ..context import Evaluation
from ..pipeline.terms import Setup, Term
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

    #: Registry group (see :mod:`pysph_lite.registry`).
    group: ClassVar[str] = "viscosity"

    @classmethod
    def execution(cls) -> str:
        """Where its work runs: its terms are compiled into the pipeline's loops."""
        return "compiled"

    @abstractmethod
    def terms(self, setup: Setup) -> Sequence[Term]:
        """The model's terms (force phase, and gradient phase if it needs ``grad_v``)."""

    def max_kinematic(self, rho: np.ndarray) -> float:
        """Largest μ/ρ over the given densities, m²/s."""
        return float(self.mu / rho.min())

    def acceleration(self, ctx: Evaluation) -> np.ndarray:
        """The viscous acceleration of every particle of ``ctx``, shape (N, d), m/s².

        Runs the model alone (no pressure term) on a copy of the particles,
        with the boundary hooks of ``ctx``; for checks and experiments.
        """
        from ..density.base import ctx_setup
        from ..pipeline.probe import run_terms

        return run_terms(ctx, self.terms(ctx_setup(ctx)))["a"]
