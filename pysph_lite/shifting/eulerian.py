"""Particles that stay where they are: SPH in the Eulerian frame.

The limit of particle shifting in which the shift cancels the flow velocity,
``δu = -v``: the particles keep their positions (a fixed point cloud, here
the lattice a :class:`~pysph_lite.geometry.Domain` lays), and the fields they
carry change by the local time derivative. With the arbitrary-Lagrangian-
Eulerian correction of :mod:`pysph_lite.shifting.base` the rates become

    ∂v/∂t = Dv/Dt - (v·∇)v,        ∂ρ/∂t = Dρ/Dt - (v·∇)ρ,

the Navier-Stokes equations on fixed points, as in Eulerian SPH (Nestor et
al. 2009, Int. J. Numer. Meth. Fluids 59:1227; Lind & Stansby 2016,
J. Comput. Phys. 326:290). The convective term takes ``∇v`` from the
quadratic least-squares fit of :mod:`pysph_lite.least_squares` (exact for
quadratic fields, like the consistent viscous and continuity terms that
share the fit); the small ``(v·∇)ρ`` (ρ varies by Ma² only) is the SPH sum
``Σ_b V_b (ρ_b - ρ_a) v_a·∇_a W_ab``. Particles never disorder, so no
tensile instability and no shifting are needed, which suits steady internal
flows such as the lid-driven cavity; the price is that a free surface or a
moving body cannot be followed.
"""

from __future__ import annotations

from collections.abc import Sequence

import attrs

from ..errors import ConfigurationError
from ..least_squares import velocity_fit
from ..pipeline.terms import Setup, Term
from .base import ParticleShifting


def frame_velocity_end(i, P, prm, acc):
    """δu = -v for fluid particles: they stay where they are."""
    for k in range(P.shift.shape[1]):
        P.shift[i, k] = -P.v[i, k]


def frame_density_pair(i, j, dx, r, W, F, P, prm, acc):
    """``(δu·∇)ρ ≈ Σ_b V_b (ρ_b - ρ_a) δu_a·∇_a W_ab`` on both particles of the pair."""
    d = len(dx)
    si = 0.0
    sj = 0.0
    for k in range(d):
        si += P.shift[i, k] * dx[k]
        sj += P.shift[j, k] * dx[k]
    dr = P.rho[j] - P.rho[i]
    P.drho[i] += dr * P.V[j] * F * si
    P.drho[j] += dr * P.V[i] * F * sj


def frame_velocity_correction_end(i, P, prm, acc):
    """``(δu·∇)v = Σ_k δu_k ∂_k v`` with ∇v of the quadratic fit (field ``fit_grad``)."""
    d = P.shift.shape[1]
    for c in range(d):
        s = 0.0
        for k in range(d):
            s += P.shift[i, k] * P.fit_grad[i, k, c]
        P.a[i, c] += s


def frame_drift_end(i, P, prm, acc):
    """Fluid particles do not move (whatever else the drift phase added)."""
    for k in range(P.u.shape[1]):
        P.u[i, k] = 0.0


@attrs.frozen
class EulerianFrame(ParticleShifting):
    """Fixed particles: shift velocity ``-v`` with the convective correction (module docstring).

    ``correct`` must stay True (without the correction the fields would be
    those of particles that move while the particles do not). Use it without
    XSPH: the drift phase ends with every fluid particle at rest.

    Open boundaries work in this frame as fixed buffers (:attr:`fixed_points`): an inlet's
    buffer carries its profile and an outlet's its continued values on points that do not
    move, so no particle is ever created, handed over or deleted. The mass then lives in
    the density of fixed points, and the particle ledger of ``summary.json`` (which counts
    what crosses a face) stays at zero.
    """

    fixed_points = True

    def velocity_term(self, setup: Setup) -> Term:
        return Term("Eulerian frame: δu = -v", "gradient", end=frame_velocity_end,
                    fields={"shift": ("n", "d")})

    def terms(self, setup: Setup) -> Sequence[Term]:
        out = [self.velocity_term(setup),
               Term("Eulerian frame: -(v·∇)v", "force", end=frame_velocity_correction_end,
                    requires=(velocity_fit(setup),), fields={"shift": ("n", "d")})]
        if setup.integrated_density:
            out.append(Term("Eulerian frame: -(v·∇)ρ", "force", pair=frame_density_pair,
                            fields={"shift": ("n", "d")}))
        out.append(Term("Eulerian frame: fixed positions", "drift", end=frame_drift_end,
                        fields={"shift": ("n", "d")}))
        return out

    def __attrs_post_init__(self) -> None:
        if not self.correct:
            raise ConfigurationError(
                "EulerianFrame.correct must be True: fixed particles need the convective "
                "correction -(v·∇)v")
        if self.density_rate != "field":
            raise ConfigurationError(
                f"EulerianFrame.density_rate must be 'field', got {self.density_rate!r}: "
                "fixed points sweep no volume, their density is the field's")


__all__ = ["EulerianFrame"]
