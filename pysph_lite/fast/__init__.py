"""Compiled fast path (numba) for the built-in components.

When numba is installed (``pip install pysph-lite[fast]``) a
:class:`~pysph_lite.simulation.Simulation` whose components all have a fast
implementation evaluates its right-hand side with compiled pair loops over a
cell-list neighbour list; the numpy/scipy path stays and gives the same
results to round-off. What has a fast path:

* kernels: every kernel. The built-in ones are compiled into the pair loops
  (:mod:`pysph_lite.fast.kernels`); any other kernel is evaluated by its
  numpy methods on the per-pair distances, and the rest of the evaluation
  stays compiled;
* equations of state and integrators: all (they act on whole arrays);
* density: summation, continuity; viscosity: strain rate, Morris, none;
* boundaries: periodic, fixed, Adami and extrapolated walls -- every boundary
  that does not read ``ctx.pairs`` (``uses_pairs = False``).

Anything else makes the simulation fall back to the numpy path as a whole,
with a log message naming the component.
"""

from __future__ import annotations

import importlib.util
from typing import Any

_AVAILABLE = importlib.util.find_spec("numba") is not None


def available() -> bool:
    """True if numba can be imported."""
    return _AVAILABLE


def unsupported(sim: Any) -> str | None:
    """Why ``sim`` cannot use the fast path, or None if it can."""
    if not _AVAILABLE:
        return "numba is not installed (pip install 'pysph-lite[fast]')"
    from .support import first_unsupported

    return first_unsupported(sim)


def describe(cls: type, group: str) -> str:
    """How components of class ``cls`` run on the fast path: 'compiled', 'numpy' or 'no'."""
    from .support import fast_status

    return fast_status(cls, group)


__all__ = ["available", "describe", "unsupported"]
