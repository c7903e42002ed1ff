"""A local quadratic least-squares fit: consistent first and second derivatives.

For every fluid particle ``a``, the differences ``f_b - f_a`` over its
neighbours are fitted by weighted least squares with the monomials of
degree 1 and 2 of ``s = (x_b - x_a)/h``::

    minimise  Σ_b w_ab (f_b - f_a - Σ_n c_n s^α_n)²,
    w_ab = V_b k(r_ab) / |s|²,   k(r) = -2 h² (dW/dr)/r >= 0,   V_b = m_b/ρ_b.

The linear coefficients are ``h ∇f`` and those of the squares
``h² ∂²f/∂x_k² / 2``: exact for every quadratic field on any arrangement of
particles with a non-degenerate neighbourhood. On a regular lattice the
fitted Laplacian is a positive multiple of ``Σ_b w_ab |s|² (f_b - f_a)``,
i.e. Morris et al.'s (1997) sum ``Σ_b V_b k (f_b - f_a)/h²``, so it keeps that
operator's compact stencil and stability limit; unlike it, it carries no
lattice-sum error and no error when rows of particles slide past each other.

The moment matrix depends on positions and volumes only; it is built once
per force evaluation and shared by every operator that asks for a fit
(:mod:`pysph_lite.density.consistent`, :mod:`pysph_lite.viscosity.consistent`).
"""

from __future__ import annotations

import itertools
import weakref

import numpy as np
import scipy.sparse as sp

from .context import Evaluation
from .pairs import Pairs, PairTopology

_INCIDENCE: weakref.WeakKeyDictionary[PairTopology, sp.csr_matrix] = weakref.WeakKeyDictionary()
_FITS: weakref.WeakKeyDictionary[Pairs, dict] = weakref.WeakKeyDictionary()


def _incidence(topology: PairTopology) -> sp.csr_matrix:
    """``[I_i | I_j]`` of shape (N, 2P): row a sums the i-side and j-side values of its pairs."""
    inc = _INCIDENCE.get(topology)
    if inc is None:
        P, n = topology.count, topology.n
        rows = np.concatenate([topology.i, topology.j])
        inc = sp.csr_matrix((np.ones(2 * P), (rows, np.arange(2 * P))), shape=(n, 2 * P))
        _INCIDENCE[topology] = inc
    return inc


def exponents(dim: int, degrees: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Multi-indices ``α`` of ``dim`` variables with ``|α|`` in ``degrees``.

    Within a degree the order is descending, so degree 1 gives ``e_0, e_1, ...``.
    """
    out = []
    for deg in degrees:
        out += sorted((a for a in itertools.product(range(deg + 1), repeat=dim) if sum(a) == deg),
                      reverse=True)
    return out


def monomials(dx: np.ndarray, h: float, alphas: list[tuple[int, ...]]) -> np.ndarray:
    """``s^α`` per pair for ``s = -dx/h`` (the i side sees ``x_j - x_i``), shape (len(α), P)."""
    s = -dx / h
    top = max(max(a) for a in alphas)
    powers = [[None, s[c]] for c in range(dx.shape[0])]
    for c in range(dx.shape[0]):
        for _ in range(2, top + 1):
            powers[c].append(powers[c][-1] * s[c])
    out = np.empty((len(alphas), dx.shape[1]))
    for k, a in enumerate(alphas):
        factors = [powers[c][e] for c, e in enumerate(a) if e]
        out[k] = factors[0]
        for f in factors[1:]:
            out[k] *= f
    return out


def volume_moment_sums(ctx: Evaluation, q: np.ndarray, odd: np.ndarray) -> np.ndarray:
    """``Σ_b V_b q_c(r_ab)`` per particle for pair columns ``q`` (k, P) given for the i side.

    Column ``c`` is odd in ``r`` where ``odd[c]`` (the j side then sees ``-q_c``).
    Returns shape (N, k).
    """
    pairs, p = ctx.pairs, ctx.particles
    vol = p.m / p.rho
    sign = np.where(odd, -1.0, 1.0)
    k, P = q.shape
    stacked = np.empty((k, 2 * P))
    np.multiply(q, vol[pairs.j], out=stacked[:, :P])
    np.multiply(q, vol[pairs.i], out=stacked[:, P:])
    stacked[:, P:] *= sign[:, None]
    inc = _incidence(pairs.topology)
    # one matrix-vector product per contiguous column: faster than a transposed dense product
    out = np.empty((p.n, k))
    for c in range(k):
        out[:, c] = inc @ stacked[c]
    return out


def _geometry(ctx: Evaluation) -> dict:
    """Basis values, weights and the inverse moment matrices of one evaluation (cached)."""
    # One set of weights per evaluation: the fit is exact for quadratics whatever the
    # (positive) weights, so virtual densities reset later by a boundary need no refit.
    cache = _FITS.get(ctx.pairs)
    if cache is not None:
        return cache
    pairs, p = ctx.pairs, ctx.particles
    d, h = p.dim, ctx.h
    basis = exponents(d, (1, 2))
    moments = exponents(d, (2, 3, 4))
    # w = k/|s|² = -2 h⁴ (dW/dr)/r³: the fitted Laplacian's weights are then Morris's on a lattice
    weight = np.zeros(pairs.count)
    np.divide(-2.0 * h**4 * pairs.dWdr, pairs.r**3, out=weight, where=pairs.r > 0)
    mono = monomials(pairs.dx, h, basis + moments)
    n = len(basis)
    S = volume_moment_sums(ctx, weight * mono[n:],
                           np.array([sum(a) % 2 == 1 for a in moments]))
    index = {a: k for k, a in enumerate(moments)}
    pick = np.array([[index[tuple(x + y for x, y in zip(a, b, strict=True))]
                      for b in basis] for a in basis])
    M = S[:, pick]
    Minv = np.zeros_like(M)
    fl = np.flatnonzero(p.fluid)
    try:
        Minv[fl] = np.linalg.inv(M[fl])
    except np.linalg.LinAlgError:
        Minv[fl] = np.linalg.pinv(M[fl])
    cache = {"basis": basis, "wP": weight * mono[:n],
             "odd": np.array([sum(a) % 2 == 1 for a in basis]), "Minv": Minv, "fits": []}
    _FITS[ctx.pairs] = cache
    return cache


def quadratic_fit(ctx: Evaluation, f: np.ndarray) -> np.ndarray:
    """Fit coefficients ``c[a, n, l]`` of ``f_l`` at every particle, (N, n, k), for ``f`` (N, k).

    Row ``n`` belongs to the monomial ``exponents(d, (1, 2))[n]`` of ``s = r/h``:
    ``c[:, :d, l] = h ∇f_l`` and, for ``α = 2 e_k``, ``c = h² ∂²f_l/∂x_k² / 2``.
    Rows of virtual particles are zero. Repeated calls with the same ``f`` in one
    evaluation reuse the result.
    """
    geo = _geometry(ctx)
    for f_old, coef in geo["fits"]:
        if f_old.shape == f.shape and np.array_equal(f_old, f):
            return coef
    pairs = ctx.pairs
    k = f.shape[1]
    wP = geo["wP"]
    n = wP.shape[0]
    df = -pairs.difference(f)  # f_j - f_i for the i side, (k, P)
    cols = (wP[:, None, :] * df[None, :, :]).reshape(n * k, -1)
    # f_j - f_i is odd in r: a column is odd when its monomial is even.
    B = volume_moment_sums(ctx, cols, np.repeat(~geo["odd"], k)).reshape(-1, n, k)
    coef = np.einsum("anm,amk->ank", geo["Minv"], B)
    geo["fits"].append((f.copy(), coef))
    return coef


def fit_gradient(ctx: Evaluation, f: np.ndarray) -> np.ndarray:
    """``G[a, k, l] = ∂f_l/∂x_k`` (N, d, k) from :func:`quadratic_fit`; zero on virtual ones."""
    d = ctx.particles.dim
    return quadratic_fit(ctx, f)[:, :d, :] / ctx.h


def fit_laplacian(ctx: Evaluation, f: np.ndarray) -> np.ndarray:
    """``∇²f_l`` (N, k) from :func:`quadratic_fit`; zero on virtual particles."""
    d = ctx.particles.dim
    basis = _geometry(ctx)["basis"]
    squares = [basis.index(tuple(2 if c == k else 0 for c in range(d))) for k in range(d)]
    return 2.0 * quadratic_fit(ctx, f)[:, squares, :].sum(axis=1) / (ctx.h * ctx.h)


__all__ = ["exponents", "fit_gradient", "fit_laplacian", "monomials", "quadratic_fit",
           "volume_moment_sums"]
