"""Summation density (eq. 11), continuity density, and the density diffusion of δ-SPH."""

from __future__ import annotations

from collections.abc import Sequence

import attrs

from ..errors import ConfigurationError
from ..pipeline.terms import Setup, Term
from ..validators import non_negative
from .base import DensityScheme


def summation_pair(i, j, dx, r, W, F, P, prm, acc):
    acc[i, 0] += P.m[j] * W
    acc[j, 0] += P.m[i] * W


def summation_end(i, P, prm, acc):
    P.rho[i] = acc[i, 0] + P.m[i] * prm[0]


def continuity_pair(i, j, dx, r, W, F, P, prm, acc):
    # v_ab·∇_a W_ab is symmetric under a <-> b (both factors flip sign).
    s = 0.0
    for k in range(len(dx)):
        s += (P.v[i, k] - P.v[j, k]) * dx[k]
    s *= F
    P.drho[i] += P.m[j] * s
    P.drho[j] += P.m[i] * s


def diffusion_pair(i, j, dx, r, W, F, P, prm, acc):
    # δ h c Σ_b ψ_ab·∇_a W_ab V_b with ψ_ab = 2 (ρ_b - ρ_a) (x_b - x_a)/r², and
    # ∇_a W_ab = F (x_a - x_b): ψ_ab·∇_a W_ab = -2 (ρ_b - ρ_a) F (F < 0: down the gradient).
    # Between fluid particles only: a flux of density to or from a virtual particle (a wall's
    # or an open boundary's, whose density is set, not integrated) changes the fluid's
    # density without moving mass, so the particles' volumes would stop adding up to the
    # domain's (an inlet's buffer at a lower density drained the fluid next to it, which
    # packed closer at the same pressure).
    # (a condition, not an early return: the pipeline then writes the body into its loop)
    if P.fluid[i] and P.fluid[j]:
        s = -2.0 * prm[0] * F * (P.rho[j] - P.rho[i])
        P.drho[i] += s * P.V[j]
        P.drho[j] -= s * P.V[i]


def diffusion_term(setup: Setup, delta: float) -> Term:
    """The density diffusion of δ-SPH (Molteni & Colagrossi 2009, Comput. Phys. Commun.
    180:861) added to an integrated density rate::

        dρ_a/dt += δ h c Σ_b 2 (ρ_b - ρ_a) (x_b - x_a)·∇_a W_ab / r_ab² V_b

    (``r_ab = |x_a - x_b|``, ``c`` the equation of state's sound speed,
    ``V_b = m_b/ρ_b``). A Laplacian of the
    density scaled to act on the particle scale: it damps the particle-to-particle
    pressure noise of a weakly compressible fluid (which its acoustic waves carry
    undamped) and vanishes for a uniform density. It does not keep a hydrostatic
    density gradient: under gravity it drives a flux that Antuono et al.'s (2010)
    correction would remove, so it is meant for flows without a body force of that size.
    Only pairs of fluid particles diffuse, so that ``Σ V_a dρ_a/dt`` over the fluid is zero
    (the fluid's volume is kept)."""
    c = getattr(setup.eos, "c", None)
    if c is None:
        raise ConfigurationError(
            "density diffusion needs an equation of state with a sound speed c (m/s)")
    return Term("density diffusion", "density", pair=diffusion_pair,
                params=(float(delta) * setup.h * float(c),))


@attrs.frozen
class SummationDensity(DensityScheme):
    """``ρ_a = Σ_b m_b W_ab``, the self term included (eq. 11)."""

    integrated = False

    def terms(self, setup: Setup) -> Sequence[Term]:
        return (Term("summation density", "density", pair=summation_pair, end=summation_end,
                     params=(setup.W0,), width=1),)


@attrs.frozen
class ContinuityDensity(DensityScheme):
    """``dρ_a/dt = Σ_b m_b (v_a - v_b) · ∇_a W_ab``.

    Parameters
    ----------
    diffusion:
        ``δ`` of the density diffusion of :func:`diffusion_term` (dimensionless; 0: none,
        0.1 the usual value).
    """

    integrated = True
    diffusion: float = attrs.field(default=0.0, validator=non_negative)

    def terms(self, setup: Setup) -> Sequence[Term]:
        out = [Term("continuity density", "density", pair=continuity_pair)]
        if self.diffusion > 0:
            out.append(diffusion_term(setup, self.diffusion))
        return tuple(out)


__all__ = ["ContinuityDensity", "SummationDensity", "diffusion_term"]
