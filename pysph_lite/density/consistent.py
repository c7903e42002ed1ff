"""Continuity density with a velocity divergence exact for quadratic fields.

The usual continuity form ``dρ_a/dt = Σ_b m_b v_ab·∇_a W_ab`` is the time
derivative of summation density: in a shear flow, where rows of particles
slide past each other, it carries the kernel's lattice-sum error (10⁻⁵-10⁻⁴)
into ρ although the flow is divergence free. Here ``∇·v`` comes instead from
the local quadratic least-squares fit of :mod:`pysph_lite.least_squares`:
exact for every quadratic velocity field on any particle arrangement, so ρ
stays at its initial value in steady shear, Couette and Poiseuille flow.
"""

from __future__ import annotations

from collections.abc import Sequence

import attrs

from ..least_squares import velocity_fit
from ..pipeline.terms import Setup, Term
from .builtin import RateDensity


def consistent_continuity_end(i, P, prm, acc):
    div = 0.0
    for k in range(P.fit_grad.shape[1]):
        div += P.fit_grad[i, k, k]
    P.drho[i] += -P.rho[i] * div


@attrs.frozen
class ConsistentContinuityDensity(RateDensity):
    """``dρ_a/dt = -ρ_a (∇·v)_a`` with ∇·v exact for quadratic velocity fields, and the
    corrections of :class:`~pysph_lite.density.builtin.RateDensity`.

    See the module docstring. Mass is not conserved to round-off as with
    summation density, but ρ stays at ρ0 in steady shear flows, so the
    viscous term's ``μ/ρ`` carries no lattice error. The density diffusion is zero for a
    uniform density, so those flows keep ρ0 with it; the relaxation towards summation
    density does not keep them exactly (ρ* carries the lattice-sum error of sliding rows).
    """

    def rate_terms(self, setup: Setup) -> Sequence[Term]:
        return (Term("consistent continuity", "density", end=consistent_continuity_end,
                     requires=(velocity_fit(setup),)),)


__all__ = ["ConsistentContinuityDensity"]
