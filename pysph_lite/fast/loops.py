"""Compiled pair loops of the fast path.

The neighbour list is a half list in CSR form: for particle ``i`` the
partners ``j > i`` are ``nbr[start[i]:start[i+1]]``, sorted, within the
interaction radius plus the Verlet skin. The first pass of each evaluation
keeps the pairs inside the kernel support (the *active* list, same CSR form)
with their kernel value ``W`` and ``F = (dW/dr)/r``; the later passes walk
only those, recomputing separations from positions (nearest periodic image)
so that no per-pair vectors are stored. The formulas are those of the numpy
path (see the modules cited in each docstring); only the order of summation
and the rounding of a few products differ.

These versions work in any dimension; :mod:`pysph_lite.fast.loops2d` holds
two-dimensional ones written with scalar components.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .kernels import shape

#: LLVM fast-math flags: fused multiply-add, reciprocal and approximate-function
#: rewrites only (no assumption that values are finite, so NaN still propagates
#: to the simulation's checks); results differ from the numpy path by round-off.
FASTMATH = {"contract", "arcp", "afn"}

_jit = nb.njit(cache=True, fastmath=FASTMATH, nogil=True)


@_jit
def _separation(x, i, j, box_len, dx):
    # Nearest periodic image by comparison (|s| < L always holds for listed
    # pairs); equal to the numpy path's build-time image shift.
    d = x.shape[1]
    r2 = 0.0
    for k in range(d):
        s = x[i, k] - x[j, k]
        L = box_len[k]
        if L > 0.0:
            if s > 0.5 * L:
                s -= L
            elif s < -0.5 * L:
                s += L
        dx[k] = s
        r2 += s * s
    return r2


# ---- neighbour list ------------------------------------------------------------------
@_jit
def _cell_coords(x, lo, size, ncell, periodic, box_lo, box_len, coords):
    n, d = x.shape
    for i in range(n):
        for k in range(d):
            if periodic[k]:
                t = (x[i, k] - box_lo[k]) / box_len[k]
                t -= np.floor(t)
                c = int(t * ncell[k])
                if c >= ncell[k]:
                    c = ncell[k] - 1
            else:
                c = int((x[i, k] - lo[k]) / size[k])
                if c >= ncell[k]:
                    c = ncell[k] - 1
                if c < 0:
                    c = 0
            coords[i, k] = c


@_jit
def _linear(c, ncell):
    idx = 0
    for k in range(c.shape[0]):
        idx = idx * ncell[k] + c[k]
    return idx


@_jit
def half_list(x, lo, size, ncell, periodic, box_lo, box_len, radius, group):
    """CSR half neighbour list: (start (N+1,), nbr) of pairs j > i with |x_i - x_j| < radius.

    Pairs of two particles with the same ``group`` number >= 0 are left out.
    """
    n, d = x.shape
    coords = np.empty((n, d), dtype=np.int64)
    _cell_coords(x, lo, size, ncell, periodic, box_lo, box_len, coords)
    total = 1
    for k in range(d):
        total *= ncell[k]
    cell_of = np.empty(n, dtype=np.int64)
    count = np.zeros(total + 1, dtype=np.int64)
    for i in range(n):
        c = _linear(coords[i], ncell)
        cell_of[i] = c
        count[c + 1] += 1
    for c in range(total):
        count[c + 1] += count[c]
    order = np.empty(n, dtype=np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1
    noff = 3**d
    offsets = np.empty((noff, d), dtype=np.int64)
    for o in range(noff):
        rem = o
        for k in range(d - 1, -1, -1):
            offsets[o, k] = rem % 3 - 1
            rem //= 3
    r2max = radius * radius
    dx = np.empty(d)
    cc = np.empty(d, dtype=np.int64)
    # Two sweeps: count partners per particle, then fill.
    deg = np.zeros(n, dtype=np.int64)
    for sweep in range(2):
        if sweep == 1:
            start = np.empty(n + 1, dtype=np.int64)
            start[0] = 0
            for i in range(n):
                start[i + 1] = start[i] + deg[i]
            nbr = np.empty(start[n], dtype=np.int32)
            pos = start[:-1].copy()
        for i in range(n):
            for o in range(noff):
                ok = True
                for k in range(d):
                    c = coords[i, k] + offsets[o, k]
                    if periodic[k]:
                        c %= ncell[k]
                    elif c < 0 or c >= ncell[k]:
                        ok = False
                    cc[k] = c
                if not ok:
                    continue
                cell = _linear(cc, ncell)
                for q in range(count[cell], count[cell + 1]):
                    j = order[q]
                    if j <= i or (group[i] >= 0 and group[i] == group[j]):
                        continue
                    if _separation(x, i, j, box_len, dx) < r2max:
                        if sweep == 0:
                            deg[i] += 1
                        else:
                            nbr[pos[i]] = j
                            pos[i] += 1
    for i in range(n):
        a, b = start[i], start[i + 1]
        # insertion sort of a short row: ascending partners, sequential memory access
        for p in range(a + 1, b):
            v = nbr[p]
            q = p - 1
            while q >= a and nbr[q] > v:
                nbr[q + 1] = nbr[q]
                q -= 1
            nbr[q + 1] = v
    return start, nbr


@_jit
def screen(x, v, rho, p, fluid, rho_lo, rho_hi, lo, hi):
    """True if every fluid particle is finite, inside [lo, hi] and in the density band.

    A quick test for the common case; the simulation's detailed check names
    the offenders when it is False.
    """
    d = x.shape[1]
    for a in range(fluid.shape[0]):
        i = fluid[a]
        r = rho[i]
        if not (r >= rho_lo and r <= rho_hi and np.isfinite(p[i])):
            return False
        for k in range(d):
            if not (x[i, k] >= lo[k] and x[i, k] <= hi[k] and np.isfinite(v[i, k])):
                return False
    return True


@_jit
def max_speed2(v, fluid):
    """Largest |v|² over the fluid particles."""
    d = v.shape[1]
    worst = 0.0
    for a in range(fluid.shape[0]):
        s = 0.0
        for k in range(d):
            s += v[fluid[a], k] * v[fluid[a], k]
        if s > worst:
            worst = s
    return worst


@_jit
def max_displacement2(x, x_ref):
    n, d = x.shape
    worst = 0.0
    for i in range(n):
        s = 0.0
        for k in range(d):
            t = x[i, k] - x_ref[i, k]
            s += t * t
        if s > worst:
            worst = s
    return worst


# ---- kernel values and density -------------------------------------------------------
@_jit
def geometry_density(kid, lo, hi, x, start, nbr, box_len, inv_h, s_w, s_dw, rc2, m, W, F, G,
                     act, beg, end, keep_F, rho_sum):
    """Active pairs (r < rc) with W, F = (dW/dr)/r and ∇W (d, P); adds Σ_b m_b W_ab.

    ``kid`` selects the compiled kernel shape (:mod:`pysph_lite.fast.kernels`); ``s_w = σ/h^d``,
    ``s_dw = σ/h^(d+1)``. Particle ``i``'s active partners go to
    ``act[beg[i]:end[i]]``, their kernel data to the same positions.
    """
    d = x.shape[1]
    dx = np.empty(d)
    for i in range(lo, hi):
        acc = 0.0
        c = start[i]
        beg[i] = c
        for p in range(start[i], start[i + 1]):
            j = nbr[p]
            r2 = _separation(x, i, j, box_len, dx)
            if r2 < rc2:
                r = np.sqrt(r2)
                f, df = shape(kid, r * inv_h)
                w = s_w * f
                # f'(0) = 0 for a smooth kernel, so coincident particles get F = 0
                ff = s_dw * df / max(r, 1e-300)
                W[c] = w
                if keep_F:
                    F[c] = ff
                for k in range(d):
                    G[k, c] = dx[k] * ff
                act[c] = j
                c += 1
                acc += m[j] * w
                rho_sum[j] += m[i] * w
        end[i] = c
        rho_sum[i] += acc


@_jit
def geometry_numpy_kernel(x, start, nbr, box_len, r, Wc, dWdr, W, F, G, act, beg, end):
    """Active pairs from kernel values computed outside (``Wc``, ``dWdr`` at distances ``r``)."""
    n, d = x.shape
    dx = np.empty(d)
    for i in range(n):
        c = start[i]
        beg[i] = c
        for p in range(start[i], start[i + 1]):
            j = nbr[p]
            _separation(x, i, j, box_len, dx)
            if Wc[p] != 0.0 or dWdr[p] != 0.0:
                ff = dWdr[p] / r[p] if r[p] > 0.0 else 0.0
                W[c] = Wc[p]
                F[c] = ff
                for k in range(d):
                    G[k, c] = dx[k] * ff
                act[c] = j
                c += 1
        end[i] = c


@_jit
def pair_distances(x, start, nbr, box_len, r_out):
    """|x_i - x_j| for every listed pair."""
    n, d = x.shape
    dx = np.empty(d)
    for i in range(n):
        for p in range(start[i], start[i + 1]):
            r_out[p] = np.sqrt(_separation(x, i, nbr[p], box_len, dx))


@_jit
def mass_sum_W(beg, end, act, m, W, rho_sum):
    """Adds Σ_b m_b W_ab from cached kernel values (without the self term)."""
    n = end.shape[0]
    for i in range(n):
        acc = 0.0
        for p in range(beg[i], end[i]):
            j = act[p]
            acc += m[j] * W[p]
            rho_sum[j] += m[i] * W[p]
        rho_sum[i] += acc


@_jit
def continuity(lo, hi, beg, end, act, G, v, m, out):
    """Adds dρ_a/dt = Σ_b m_b v_ab · ∇_a W_ab (density/builtin.py)."""
    d = v.shape[1]
    for i in range(lo, hi):
        acc = 0.0
        for p in range(beg[i], end[i]):
            j = act[p]
            s = 0.0
            for k in range(d):
                s += (v[i, k] - v[j, k]) * G[k, p]
            acc += m[j] * s
            out[j] += m[i] * s
        out[i] += acc


# ---- viscosity and momentum ----------------------------------------------------------
@_jit
def velocity_gradient(lo, hi, beg, end, act, G, v, V, out):
    """Adds out[a, k, l] = Σ_b V_b (v_b - v_a)_l ∂_k W_ab, V = m/ρ (viscosity/builtin.py)."""
    d = v.shape[1]
    acc = np.empty((d, d))
    u = np.empty(d)
    for i in range(lo, hi):
        Vi = V[i]
        acc[:] = 0.0
        for p in range(beg[i], end[i]):
            j = act[p]
            Vj = V[j]
            for l_ in range(d):
                u[l_] = v[j, l_] - v[i, l_]
            for k in range(d):
                g = G[k, p]
                for l_ in range(d):
                    t = u[l_] * g
                    acc[k, l_] += Vj * t
                    out[j, k, l_] += Vi * t
        for k in range(d):
            for l_ in range(d):
                out[i, k, l_] += acc[k, l_]


@_jit
def momentum(lo, hi, beg, end, act, F, G, v, m, rho, prho2, tau, mode, mu2, eta2, a):
    """Adds the pressure term of eq. (12) plus the viscous term to ``a``.

    ``prho2 = p/ρ²``; ``mode`` 0: none; 1: strain rate with ``tau = μ ε/ρ²``
    (N, d, d); 2: Morris et al. with ``mu2 = 2μ`` and ``eta2 = η²``.
    """
    d = v.shape[1]
    q = np.empty(d)
    acc = np.empty(d)
    for i in range(lo, hi):
        pi = prho2[i]
        mi = m[i]
        acc[:] = 0.0
        for pp in range(beg[i], end[i]):
            j = act[pp]
            coef = pi + prho2[j]
            for k in range(d):
                q[k] = -coef * G[k, pp]
            if mode == 1:
                for k in range(d):
                    s = 0.0
                    for l_ in range(d):
                        s += (tau[i, k, l_] + tau[j, k, l_]) * G[l_, pp]
                    q[k] += s
            elif mode == 2 and F[pp] != 0.0:
                f = F[pp]
                g2 = 0.0
                for k in range(d):
                    g2 += G[k, pp] * G[k, pp]
                r2 = g2 / (f * f)
                fac = mu2 * r2 * f / (rho[i] * rho[j] * (r2 + eta2))
                for k in range(d):
                    q[k] += fac * (v[i, k] - v[j, k])
            mj = m[j]
            for k in range(d):
                acc[k] += mj * q[k]
                a[j, k] -= mi * q[k]
        for k in range(d):
            a[i, k] += acc[k]


@_jit
def xsph(lo, hi, beg, end, act, W, v, eV, u):
    """Adds -ε Σ_b (m_b/ρ_b) v_ab W_ab (eq. 20) to ``u``; ``eV = ε m/ρ``."""
    d = v.shape[1]
    acc = np.empty(d)
    for i in range(lo, hi):
        Vi = eV[i]
        acc[:] = 0.0
        for p in range(beg[i], end[i]):
            j = act[p]
            w = W[p]
            Vj = eV[j]
            for k in range(d):
                t = (v[i, k] - v[j, k]) * w
                acc[k] -= Vj * t
                u[j, k] += Vi * t
        for k in range(d):
            u[i, k] += acc[k]


@_jit
def viscous_stress(G, mu, trace_factor, rho, tau):
    """tau = μ ε / ρ² with ε = G + Gᵀ - trace_factor δ tr G (eq. 13), per particle."""
    n, d, _ = G.shape
    for a in range(n):
        tr = 0.0
        for k in range(d):
            tr += G[a, k, k]
        s = mu / (rho[a] * rho[a])
        for k in range(d):
            for l_ in range(d):
                e = G[a, k, l_] + G[a, l_, k]
                if k == l_:
                    e -= trace_factor * tr
                tau[a, k, l_] = s * e
