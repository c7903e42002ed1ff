"""Pair geometry for one force evaluation, and the particle sums built on it.

Pairs are stored once (unordered ``i``, ``j``). Vector quantities per pair
are *component-major*, shape ``(d, P)``, so that each component is a
contiguous array. Sums over pairs onto particles are sparse matrix-vector
products with incidence matrices built once per neighbour-list rebuild
(:class:`PairTopology`); they are several times faster than ``np.bincount``
or fancy-indexed scatters for the pair counts SPH produces.

Symmetry conventions: a pair quantity ``q`` is given for the ``i`` side; it
is *antisymmetric* if ``q_ji = -q_ij`` (e.g. ``∇W``, ``v_ij``) and
*symmetric* if ``q_ji = q_ij`` (e.g. ``W``, ``v_ij·∇W``).
"""

from __future__ import annotations

import attrs
import numpy as np
import scipy.sparse as sp


@attrs.define(eq=False)
class PairTopology:
    """Index structure of a pair list: built once per neighbour-list rebuild.

    Attributes
    ----------
    i, j:
        Particle indices of each pair, shape (P,).
    n:
        Number of particles.
    """

    i: np.ndarray
    j: np.ndarray
    n: int
    m: np.ndarray
    _inc_i: sp.csr_matrix = attrs.field(init=False, repr=False)
    _inc_j: sp.csr_matrix = attrs.field(init=False, repr=False)
    _mass_i: sp.csr_matrix = attrs.field(init=False, repr=False)
    _mass_j: sp.csr_matrix = attrs.field(init=False, repr=False)
    _mass_anti: sp.csr_matrix = attrs.field(init=False, repr=False)
    _mass_sym: sp.csr_matrix = attrs.field(init=False, repr=False)
    _diff: sp.csr_matrix = attrs.field(init=False, repr=False)

    def __attrs_post_init__(self) -> None:
        P, n = self.i.size, self.n
        cols = np.arange(P)
        ones = np.ones(P)

        def incidence(rows: np.ndarray, vals: np.ndarray) -> sp.csr_matrix:
            return sp.csr_matrix((vals, (rows, cols)), shape=(n, P))

        self._inc_i = incidence(self.i, ones)
        self._inc_j = incidence(self.j, ones)
        # Masses of the partner particle baked in: row i gets m_j, row j gets m_i.
        self._mass_i = incidence(self.i, self.m[self.j])
        self._mass_j = incidence(self.j, self.m[self.i])
        self._mass_anti = (self._mass_i - self._mass_j).tocsr()
        self._mass_sym = (self._mass_i + self._mass_j).tocsr()
        rows = np.concatenate([cols, cols])
        self._diff = sp.csr_matrix(
            (np.concatenate([ones, -ones]), (rows, np.concatenate([self.i, self.j]))),
            shape=(P, n))

    @property
    def count(self) -> int:
        """Number of pairs."""
        return int(self.i.size)

    # ---- per-pair values from per-particle values -----------------------------------
    def difference(self, a: np.ndarray) -> np.ndarray:
        """``a_i - a_j`` per pair, for ``a`` of shape (N,) -> (P,)."""
        return self._diff @ a

    # ---- per-particle sums of per-pair values ---------------------------------------
    def sum(self, on_i: np.ndarray, on_j: np.ndarray) -> np.ndarray:
        """Particle ``i`` of each pair receives ``on_i``, particle ``j`` receives ``on_j``.

        Arrays of shape (P,) give (N,); shape (k, P) gives (N, k).
        """
        return self._apply2(self._inc_i, on_i, self._inc_j, on_j)

    def mass_sum(self, q: np.ndarray, symmetric: bool) -> np.ndarray:
        """``Σ_b m_b q_ab`` for every particle; ``q`` (P,) or (k, P) given for the i side."""
        M = self._mass_sym if symmetric else self._mass_anti
        if q.ndim == 1:
            return M @ q
        out = np.empty((self.n, q.shape[0]))
        for c in range(q.shape[0]):
            out[:, c] = M @ q[c]
        return out

    def volume_sum(self, q: np.ndarray, rho: np.ndarray, symmetric: bool) -> np.ndarray:
        """``Σ_b (m_b/ρ_b) q_ab`` for every particle; ``q`` (P,) or (k, P) for the i side."""
        inv = 1.0 / rho
        inv_i, inv_j = inv[self.i], inv[self.j]
        sign = 1.0 if symmetric else -1.0
        if q.ndim == 1:
            return self._mass_i @ (q * inv_j) + sign * (self._mass_j @ (q * inv_i))
        out = np.empty((self.n, q.shape[0]))
        for c in range(q.shape[0]):
            out[:, c] = self._mass_i @ (q[c] * inv_j) + sign * (self._mass_j @ (q[c] * inv_i))
        return out

    def _apply2(self, A: sp.csr_matrix, a: np.ndarray, B: sp.csr_matrix, b: np.ndarray
                ) -> np.ndarray:
        if a.ndim == 1:
            return A @ a + B @ b
        out = np.empty((self.n, a.shape[0]))
        for c in range(a.shape[0]):
            out[:, c] = A @ a[c] + B @ b[c]
        return out


@attrs.define(eq=False)
class Pairs:
    """Pairs of one evaluation with their geometry and kernel values.

    Candidate pairs from the Verlet list are all kept; those beyond the
    kernel support carry ``W = dW/dr = 0`` and so add nothing.

    Attributes
    ----------
    topology:
        Index structure and sum operators (shared between evaluations until
        the neighbour list is rebuilt).
    dx:
        Separations ``x_i - x_j`` (nearest periodic image), shape (d, P), m.
    r:
        ``|dx|``, shape (P,), m.
    W, dWdr:
        Kernel value (1/m^d) and radial derivative (1/m^(d+1)), shape (P,).
    gradW:
        ``∇_i W_ij = dx/r · dW/dr`` (eq. 10), shape (d, P); ``∇_j W_ji = -gradW``.
    W0:
        Kernel value at r = 0 (the self contribution), 1/m^d.
    """

    topology: PairTopology
    dx: np.ndarray
    r: np.ndarray
    W: np.ndarray
    dWdr: np.ndarray
    gradW: np.ndarray
    W0: float

    @property
    def i(self) -> np.ndarray:
        """First particle of each pair."""
        return self.topology.i

    @property
    def j(self) -> np.ndarray:
        """Second particle of each pair."""
        return self.topology.j

    @property
    def n(self) -> int:
        """Number of particles."""
        return self.topology.n

    @property
    def count(self) -> int:
        """Number of pairs."""
        return self.topology.count

    def difference(self, a: np.ndarray) -> np.ndarray:
        """``a_i - a_j`` per pair: (N,) -> (P,); (N, k) -> (k, P)."""
        if a.ndim == 1:
            return self.topology.difference(a)
        return np.stack([self.topology.difference(np.ascontiguousarray(a[:, c]))
                         for c in range(a.shape[1])])

    def sum(self, on_i: np.ndarray, on_j: np.ndarray) -> np.ndarray:
        """See :meth:`PairTopology.sum`."""
        return self.topology.sum(on_i, on_j)

    def mass_sum(self, q: np.ndarray, symmetric: bool) -> np.ndarray:
        """``Σ_b m_b q_ab``; see :meth:`PairTopology.mass_sum`."""
        return self.topology.mass_sum(q, symmetric)

    def volume_sum(self, q: np.ndarray, rho: np.ndarray, symmetric: bool) -> np.ndarray:
        """``Σ_b (m_b/ρ_b) q_ab``; see :meth:`PairTopology.volume_sum`."""
        return self.topology.volume_sum(q, rho, symmetric)
