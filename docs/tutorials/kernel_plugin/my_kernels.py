"""The poly6 kernel of Müller, Charypar & Gross (2003), as a pysph_lite plugin."""

from __future__ import annotations

import math

import attrs
import numpy as np
from pysph_lite.kernels import Kernel


@attrs.frozen
class Poly6(Kernel):
    """``f(q) = (1 - q²/4)³`` for ``q < 2``: support 2h, like the cubic B-spline."""

    support = 2.0

    def shape(self, q: np.ndarray) -> np.ndarray:
        u = np.clip(1.0 - 0.25 * np.asarray(q, dtype=float) ** 2, 0.0, None)
        return u**3

    def dshape(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        u = np.clip(1.0 - 0.25 * q**2, 0.0, None)
        return -1.5 * q * u**2

    def normalisation(self, dim: int) -> float:
        # 1 / ∫ (1 - |y|²)³ d^d y over the unit ball, y = q/2 (hence 2^-d).
        return math.gamma(4.0 + 0.5 * dim) / (math.pi ** (0.5 * dim) * math.gamma(4.0)) / 2**dim
