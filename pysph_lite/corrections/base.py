"""The :class:`KernelCorrection` abstraction: restoring consistency particle by particle.

Why
---
On a regular lattice far from walls, the particle sums of a symmetric kernel
satisfy the discrete versions of the moment conditions (14) to a small
lattice error. Near a wall (a truncated support) or for disordered particles
they do not: ``Σ_b V_b W_ab`` differs from 1 and the first-moment matrix
``B_a = Σ_b V_b ∇_a W_ab ⊗ (x_b - x_a)`` differs from the identity, so a
gradient of a linear field is wrong by O(1). Reproducing-kernel methods
(Liu, Jun & Zhang 1995; Bonet & Lok 1999) restore the conditions by
correcting the kernel separately for each particle.

Contract
--------
:meth:`KernelCorrection.factors` receives the pairs of one evaluation and the
particle densities and returns :class:`CorrectionFactors`: per-particle
arrays only. They are applied **after** the pair sums, never per pair, so the
pair storage (each pair once, ``∇_j W_ji = -∇_i W_ij``) and the
antisymmetric momentum sums that conserve momentum are untouched.

``value_order`` and ``gradient_order`` declare up to which polynomial degree
the corrected value ``Σ_b V_b f_b W̃_ab`` and the corrected gradient
``L_a Σ_b V_b ∇_a W_ab ⊗ (f_b - f_a)`` are exact, for any particle
arrangement with a non-degenerate neighbourhood;
:func:`pysph_lite.testing.check_correction` checks both on disordered
particle sets cut by a wall.

Index convention: gradients are stored derivative index first,
``G[a, k, l] = ∂f_l/∂x_k`` at particle ``a``, as in
:func:`pysph_lite.viscosity.builtin.velocity_gradient`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import attrs
import numpy as np

from ..pairs import Pairs

#: ``|det B|`` below this fraction of ``(tr B / d)^d`` marks a degenerate neighbourhood.
DEGENERATE = 1e-6


def _pair_values(pairs: Pairs, f: np.ndarray) -> np.ndarray:
    """``f_i - f_j`` per pair as (k, P) for f of shape (N,) or (N, k)."""
    diff = pairs.difference(np.ascontiguousarray(f))
    return diff[None, :] if diff.ndim == 1 else diff


def moment_matrix(pairs: Pairs, rho: np.ndarray) -> np.ndarray:
    """``B[a, k, l] = Σ_b V_b ∂_k W_ab (x_b - x_a)_l``, shape (N, d, d), dimensionless.

    The gradient of the linear field ``f = x`` by the difference form; the
    identity for an exact first-order gradient.
    """
    d = pairs.dx.shape[0]
    # ∂_k W (x_b - x_a)_l = -gradW_k dx_l on the i side; both factors flip on the j side.
    outer = -(pairs.gradW[:, None, :] * pairs.dx[None, :, :]).reshape(d * d, -1)
    return pairs.volume_sum(outer, rho, symmetric=True).reshape(-1, d, d)


def difference_gradient(pairs: Pairs, rho: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``Σ_b V_b ∇_a W_ab ⊗ (f_b - f_a)``: (N, d) for f (N,), (N, d, k) for f (N, k).

    Exact for constant fields on any particle set; for linear fields only
    where the moment matrix is the identity (see :class:`KernelCorrection`).
    """
    d = pairs.dx.shape[0]
    fij = _pair_values(pairs, f)
    k = fij.shape[0]
    outer = -(pairs.gradW[:, None, :] * fij[None, :, :]).reshape(d * k, -1)
    G = pairs.volume_sum(outer, rho, symmetric=True).reshape(-1, d, k)
    return G[:, :, 0] if np.asarray(f).ndim == 1 else G


def shepard_sum(pairs: Pairs, rho: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``Σ_b V_b W_ab`` with the self term, shape (N,)."""
    return m / rho * pairs.W0 + pairs.volume_sum(pairs.W, rho, symmetric=True)


def invert_moment_matrices(B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(L, ok)``: ``L = B⁻¹`` where B is well conditioned, the identity elsewhere."""
    n, d, _ = B.shape
    scale = np.trace(B, axis1=1, axis2=2) / d
    det = np.linalg.det(B)
    ok = np.abs(det) > DEGENERATE * np.abs(scale) ** d
    L = np.broadcast_to(np.eye(d), (n, d, d)).copy()
    if ok.any():
        L[ok] = np.linalg.inv(B[ok])
    return L, ok


@attrs.frozen
class CorrectionFactors:
    """Per-particle factors of one evaluation.

    Attributes
    ----------
    alpha:
        Value normalisation per particle, shape (N,): ``1/Σ_b V_b W_ab`` for
        Shepard, the reproducing-kernel normalisation for the linear correction.
    beta:
        Linear-correction vector per particle, shape (N, d), 1/m, or None:
        ``W̃_ab = alpha_a (1 + beta_a · (x_b - x_a)) W_ab``.
    L:
        Gradient correction per particle, shape (N, d, d), or None (identity):
        ``∇̃_a W_ab = L_a ∇_a W_ab``.
    ok:
        Shape (N,), False where the neighbourhood was too degenerate to invert
        (those particles are left uncorrected).
    """

    alpha: np.ndarray
    beta: np.ndarray | None = None
    L: np.ndarray | None = None
    ok: np.ndarray | None = None

    def interpolate(self, pairs: Pairs, rho: np.ndarray, m: np.ndarray, f: np.ndarray
                    ) -> np.ndarray:
        """Corrected ``Σ_b V_b f_b W̃_ab`` (self term included): (N,) or (N, k)."""
        f = np.asarray(f, dtype=float)
        scalar = f.ndim == 1
        F = f[:, None] if scalar else f
        V = m / rho
        k = F.shape[1]
        inv = 1.0 / rho
        # Σ_b V_b f_b W_ab as a pair sum: row i gets m_j/ρ_j f_j W, row j gets m_i/ρ_i f_i W.
        fi, fj = F[pairs.i], F[pairs.j]
        topo = pairs.topology
        plain = (V * pairs.W0)[:, None] * F + topo.sum(
            (fj * (inv[pairs.j] * topo.m[pairs.j])[:, None]).T * pairs.W,
            (fi * (inv[pairs.i] * topo.m[pairs.i])[:, None]).T * pairs.W)
        out = plain
        if self.beta is not None:
            d = pairs.dx.shape[0]
            # Σ_b V_b f_b (x_b - x_a) W_ab: row i gets V_j f_j (-dx) W, row j gets V_i f_i dx W.
            lin = np.empty((pairs.n, k))
            for c in range(k):
                a_side = -(pairs.dx * (fj[:, c] * V[pairs.j] * pairs.W))
                b_side = pairs.dx * (fi[:, c] * V[pairs.i] * pairs.W)
                moment = topo.sum(a_side, b_side).reshape(-1, d)
                lin[:, c] = np.einsum("ak,ak->a", self.beta, moment)
            out = out + lin
        out = self.alpha[:, None] * out
        return out[:, 0] if scalar else out

    def correct_gradient(self, G: np.ndarray) -> np.ndarray:
        """``L_a G_a`` for gradients stored derivative index first, (N, d) or (N, d, k)."""
        if self.L is None:
            return G
        if G.ndim == 2:
            return np.einsum("akm,am->ak", self.L, G)
        return np.einsum("akm,aml->akl", self.L, G)

    def gradient(self, pairs: Pairs, rho: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Corrected difference gradient ``L_a Σ_b V_b ∇_a W_ab ⊗ (f_b - f_a)``."""
        return self.correct_gradient(difference_gradient(pairs, rho, f))


@attrs.frozen
class KernelCorrection(ABC):
    """A per-particle kernel correction (see the module docstring for the contract)."""

    #: Highest polynomial degree the corrected interpolation reproduces exactly.
    value_order: ClassVar[int] = 0
    #: Highest polynomial degree the corrected difference gradient reproduces exactly.
    gradient_order: ClassVar[int] = 0

    @abstractmethod
    def factors(self, pairs: Pairs, rho: np.ndarray, m: np.ndarray) -> CorrectionFactors:
        """Per-particle correction factors for the pairs of one evaluation."""
