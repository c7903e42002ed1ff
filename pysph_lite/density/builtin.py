"""Summation density (eq. 11), continuity density, and the corrections of an integrated
density rate: the density diffusion of δ-SPH and the relaxation towards summation density."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence

import attrs

from ..errors import ConfigurationError
from ..pipeline.terms import Setup, Term
from ..validators import non_negative, positive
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


def relaxation_end(i, P, prm, acc):
    # (ρ*_a - ρ_a)/τ with ρ*_a = Σ_b m_b W_ab / S0, the self term included (summation_pair's
    # sums in acc[i, 0]).
    target = (acc[i, 0] + P.m[i] * prm[0]) * prm[1]
    P.drho[i] += (target - P.rho[i]) * prm[2]


def relaxation_term(setup: Setup, tau: float, rest_sum: float) -> Term:
    """The relaxation of an integrated density towards summation density::

        dρ_a/dt += (ρ*_a - ρ_a)/τ,    ρ*_a = Σ_b m_b W_ab / S0,

    with ``S0`` the kernel sum ``Σ_b V_b W_ab`` of the particles' starting lattice
    (:meth:`~pysph_lite.kernels.base.Kernel.lattice_sum`; it is 1 up to the kernel's
    lattice-sum error), so that ρ* is ρ0 on that lattice.

    A continuity density that takes ∇·v from a fit (:mod:`pysph_lite.density.consistent`)
    does not see where the particles are, so nothing ties their volumes ``m/ρ`` to the
    space they fill: where shifting holds particles against the velocity they carry, the
    volume ``Σ m/ρ`` drifts away from the domain's (docs/open_boundaries.md, 2D-2). This
    term ties them over the time ``τ``. A compression the flow makes raises ρ and ρ* alike
    and is left alone; only the difference between the particles' volumes and their
    spacing is relaxed. ``τ`` should be long against the acoustic time ``h/c`` at the
    particle scale, where ρ* reads every particle's displacement (the rows' pattern and
    the noise the fit does not see), and short against the drift. It moves no mass: the
    particles' masses and the mass account are untouched. Not for particles that do not
    move (the Eulerian frame), whose ρ* is fixed and whose pressure would decay."""
    return Term("relaxation to summation density", "density", pair=summation_pair,
                end=relaxation_end, width=1,
                params=(setup.W0, 1.0 / float(rest_sum), 1.0 / float(tau)))


@attrs.frozen
class SummationDensity(DensityScheme):
    """``ρ_a = Σ_b m_b W_ab``, the self term included (eq. 11)."""

    integrated = False

    def terms(self, setup: Setup) -> Sequence[Term]:
        return (Term("summation density", "density", pair=summation_pair, end=summation_end,
                     params=(setup.W0,), width=1),)


@attrs.frozen
class RateDensity(DensityScheme):
    """An integrated density rate (:meth:`rate_terms`) and the corrections it can take.

    Parameters
    ----------
    diffusion:
        ``δ`` of the density diffusion of :func:`diffusion_term` (dimensionless; 0: none,
        0.1 the usual value).
    relaxation:
        ``τ`` of the relaxation towards summation density of :func:`relaxation_term`, s
        (0: none).
    rest_sum:
        ``S0``, the kernel sum ``Σ_b V_b W_ab`` on the starting lattice
        (:meth:`~pysph_lite.kernels.base.Kernel.lattice_sum`); read only with a relaxation.
    """

    integrated = True
    diffusion: float = attrs.field(default=0.0, validator=non_negative)
    relaxation: float = attrs.field(default=0.0, validator=non_negative)
    rest_sum: float = attrs.field(default=1.0, validator=positive)

    @property
    def moving_particles_only(self) -> bool:
        """True if the scheme needs particles that move (a relaxation towards summation
        density would make the pressure of fixed points decay)."""
        return self.relaxation > 0

    @abstractmethod
    def rate_terms(self, setup: Setup) -> Sequence[Term]:
        """The terms of dρ/dt itself."""

    def terms(self, setup: Setup) -> Sequence[Term]:
        out = list(self.rate_terms(setup))
        if self.diffusion > 0:
            out.append(diffusion_term(setup, self.diffusion))
        if self.relaxation > 0:
            out.append(relaxation_term(setup, self.relaxation, self.rest_sum))
        return tuple(out)


@attrs.frozen
class ContinuityDensity(RateDensity):
    """``dρ_a/dt = Σ_b m_b (v_a - v_b) · ∇_a W_ab``, with the corrections of
    :class:`RateDensity`."""

    def rate_terms(self, setup: Setup) -> Sequence[Term]:
        return (Term("continuity density", "density", pair=continuity_pair),)


__all__ = ["ContinuityDensity", "RateDensity", "SummationDensity", "diffusion_term",
           "relaxation_term"]
