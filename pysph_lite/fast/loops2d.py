"""Compiled pair loops specialised to two dimensions.

The same passes as :mod:`pysph_lite.fast.loops`, written with scalar
components: numba does not unroll loops over a run-time dimension, and the
2-D channel and vortex cases are where speed matters most (this form runs
the pair loops two to three times faster). Both modules are checked against
the numpy path by the test suite.

Every pass works on a range ``lo <= i < hi`` of particles and adds into the
output arrays it is given, so that the same code runs serially (one range,
the real outputs) or on several threads (one range and one private output
buffer per thread, summed afterwards; see :mod:`pysph_lite.fast.threads`).
The active partners of particle ``i`` are ``act[beg[i]:end[i]]``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .kernels import shape
from .loops import FASTMATH

_jit = nb.njit(cache=True, fastmath=FASTMATH, nogil=True)


@_jit
def geometry_density(kid, lo, hi, x, start, nbr, box_len, inv_h, s_w, s_dw, rc2, m, W, F, G,
                     act, beg, end, keep_F, rho_sum):
    """Active pairs (r < rc) of rows ``lo..hi`` with W, F = (dW/dr)/r and ∇W.

    The active partners of particle ``i`` go to ``act[beg[i]:end[i]]`` (the
    front of its candidate row), with their kernel data at the same positions
    (F only if ``keep_F``: the Morris term alone needs it). Adds Σ_b m_b W_ab
    (no self term) to ``rho_sum``.
    """
    L0, L1 = box_len[0], box_len[1]
    for i in range(lo, hi):
        xi, yi, mi = x[i, 0], x[i, 1], m[i]
        acc = 0.0
        c = start[i]
        beg[i] = c
        for p in range(start[i], start[i + 1]):
            j = nbr[p]
            dx = xi - x[j, 0]
            dy = yi - x[j, 1]
            if L0 > 0.0:
                if dx > 0.5 * L0:
                    dx -= L0
                elif dx < -0.5 * L0:
                    dx += L0
            if L1 > 0.0:
                if dy > 0.5 * L1:
                    dy -= L1
                elif dy < -0.5 * L1:
                    dy += L1
            r2 = dx * dx + dy * dy
            if r2 < rc2:
                r = np.sqrt(r2)
                f, df = shape(kid, r * inv_h)
                w = s_w * f
                # f'(0) = 0 for a smooth kernel, so coincident particles get F = 0
                ff = s_dw * df / max(r, 1e-300)
                W[c] = w
                if keep_F:
                    F[c] = ff
                G[0, c] = dx * ff
                G[1, c] = dy * ff
                act[c] = j
                c += 1
                acc += m[j] * w
                rho_sum[j] += mi * w
        end[i] = c
        rho_sum[i] += acc


@_jit
def continuity(lo, hi, beg, end, act, G, v, m, out):
    """Adds dρ_a/dt = Σ_b m_b v_ab · ∇_a W_ab to ``out``."""
    for i in range(lo, hi):
        acc = 0.0
        mi, vxi, vyi = m[i], v[i, 0], v[i, 1]
        for p in range(beg[i], end[i]):
            j = act[p]
            s = (vxi - v[j, 0]) * G[0, p] + (vyi - v[j, 1]) * G[1, p]
            acc += m[j] * s
            out[j] += mi * s
        out[i] += acc


@_jit
def velocity_gradient(lo, hi, beg, end, act, G, v, V, out):
    """Adds out[a, k, l] = Σ_b V_b (v_b - v_a)_l ∂_k W_ab, with volumes ``V = m/ρ``."""
    for i in range(lo, hi):
        Vi, vxi, vyi = V[i], v[i, 0], v[i, 1]
        a00 = a01 = a10 = a11 = 0.0
        for p in range(beg[i], end[i]):
            j = act[p]
            gx, gy = G[0, p], G[1, p]
            ux, uy = v[j, 0] - vxi, v[j, 1] - vyi
            Vj = V[j]
            a00 += Vj * (ux * gx)
            a01 += Vj * (uy * gx)
            a10 += Vj * (ux * gy)
            a11 += Vj * (uy * gy)
            out[j, 0, 0] += Vi * (ux * gx)
            out[j, 0, 1] += Vi * (uy * gx)
            out[j, 1, 0] += Vi * (ux * gy)
            out[j, 1, 1] += Vi * (uy * gy)
        out[i, 0, 0] += a00
        out[i, 0, 1] += a01
        out[i, 1, 0] += a10
        out[i, 1, 1] += a11


@_jit
def momentum(lo, hi, beg, end, act, F, G, v, m, rho, prho2, tau, mode, mu2, eta2, a):
    """Adds the pressure term of eq. (12) plus the viscous term to ``a``.

    ``prho2 = p/ρ²``; ``mode`` 0: no viscosity, 1: strain rate with
    ``tau = μ ε/ρ²``, 2: Morris et al. with ``mu2 = 2μ``, ``eta2 = η²``.
    """
    t00 = t01 = t10 = t11 = 0.0
    for i in range(lo, hi):
        pi, mi, ri = prho2[i], m[i], rho[i]
        vxi, vyi = v[i, 0], v[i, 1]
        if mode == 1:
            t00, t01, t10, t11 = tau[i, 0, 0], tau[i, 0, 1], tau[i, 1, 0], tau[i, 1, 1]
        ax = ay = 0.0
        for pp in range(beg[i], end[i]):
            j = act[pp]
            gx, gy = G[0, pp], G[1, pp]
            c = pi + prho2[j]
            qx = -c * gx
            qy = -c * gy
            if mode == 1:
                qx += (t00 + tau[j, 0, 0]) * gx + (t01 + tau[j, 0, 1]) * gy
                qy += (t10 + tau[j, 1, 0]) * gx + (t11 + tau[j, 1, 1]) * gy
            elif mode == 2 and F[pp] != 0.0:
                # r² from the cached gradient: ∇W = dx F, so r² = |∇W|²/F².
                f = F[pp]
                r2 = (gx * gx + gy * gy) / (f * f)
                fac = mu2 * r2 * f / (ri * rho[j] * (r2 + eta2))
                qx += fac * (vxi - v[j, 0])
                qy += fac * (vyi - v[j, 1])
            mj = m[j]
            ax += mj * qx
            ay += mj * qy
            a[j, 0] -= mi * qx
            a[j, 1] -= mi * qy
        a[i, 0] += ax
        a[i, 1] += ay


@_jit
def xsph(lo, hi, beg, end, act, W, v, eV, u):
    """Adds -ε Σ_b (m_b/ρ_b) v_ab W_ab (eq. 20) to ``u``; ``eV = ε m/ρ``."""
    for i in range(lo, hi):
        Vi, vxi, vyi = eV[i], v[i, 0], v[i, 1]
        ax = ay = 0.0
        for p in range(beg[i], end[i]):
            j = act[p]
            w = W[p]
            tx = (vxi - v[j, 0]) * w
            ty = (vyi - v[j, 1]) * w
            Vj = eV[j]
            ax -= Vj * tx
            ay -= Vj * ty
            u[j, 0] += Vi * tx
            u[j, 1] += Vi * ty
        u[i, 0] += ax
        u[i, 1] += ay
