"""Built-in kernel corrections: Shepard, first-order gradient (Bonet & Lok), linear (RKPM)."""

from __future__ import annotations

import attrs
import numpy as np

from ..pairs import Pairs
from .base import (
    CorrectionFactors,
    KernelCorrection,
    invert_moment_matrices,
    moment_matrix,
    shepard_sum,
)


@attrs.frozen
class ShepardCorrection(KernelCorrection):
    """Shepard normalisation: ``W̃_ab = W_ab / Σ_c V_c W_ac``.

    Zeroth-order consistent values (``Σ_b V_b W̃_ab = 1`` exactly, near walls
    and for any disorder); gradients keep the difference form, which is
    zeroth-order consistent already.
    """

    value_order = 0
    gradient_order = 0

    def factors(self, pairs: Pairs, rho: np.ndarray, m: np.ndarray) -> CorrectionFactors:
        return CorrectionFactors(alpha=1.0 / shepard_sum(pairs, rho, m))


@attrs.frozen
class GradientCorrection(KernelCorrection):
    """First-order gradient correction of Bonet & Lok (1999), CMAME 180:97.

    ``∇̃_a W_ab = L_a ∇_a W_ab`` with ``L_a = B_a⁻¹`` and
    ``B_a = Σ_b V_b ∇_a W_ab ⊗ (x_b - x_a)``, so that the corrected
    gradient of any linear field is exact (``Σ_b V_b (x_b - x_a) ⊗ ∇̃W = I``).
    Values are Shepard-normalised. Particles whose moment matrix is
    degenerate (fewer neighbours than dimensions in reach) stay uncorrected.
    """

    value_order = 0
    gradient_order = 1

    def factors(self, pairs: Pairs, rho: np.ndarray, m: np.ndarray) -> CorrectionFactors:
        L, ok = invert_moment_matrices(moment_matrix(pairs, rho))
        return CorrectionFactors(alpha=1.0 / shepard_sum(pairs, rho, m), L=L, ok=ok)


@attrs.frozen
class LinearCorrection(KernelCorrection):
    """Linear reproducing-kernel correction (Liu, Jun & Zhang 1995) with first-order gradients.

    ``W̃_ab = α_a (1 + β_a · (x_b - x_a)) W_ab`` with ``β_a = -m2_a⁻¹ m1_a`` and
    ``α_a = 1 / (m0_a + β_a · m1_a)``, where ``m0 = Σ V W``,
    ``m1 = Σ V (x_b - x_a) W`` and ``m2 = Σ V (x_b - x_a) ⊗ (x_b - x_a) W``:
    the corrected interpolation reproduces linear fields exactly. Gradients
    as in :class:`GradientCorrection`.
    """

    value_order = 1
    gradient_order = 1

    def factors(self, pairs: Pairs, rho: np.ndarray, m: np.ndarray) -> CorrectionFactors:
        d = pairs.dx.shape[0]
        m0 = shepard_sum(pairs, rho, m)
        # (x_b - x_a) W is -dx W on the i side: antisymmetric.
        m1 = pairs.volume_sum(-pairs.dx * pairs.W, rho, symmetric=False)
        m2 = pairs.volume_sum((pairs.dx[:, None, :] * pairs.dx[None, :, :] * pairs.W)
                              .reshape(d * d, -1), rho, symmetric=True).reshape(-1, d, d)
        inv2, ok2 = invert_moment_matrices(m2)
        beta = np.where(ok2[:, None], -np.einsum("akl,al->ak", inv2, m1), 0.0)
        alpha = 1.0 / (m0 + np.einsum("ak,ak->a", beta, m1))
        L, ok = invert_moment_matrices(moment_matrix(pairs, rho))
        return CorrectionFactors(alpha=alpha, beta=beta, L=L, ok=ok & ok2)


__all__ = ["GradientCorrection", "LinearCorrection", "ShepardCorrection"]
