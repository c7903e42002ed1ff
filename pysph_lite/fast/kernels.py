"""Compiled shapes of the built-in kernels.

Each built-in kernel's ``scalar(q) -> (f, f')`` is compiled once and selected
inside the pair loops by an integer id, so the loops can be cached on disk
(numba cannot cache code specialised on a function passed at run time). A
kernel outside this table runs on the fast path with its values computed by
its numpy methods.
"""

from __future__ import annotations

import numba as nb

from ..kernels.cubic import CubicSpline

_jit = nb.njit(cache=True, nogil=True)

#: Built-in kernel classes by fast-path id.
COMPILED: tuple[type, ...] = (CubicSpline,)

_cubic = _jit(CubicSpline.scalar)


@_jit
def shape(kid, q):
    """f(q), f'(q) of built-in kernel ``kid`` (an index into :data:`COMPILED`)."""
    if kid == 0:
        return _cubic(q)
    return 0.0, 0.0


def kernel_id(cls: type) -> int | None:
    """Fast-path id of a kernel class, or None if its shape is not compiled."""
    for k, c in enumerate(COMPILED):
        if cls is c:
            return k
    return None
