"""Multi-threaded drivers of the 2-D passes.

Particles are split into contiguous ranges holding about equal numbers of
candidate pairs, one per thread; each thread adds into a private copy of the
output (a half pair list scatters to both particles, so threads cannot share
one), and the copies are summed afterwards. The summation order therefore
depends on the thread count; results agree to round-off.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import loops2d
from .loops import FASTMATH

_pjit = nb.njit(cache=True, fastmath=FASTMATH, nogil=True, parallel=True)


def chunk_bounds(start: np.ndarray, threads: int) -> np.ndarray:
    """Particle index bounds of ``threads`` ranges with about equal pair counts."""
    n = start.size - 1
    targets = np.linspace(0, start[-1], threads + 1)
    bounds = np.searchsorted(start[:-1], targets, side="left").astype(np.int64)
    bounds[0], bounds[-1] = 0, n
    return np.maximum.accumulate(bounds)


@_pjit
def geometry_density(kid, bounds, x, start, nbr, box_len, inv_h, s_w, s_dw, rc2, m, W, F, G,
                     act, beg, end, keep_F, bufs):
    for t in nb.prange(bounds.size - 1):
        bufs[t, :] = 0.0
        loops2d.geometry_density(kid, bounds[t], bounds[t + 1], x, start, nbr, box_len, inv_h,
                                 s_w, s_dw, rc2, m, W, F, G, act, beg, end, keep_F, bufs[t])


@_pjit
def continuity(bounds, beg, end, act, G, v, m, bufs):
    for t in nb.prange(bounds.size - 1):
        bufs[t, :] = 0.0
        loops2d.continuity(bounds[t], bounds[t + 1], beg, end, act, G, v, m, bufs[t])


@_pjit
def velocity_gradient(bounds, beg, end, act, G, v, V, bufs):
    for t in nb.prange(bounds.size - 1):
        bufs[t, :, :, :] = 0.0
        loops2d.velocity_gradient(bounds[t], bounds[t + 1], beg, end, act, G, v, V, bufs[t])


@_pjit
def momentum(bounds, beg, end, act, F, G, v, m, rho, prho2, tau, mode, mu2, eta2, bufs):
    for t in nb.prange(bounds.size - 1):
        bufs[t, :, :] = 0.0
        loops2d.momentum(bounds[t], bounds[t + 1], beg, end, act, F, G, v, m, rho, prho2, tau,
                         mode, mu2, eta2, bufs[t])


@_pjit
def xsph(bounds, beg, end, act, W, v, eV, bufs):
    for t in nb.prange(bounds.size - 1):
        bufs[t, :, :] = 0.0
        loops2d.xsph(bounds[t], bounds[t + 1], beg, end, act, W, v, eV, bufs[t])


@_pjit
def reduce_into(bufs, out):
    """out += Σ_t bufs[t], in parallel over particles."""
    n = out.shape[0]
    T = bufs.shape[0]
    flat_out = out.reshape(n, -1)
    flat = bufs.reshape(T, n, -1)
    k = flat.shape[2]
    for i in nb.prange(n):
        for c in range(k):
            s = 0.0
            for t in range(T):
                s += flat[t, i, c]
            flat_out[i, c] += s
