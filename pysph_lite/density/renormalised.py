"""Continuity density with a renormalised (first-order consistent) velocity divergence."""

from __future__ import annotations

import attrs
import numpy as np

from ..context import Evaluation
from ..validators import positive
from ..viscosity.builtin import velocity_gradient
from .base import DensityScheme


def renormalisation_matrix(ctx: Evaluation) -> np.ndarray:
    """``B_a[k, m] = Σ_b V_b (x_b - x_a)_m ∂_k W_ab``, shape (N, d, d), dimensionless.

    ``B = I`` where the kernel's first-moment lattice sum is exact (a full,
    regular neighbourhood); it departs from ``I`` on stretched or disordered
    particle sets and near the edge of a cloud.
    """
    pairs, p = ctx.pairs, ctx.particles
    d = p.dim
    # (x_b - x_a) ⊗ ∇_a W_ab = -dx ⊗ ∇W: symmetric under a <-> b.
    outer = -(pairs.gradW[:, None, :] * pairs.dx[None, :, :]).reshape(d * d, -1)
    return pairs.volume_sum(outer, p.rho, symmetric=True).reshape(-1, d, d)


@attrs.frozen
class RenormalisedContinuity(DensityScheme):
    """``dρ_a/dt = -ρ_a ∇·v_a`` with the divergence from a renormalised gradient.

    The plain SPH velocity gradient ``G_a = Σ_b V_b ∇_a W_ab ⊗ (v_b - v_a)``
    (eq. 13's sums) equals ``B_a ∇v`` for a linear field, with ``B`` from
    :func:`renormalisation_matrix`; solving ``B_a (∇v)_a = G_a`` makes the
    gradient exact for linear fields on any particle set (Randles & Libersky
    1996; Bonet & Lok 1999). Plain continuity density instead takes
    ``tr G`` as the divergence: in a straining flow the stretched particle
    set makes ``B ≠ I`` in step with the strain, so a divergence-free flow
    gains a spurious, same-signed ``tr((B - I)∇v)`` and the mean density
    drifts (which acts as a background pressure on the whole box).

    Where ``det B`` falls below ``min_det`` (particles nearly collinear, or
    too few neighbours) the matrix is ill-conditioned and the plain
    divergence ``tr G`` is used for that particle.

    Parameters
    ----------
    min_det:
        Smallest ``det B`` (dimensionless; 1 on a regular lattice) for which
        the correction is applied.
    """

    integrated = True
    min_det: float = attrs.field(default=0.1, validator=positive)

    def evaluate(self, ctx: Evaluation) -> np.ndarray:
        p = ctx.particles
        d = p.dim
        B = renormalisation_matrix(ctx)
        G = velocity_gradient(ctx)  # G[a, k, l] ≈ Σ_m B[a, k, m] ∂v_l/∂x_m
        if d == 2:
            # tr(B⁻¹G) in closed form: batched LAPACK on 2 × 2 matrices costs more than the sums.
            det = B[:, 0, 0] * B[:, 1, 1] - B[:, 0, 1] * B[:, 1, 0]
            ok = det >= self.min_det
            num = (B[:, 1, 1] * G[:, 0, 0] - B[:, 0, 1] * G[:, 1, 0]
                   - B[:, 1, 0] * G[:, 0, 1] + B[:, 0, 0] * G[:, 1, 1])
            div = np.where(ok, num / np.where(ok, det, 1.0), G[:, 0, 0] + G[:, 1, 1])
        else:
            ok = np.linalg.det(B) >= self.min_det
            B[~ok] = np.eye(d)
            div = np.trace(np.linalg.solve(B, G), axis1=1, axis2=2)
        return -p.rho * div


__all__ = ["RenormalisedContinuity", "renormalisation_matrix"]
