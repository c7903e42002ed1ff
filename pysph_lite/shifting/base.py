"""The :class:`ParticleShifting` abstraction: keeping particles evenly spread.

Lagrangian particles follow the flow, so in a flow with stagnation points
they bunch along the outgoing streamlines and spread along the incoming
ones; the SPH sums then lose accuracy and, under negative pressure, pairs
collapse (the tensile instability). A shifting technique moves each particle
slightly off its streamline, towards emptier space, and corrects the fields
it carries for the move.

Contract
--------
A shifting component contributes a term (:meth:`ParticleShifting.terms`)
that writes every fluid particle's *shift velocity* δu (m/s) into the field
``shift`` (N, d) in the ``"gradient"`` phase of each force evaluation, from
that evaluation's geometry. The pipeline then

* adds δu to the drift velocity, so positions move with ``v + δu`` (plus
  any XSPH correction);
* with ``correct = True``, adds the arbitrary-Lagrangian-Eulerian
  correction in the ``"force"`` phase: a particle that no longer moves with
  the fluid sees the velocity field change by ``(δu·∇)v`` per unit time, and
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
from collections.abc import Sequence
from typing import Any, ClassVar

import attrs
import numpy as np

from ..context import Evaluation
from ..errors import ConfigurationError
from ..pipeline.terms import Setup, Term


def correction_pair(i, j, dx, r, W, F, P, prm, acc):
    """``(δu_a·∇) f_a ≈ Σ_b V_b (f_b - f_a) (δu_a·∇_a W_ab)`` for f = v (and ρ if prm[0])."""
    d = len(dx)
    si = 0.0
    sj = 0.0
    for k in range(d):
        si += P.shift[i, k] * dx[k]
        sj += P.shift[j, k] * dx[k]
    # i side: δu_i·∇_i W = F si; j side: δu_j·∇_j W = -F sj
    wi = P.V[j] * F * si
    wj = -P.V[i] * F * sj
    for k in range(d):
        df = P.v[j, k] - P.v[i, k]
        P.a[i, k] += df * wi
        P.a[j, k] -= df * wj
    if prm[0] > 0.0:
        dr = P.rho[j] - P.rho[i]
        P.drho[i] += dr * wi
        P.drho[j] -= dr * wj


def directional_derivative(ctx: Evaluation, du: np.ndarray, integrated: bool = False
                           ) -> tuple[np.ndarray, np.ndarray]:
    """``((δu·∇)v, (δu·∇)ρ)`` for the particles of ``ctx`` and shift velocity ``du`` (N, d):
    the correction term run alone, m/s² (N, d) and kg/m^d/s (N,) (zero unless
    ``integrated``)."""
    from ..pipeline.probe import run_terms

    term = Term("shifting correction", "force", pair=correction_pair,
                params=(1.0 if integrated else 0.0,), fields={"shift": ("n", "d")})
    out = run_terms(ctx, [term], integrated=integrated, fields={"shift": du})
    return out["a"], out["drho"]


def drift_end(i, P, prm, acc):
    for k in range(P.u.shape[1]):
        P.u[i, k] += P.shift[i, k]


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

    #: Registry group (see :mod:`pysph_lite.registry`).
    group: ClassVar[str] = "shifting"
    #: True for a technique under which no particle moves (the Eulerian frame): then the
    #: buffers of open boundaries stay where they are too, and nothing crosses their faces.
    fixed_points: ClassVar[bool] = False

    @classmethod
    def execution(cls) -> str:
        """Where its work runs: its terms are compiled into the pipeline's loops."""
        return "compiled"

    @abstractmethod
    def velocity_term(self, setup: Setup) -> Term:
        """The term writing δu into the field ``shift`` (gradient phase)."""

    def terms(self, setup: Setup) -> Sequence[Term]:
        """The shift velocity, the correction (if ``correct``) and the drift."""
        out = [self.velocity_term(setup)]
        if self.correct:
            out.append(Term("shifting correction", "force", pair=correction_pair,
                            params=(1.0 if setup.integrated_density else 0.0,),
                            fields={"shift": ("n", "d")}))
        out.append(Term("shift drift", "drift", end=drift_end, fields={"shift": ("n", "d")}))
        return out

    def velocity(self, ctx: Evaluation) -> np.ndarray:
        """Shift velocity δu of every particle of ``ctx``, shape (N, d), m/s (run alone)."""
        from ..density.base import ctx_setup
        from ..pipeline.probe import run_terms

        return run_terms(ctx, [self.velocity_term(ctx_setup(ctx))])["shift"]
