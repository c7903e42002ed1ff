"""The :class:`ParticleShifting` abstraction: keeping particles evenly spread.

Lagrangian particles follow the flow, so in a flow with stagnation points
they bunch along the outgoing streamlines and spread along the incoming
ones; the SPH sums then lose accuracy and, under negative pressure, pairs
collapse (the tensile instability). A shifting technique moves each particle
slightly off its streamline, towards emptier space, and corrects the fields
it carries for the move.

Contract
--------
A shifting component gives every fluid particle a *shift velocity* δu
(m/s) from the geometry of one force evaluation (:meth:`velocity`,
abstract). The :class:`~pysph_lite.simulation.Simulation` calls it once per
force evaluation, after the accelerations are formed, and

* adds δu to the drift velocity, so positions move with ``v + δu`` (plus
  any XSPH correction);
* with ``correct = True``, adds the arbitrary-Lagrangian-Eulerian
  correction (:meth:`correction`): a particle that no longer moves with the
  fluid sees the velocity field change by ``(δu·∇)v`` per unit time, and
  the density (if it is integrated) by ``(δu·∇)ρ``. This is the
  time-continuous form of the Taylor-series correction
  ``v ← v + (δr·∇)v`` applied after a discrete shift ``δr = δu dt``.

δu must be zero for virtual (non-fluid) particles.

Conservation: the shift alone moves positions only, so total momentum is
conserved to round-off. The correction keeps the *velocity field*
consistent instead: shifting is a mass flux that the fluid does not have,
and with particle masses fixed the field and the particles' momentum cannot
both be kept. ``Σ m_a (δu_a·∇)v_a`` is not zero in general, so with
``correct = True`` total momentum drifts at the level of the discretisation
error (see ``docs/taylor_green.md``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import attrs
import numpy as np

from ..context import Evaluation
from ..errors import ConfigurationError


def directional_derivative(ctx: Evaluation, du: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``(δu_a·∇) f_a ≈ Σ_b (m_b/ρ_b) (f_b - f_a) (δu_a·∇_a W_ab)`` for every particle.

    ``f`` has shape (N,) or (N, k); the result has the same shape. Zero for a
    constant ``f`` (the difference form). Three sparse products per component
    of ``f``, fewer than forming the full gradient first.
    """
    pairs, p = ctx.pairs, ctx.particles
    i, j = pairs.i, pairs.j
    vol = p.m / p.rho
    g = pairs.gradW
    du_t = np.ascontiguousarray(du.T)
    # δu·∇W for the i side (∇_i W_ij = g) and the j side (∇_j W_ji = -g).
    s_i = du_t[0][i] * g[0]
    s_j = du_t[0][j] * g[0]
    for k in range(1, p.dim):
        s_i += du_t[k][i] * g[k]
        s_j += du_t[k][j] * g[k]
    w_i = vol[j] * s_i
    w_j = vol[i] * s_j
    diff = pairs.difference(f)  # f_i - f_j, (P,) or (k, P)
    # i receives V_j (f_j - f_i)(δu_i·g) = -diff w_i;
    # j receives V_i (f_i - f_j)(δu_j·(-g)) = -diff w_j.
    return -pairs.sum(diff * w_i, diff * w_j)


def _boolean(inst: Any, attr: Any, value: Any) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigurationError(
            f"{type(inst).__name__}.{attr.name} must be True or False, got {value!r}")


@attrs.frozen
class ParticleShifting(ABC):
    """A particle-shifting technique: a shift velocity and the field correction for it.

    Parameters
    ----------
    correct:
        Add the correction ``(δu·∇)v`` to the acceleration and ``(δu·∇)ρ`` to
        an integrated density rate (see the module docstring). False moves
        the particles without touching the fields (momentum then exactly
        conserved, at the price of a velocity field displaced with them).
    """

    correct: bool = attrs.field(default=True, validator=_boolean)

    @abstractmethod
    def velocity(self, ctx: Evaluation) -> np.ndarray:
        """Shift velocity δu of every particle, shape (N, d), m/s; zero for non-fluid ones."""

    def correction(self, ctx: Evaluation, du: np.ndarray, integrated_density: bool
                   ) -> tuple[np.ndarray, np.ndarray | None]:
        """``((δu·∇)v, (δu·∇)ρ or None)`` for shift velocity ``du``: m/s² (N, d), kg/m³/s (N,).

        The density term is computed only if ``integrated_density``.
        """
        p = ctx.particles
        if not integrated_density:
            return directional_derivative(ctx, du, p.v), None
        both = directional_derivative(ctx, du, np.column_stack([p.v, p.rho]))
        return both[:, :-1], both[:, -1]
