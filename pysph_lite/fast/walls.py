"""Compiled least-squares fit of :class:`~pysph_lite.boundaries.walls.ExtrapolatedWall`."""

from __future__ import annotations

import numba as nb
import numpy as np

from .kernels import shape

_jit = nb.njit(cache=True, fastmath=False, nogil=True)


@_jit
def _ipow(x, e):
    out = 1.0
    for _ in range(e):
        out *= x
    return out


@_jit
def _basis(q, exps, out):
    nb_, d = exps.shape
    for b in range(nb_):
        v = 1.0
        for k in range(d):
            v *= _ipow(q[k], exps[b, k])
        out[b] = v


@_jit
def _basis_gradient(q, exps, out):
    nb_, d = exps.shape
    for b in range(nb_):
        for k in range(d):
            e = exps[b, k]
            if e == 0:
                out[k, b] = 0.0
                continue
            v = e * _ipow(q[k], e - 1)
            for m in range(d):
                if m != k:
                    v *= _ipow(q[m], exps[b, m])
            out[k, b] = v


@_jit
def _cholesky_solve(A, B):
    """Solve A X = B in place of B for a small symmetric positive definite A (A is overwritten).

    Returns False if A is not positive definite (too few or degenerate points).
    """
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if s <= 0.0:
            return False
        A[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= A[i, k] * A[j, k]
            A[i, j] = t / A[j, j]
    m = B.shape[1]
    for c in range(m):
        for i in range(n):
            t = B[i, c]
            for k in range(i):
                t -= A[i, k] * B[k, c]
            B[i, c] = t / A[i, i]
        for i in range(n - 1, -1, -1):
            t = B[i, c]
            for k in range(i + 1, n):
                t -= A[k, i] * B[k, c]
            B[i, c] = t / A[i, i]
    return True


@_jit
def mls_fit(kid, k, f, x, s, xw, box_len, h, h_fit, s_w_fit, rc_fit2, exps):
    """Weights of the constrained quadratic/linear fit for every (virtual, fluid) pair.

    Same quantities as the numpy path of ``ExtrapolatedWall.update``: per
    pair the fit weight ``w``, ``α`` (value), ``β`` (gradient, 1/m) and
    ``x_w - x_f``; plus, per virtual particle, the number of fluid particles
    with non-zero weight.
    """
    P = k.shape[0]
    nw, d = s.shape
    nb_ = exps.shape[0]
    weight = np.zeros(P)
    alpha = np.zeros(P)
    beta = np.zeros((P, d))
    x_wf = np.empty((P, d))
    counts = np.zeros(nw, dtype=np.int64)
    phi = np.empty((P, nb_))
    q = np.empty(d)
    # per-pair geometry, weights and basis
    for p in range(P):
        w_ = k[p]
        r2 = 0.0
        for c in range(d):
            t = x[f[p], c] - s[w_, c]
            u = xw[w_, c] - x[f[p], c]
            L = box_len[c]
            if L > 0.0:
                t -= L * np.round(t / L)
                u -= L * np.round(u / L)
            q[c] = t / h
            x_wf[p, c] = u
            r2 += t * t
        if r2 < rc_fit2:
            fv, _ = shape(kid, np.sqrt(r2) / h_fit)
            weight[p] = s_w_fit * fv
        if weight[p] > 0.0:
            counts[w_] += 1
        row = phi[p]
        _basis(q, exps, row)
    A = np.empty((nb_, nb_))
    rhs = np.empty((nb_, 1 + d))
    grad = np.empty((d, nb_))
    a = 0
    while a < P:
        w_ = k[a]
        b = a
        while b < P and k[b] == w_:
            b += 1
        A[:] = 0.0
        for p in range(a, b):
            wt = weight[p]
            for r in range(nb_):
                for c in range(nb_):
                    A[r, c] += wt * phi[p, r] * phi[p, c]
        for c in range(d):
            q[c] = (xw[w_, c] - s[w_, c]) / h
        _basis(q, exps, rhs[:, 0])
        _basis_gradient(q, exps, grad)
        for c in range(d):
            rhs[:, 1 + c] = grad[c]
        if counts[w_] >= nb_ and _cholesky_solve(A, rhs):
            y = rhs
            for p in range(a, b):
                wt = weight[p]
                sa = 0.0
                for r in range(nb_):
                    sa += phi[p, r] * y[r, 0]
                alpha[p] = wt * sa
                for c in range(d):
                    sb = 0.0
                    for r in range(nb_):
                        sb += phi[p, r] * y[r, 1 + c]
                    beta[p, c] = wt * sb / h
        a = b
    return weight, alpha, beta, x_wf, counts


@_jit
def ghost_velocity(k, f, alpha, v, v_wall, widx):
    """v[w] = v_wall + Σ_f α_wf (v_f - v_wall) for the wall's virtual particles, in place."""
    nw = widx.shape[0]
    d = v.shape[1]
    acc = np.zeros((nw, d))
    for p in range(k.shape[0]):
        w_ = k[p]
        a_ = alpha[p]
        for c in range(d):
            acc[w_, c] += a_ * (v[f[p], c] - v_wall[c])
    for w_ in range(nw):
        for c in range(d):
            v[widx[w_], c] = v_wall[c] + acc[w_, c]


@_jit
def ghost_gradient(k, f, beta, v, v_wall, widx, G):
    """G[w, a, b] = Σ_f β_wf,a (v_f - v_wall)_b for the wall's virtual particles, in place."""
    nw = widx.shape[0]
    d = v.shape[1]
    acc = np.zeros((nw, d, d))
    for p in range(k.shape[0]):
        w_ = k[p]
        for a in range(d):
            ba = beta[p, a]
            for b in range(d):
                acc[w_, a, b] += ba * (v[f[p], b] - v_wall[b])
    for w_ in range(nw):
        for a in range(d):
            for b in range(d):
                G[widx[w_], a, b] = acc[w_, a, b]


@_jit
def ghost_pressure_sums(k, f, weight, x_wf, normal, rho, p, g, nw):
    """Σ_f w (p_f + ρ_f (g·n)(n·(x_w - x_f))) and Σ_f w per virtual particle.

    Where the normal is zero the full ``g·(x_w - x_f)`` is used (see
    ``_hydrostatic_pressure`` in the walls module).
    """
    d = x_wf.shape[1]
    num = np.zeros(nw)
    den = np.zeros(nw)
    for q in range(k.shape[0]):
        w_ = k[q]
        fi = f[q]
        gn = 0.0
        nx = 0.0
        known = False
        for c in range(d):
            if normal[w_, c] != 0.0:
                known = True
        if known:
            for c in range(d):
                gn += g[c] * normal[w_, c]
                nx += normal[w_, c] * x_wf[q, c]
            hydro = rho[fi] * gn * nx
        else:
            s = 0.0
            for c in range(d):
                s += g[c] * x_wf[q, c]
            hydro = rho[fi] * s
        num[w_] += weight[q] * (p[fi] + hydro)
        den[w_] += weight[q]
    return num, den
