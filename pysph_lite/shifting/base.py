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
  With ``density_rate = "volume"`` the density gets ``-ρ ∇·δu`` instead
  (below).

Two densities for a shifted particle. A particle moving with ``v + δu``
sweeps a volume whose rate is ``V ∇·(v + δu)``. The density *field* seen
along that path changes by ``-ρ ∇·v + (δu·∇)ρ`` (``"field"``); the density
``m/V`` of the particle, whose mass is fixed, by ``-ρ ∇·v - ρ ∇·δu``
(``"volume"``, what summation density would give). They differ by the mass
flux ``∇·(ρ δu)`` of the shift, which particles of fixed mass cannot carry.
With ``"field"`` the particles' volumes ``Σ m/ρ`` no longer add up to the
space they fill wherever the shift spreads or gathers them, and nothing
pulls them back: in a channel with open ends, a shift that steadily holds
the particles next to the walls against a wall-normal velocity of the
fluid lost 2.7 % of its particles in 2 s (docs/open_boundaries.md, 2D-2).
With ``"volume"`` a spreading shift lowers the density, the pressure with
it, and the flow closes the gap: that channel then kept its volume to 0.6 %
over 4 s (against 6.3 %). Next to the benchmark's cylinder, though, the
shift and the velocity of a particle near the wall grew in opposite
directions until the run diverged (t = 0.55 s): with consistent continuity
the density then sees a particle's displacement by the shift and not its
displacement by the velocity, and the pressure gathers what the shift
spreads (same page, "a model").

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
from ..validators import one_of

#: The values of :attr:`ParticleShifting.density_rate` (module docstring).
DENSITY_RATES: tuple[str, ...] = ("field", "volume")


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


def volume_pair(i, j, dx, r, W, F, P, prm, acc):
    """``dρ_a/dt -= ρ_a (∇·δu)_a``, ``(∇·δu)_a ≈ Σ_b V_b (δu_b - δu_a)·∇_a W_ab``: the
    density of a particle of fixed mass whose volume follows its shifted motion (the
    difference form of summation density's rate, exact for a uniform δu)."""
    # Only fluid particles shift: the rows of the others hold no shift of theirs (a row may
    # keep the value of the particle that held it before a renumbering).
    fi = 1.0 if P.fluid[i] else 0.0
    fj = 1.0 if P.fluid[j] else 0.0
    s = 0.0
    for k in range(len(dx)):
        s += (fi * P.shift[i, k] - fj * P.shift[j, k]) * dx[k]
    s *= F
    P.drho[i] += P.rho[i] * P.V[j] * s
    P.drho[j] += P.rho[j] * P.V[i] * s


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
    density_rate:
        With ``correct`` and an integrated density: ``"field"`` adds ``(δu·∇)ρ`` (the
        density field at the particle's shifted place); ``"volume"`` adds ``-ρ ∇·δu``
        instead (the density of a particle whose mass is fixed and whose volume follows its
        shifted motion, so that the particles' volumes keep filling the domain; see the
        module docstring). Without an integrated density neither applies.
    """

    correct: bool = attrs.field(default=True, validator=_boolean)
    density_rate: str = attrs.field(default="field", kw_only=True,
                                    validator=one_of(DENSITY_RATES))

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
            volume = self.volume_rate(setup)
            field = setup.integrated_density and not volume
            out.append(Term("shifting correction", "force", pair=correction_pair,
                            params=(1.0 if field else 0.0,), fields={"shift": ("n", "d")}))
            if volume:
                out.append(Term("shifting: the particles' volumes", "force", pair=volume_pair,
                                fields={"shift": ("n", "d")}))
        out.append(Term("shift drift", "drift", end=drift_end, fields={"shift": ("n", "d")}))
        return out

    def volume_rate(self, setup: Setup) -> bool:
        """Whether the density takes ``-ρ ∇·δu`` (``density_rate = "volume"``, with
        ``correct`` and an integrated density)."""
        return self.correct and self.density_rate == "volume" and setup.integrated_density

    def velocity(self, ctx: Evaluation, integrated: bool = False) -> np.ndarray:
        """Shift velocity δu of every particle of ``ctx``, shape (N, d), m/s (run alone;
        ``integrated``: as in a run whose density is integrated, which a shift may depend
        on through ``density_rate``)."""
        from ..density.base import ctx_setup
        from ..pipeline.probe import run_terms

        return run_terms(ctx, [self.velocity_term(ctx_setup(ctx, integrated))],
                         integrated=integrated)["shift"]
