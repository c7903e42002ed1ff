"""Fickian particle shifting (Lind et al. 2012; Sun et al. 2017, the δ⁺-SPH shift)."""

from __future__ import annotations

import math

import attrs
import numpy as np

from ..context import Evaluation
from ..errors import ConfigurationError
from ..pipeline.terms import Setup, Term, helper
from ..validators import non_negative, optional_positive, positive
from .base import ParticleShifting


@helper
def _power(x, n):
    """``x**n``, by repeated squaring when ``n`` is a small integer (much faster than pow)."""
    if n == math.floor(n) and 1.0 <= n <= 16.0:
        k = int(n)
        out = 1.0
        base = x
        while k:
            if k & 1:
                out *= base
            k >>= 1
            if k:
                base *= base
        return out
    return x**n


def fickian_pair(i, j, dx, r, W, F, P, prm, acc):
    # prm = (A h U, R, n, cap, 1/ρ0 or 0): the volumes m/ρ0 if prm[4] > 0, else m/ρ
    weight = 1.0
    if prm[1] > 0.0:
        ratio = W / (0.5 * (P.shift_wdx[i] + P.shift_wdx[j]))
        weight += prm[1] * _power(ratio, prm[2])
    c = weight * F
    if prm[4] > 0.0:
        vi = P.m[i] * prm[4] * c
        vj = P.m[j] * prm[4] * c
    else:
        vi = P.V[i] * c
        vj = P.V[j] * c
    for k in range(len(dx)):
        acc[i, k] += vj * dx[k]
        acc[j, k] -= vi * dx[k]


def fickian_end(i, P, prm, acc):
    d = P.shift.shape[1]
    mag2 = 0.0
    for k in range(d):
        du = -prm[0] * acc[i, k]
        P.shift[i, k] = du
        mag2 += du * du
    cap = prm[3]
    if mag2 > cap * cap:
        s = cap / math.sqrt(mag2)
        for k in range(d):
            P.shift[i, k] *= s


@attrs.frozen
class FickianShifting(ParticleShifting):
    """Shift down the gradient of particle concentration, with an anti-pairing term.

    Particles diffuse like a solute down the gradient of the concentration
    ``C_a = Σ_b V_b W_ab`` (Fick's law, Lind et al. 2012, J. Comput. Phys.
    231:1499). With the diffusion coefficient proportional to ``h U`` the
    shift per unit time is

        δu_a = -A h U Σ_b [1 + R (W_ab / W(Δx_a))ⁿ] V_b ∇_a W_ab        (m/s)

    where ``V_b = m_b/ρ_b`` (``m_b/ρ0`` with ``density_rate = "volume"``: then ``m/ρ``
    follows the particles' volumes, and ``Σ_b (m_b/ρ_b) W_ab`` would stay near 1 however
    they are arranged, so the concentration counts particles of their reference volume
    instead), ``Δx_a = V_a^(1/d)`` is the local particle
    spacing, and the bracket's second term (Monaghan's artificial-pressure
    weight) pushes apart pairs closer than Δx harder than the gradient alone
    would; ``W(Δx)`` of a pair is the mean of both particles'. Sun et al.
    (2017, Comput. Methods Appl. Mech. Engrg. 315:25) write the same shift per
    step as ``CFL·Ma·(2h)²`` times the sum; with ``dt = CFL h/c`` and
    ``Ma = U/c`` that is ``4 h U dt``, hence ``A = 4``. On a perfect lattice
    the sum vanishes by symmetry and nothing moves.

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

    def velocity_term(self, setup: Setup) -> Term:
        h = setup.h
        kernel = setup.kernel

        inv_rho0 = 0.0
        if self.volume_rate(setup):
            rho0 = getattr(setup.eos, "rho0", None)
            if rho0 is None:
                raise ConfigurationError(
                    "FickianShifting with density_rate='volume' counts particles of volume "
                    "m/ρ0: it needs an equation of state with a reference density rho0")
            inv_rho0 = 1.0 / float(rho0)

        def prepare(ctx: Evaluation, fields: dict[str, np.ndarray]) -> None:
            if self.R > 0:
                p = ctx.particles
                V = p.m * inv_rho0 if inv_rho0 else p.volume
                fields["shift_wdx"][...] = kernel.W(V ** (1.0 / p.dim), h)

        def params(ctx: Evaluation) -> tuple[float, ...]:
            U = self._speed(ctx)
            return (self.coefficient * h * U, self.R, self.n, self.limit * U, inv_rho0)

        return Term("Fickian shift velocity", "gradient", pair=fickian_pair, end=fickian_end,
                    params=params, width=setup.dim, prepare=prepare,
                    fields={"shift": ("n", "d"), "shift_wdx": ("n",)})

    def _speed(self, ctx: Evaluation) -> float:
        if self.speed is not None:
            return float(self.speed)
        p = ctx.particles
        v = p.v[p.fluid]
        # Every particle's speed: in a distributed run the largest over all processes.
        return ctx.maximum(float(np.sqrt(np.max(np.einsum("ij,ij->i", v, v)))) if v.size
                           else 0.0)


__all__ = ["FickianShifting"]
