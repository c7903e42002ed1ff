"""Fickian particle shifting (Lind et al. 2012; Sun et al. 2017, the δ⁺-SPH shift)."""

from __future__ import annotations

import attrs
import numpy as np

from ..context import Evaluation
from ..validators import non_negative, optional_positive, positive
from .base import ParticleShifting


@attrs.frozen
class FickianShifting(ParticleShifting):
    """Shift down the gradient of particle concentration, with an anti-pairing term.

    Particles diffuse like a solute down the gradient of the concentration
    ``C_a = Σ_b V_b W_ab`` (Fick's law, Lind et al. 2012, J. Comput. Phys.
    231:1499). With the diffusion coefficient proportional to ``h U`` the
    shift per unit time is

        δu_a = -A h U Σ_b [1 + R (W_ab / W(Δx_a))ⁿ] V_b ∇_a W_ab        (m/s)

    where ``V_b = m_b/ρ_b``, ``Δx_a = V_a^(1/d)`` is the local particle
    spacing, and the bracket's second term (Monaghan's artificial-pressure
    weight) pushes apart pairs closer than Δx harder than the gradient alone
    would. Sun et al. (2017, Comput. Methods Appl. Mech. Engrg. 315:25) write
    the same shift per step as ``CFL·Ma·(2h)²`` times the sum; with
    ``dt = CFL h/c`` and ``Ma = U/c`` that is ``4 h U dt``, hence ``A = 4``.
    On a perfect lattice the sum vanishes by symmetry and nothing moves.

    Parameters
    ----------
    coefficient:
        ``A`` above (dimensionless).
    R, n:
        Weight and exponent of the anti-pairing term (Lind et al.: 0.2, 4;
        ``R = 0`` gives the plain Fickian shift).
    speed:
        Velocity scale ``U`` (m/s); None takes the largest fluid speed at
        each evaluation, so the shift fades with the flow.
    limit:
        Cap on ``|δu_a|`` in units of ``U``, so that a badly disordered
        region is not torn apart in one step.
    correct:
        See :class:`~pysph_lite.shifting.base.ParticleShifting`.
    """

    coefficient: float = attrs.field(default=4.0, validator=positive)
    R: float = attrs.field(default=0.2, validator=non_negative)
    n: float = attrs.field(default=4.0, validator=positive)
    speed: float | None = attrs.field(default=None, validator=optional_positive)
    limit: float = attrs.field(default=0.5, validator=positive)

    def velocity(self, ctx: Evaluation) -> np.ndarray:
        pairs, p = ctx.pairs, ctx.particles
        fl = p.fluid
        du = np.zeros_like(p.x)
        if self.speed is not None:
            U = self.speed
        else:
            U = float(np.sqrt(np.max(np.einsum("ij,ij->i", p.v[fl], p.v[fl]))))
        if U == 0.0:
            return du
        weight = np.ones(pairs.count)
        if self.R > 0:
            spacing = p.volume ** (1.0 / p.dim)
            w_dx = ctx.kernel.W(spacing, ctx.h)
            # W(Δx) of the pair: the mean of both particles' (equal on a uniform set).
            ratio = pairs.W / (0.5 * (w_dx[pairs.i] + w_dx[pairs.j]))
            weight += self.R * _power(ratio, self.n)
        # Σ_b V_b w_ab ∇_a W_ab with w symmetric and ∇W antisymmetric.
        grad_c = pairs.volume_sum(weight * pairs.gradW, p.rho, symmetric=False)
        du[fl] = -self.coefficient * ctx.h * U * grad_c[fl]
        cap = self.limit * U
        mag = np.sqrt(np.einsum("ij,ij->i", du, du))
        over = mag > cap
        if np.any(over):
            du[over] *= (cap / mag[over])[:, None]
        return du


def _power(x: np.ndarray, n: float) -> np.ndarray:
    """``x**n``, by repeated squaring when ``n`` is a small integer (much faster than pow)."""
    if float(n).is_integer() and 1 <= n <= 16:
        k = int(n)
        out, base = None, x
        while k:
            if k & 1:
                out = base if out is None else out * base
            k >>= 1
            if k:
                base = base * base
        assert out is not None
        return out
    return x**n


__all__ = ["FickianShifting"]
