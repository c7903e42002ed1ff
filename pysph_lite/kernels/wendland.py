"""Wendland's (1995) compactly supported kernels C2, C4 and C6, support 2h.

Wendland's functions ``ψ_{ℓ,k}(s)`` (``s = r / (2h)``, zero for ``s >= 1``)
are positive definite in ``d`` dimensions when ``ℓ >= floor(d/2) + k + 1``.
The smallest admissible ``ℓ`` differs between one dimension and two or three,
so the polynomials do too:

==== =============================================== ==========================================
     d = 1                                           d = 2, 3
==== =============================================== ==========================================
C2   ``(1-s)^3 (3s + 1)``                            ``(1-s)^4 (4s + 1)``
C4   ``(1-s)^5 (8s² + 5s + 1)``                      ``(1-s)^6 (35s² + 18s + 3) / 3``
C6   ``(1-s)^7 (21s³ + 19s² + 7s + 1)``              ``(1-s)^8 (32s³ + 25s² + 8s + 1)``
==== =============================================== ==========================================

Written in ``q = r/h`` (``s = q/2``) with the usual SPH normalisation
constants (``sigma_d = 1 / ∫ f(|y|) d^d y``):

* C2: ``5/8`` (1-D), ``7/(4π)`` (2-D), ``21/(16π)`` (3-D);
* C4: ``3/4``, ``9/(4π)``, ``495/(256π)``;
* C6: ``55/64``, ``39/(14π)``, ``1365/(512π)``.

Their Fourier transforms are positive (no pairing instability) and decay as
``k^-(d + 2k + 1)``.
"""

from __future__ import annotations

import math
from typing import ClassVar

import attrs
import numpy as np

from .base import Kernel


@attrs.frozen
class _Wendland(Kernel):
    """``f(q) = (1 - q/2)^n P(q)`` for ``q < 2``, with ``n`` and ``P`` depending on ``dim``."""

    support = 2.0
    #: dim class -> (power n, coefficients of P(q) in ascending order); "1" for 1-D, "n" for 2/3-D.
    forms: ClassVar[dict[str, tuple[int, tuple[float, ...]]]] = {}
    sigmas: ClassVar[dict[int, float]] = {}

    def _form(self) -> tuple[int, np.ndarray]:
        n, coef = self.forms["1" if self.dim == 1 else "n"]
        return n, np.asarray(coef, dtype=float)

    def shape(self, q: np.ndarray) -> np.ndarray:
        return self.shape_and_derivative(q)[0]

    def dshape(self, q: np.ndarray) -> np.ndarray:
        return self.shape_and_derivative(q)[1]

    def shape_and_derivative(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = np.asarray(q, dtype=float)
        n, c = self._form()
        t = np.clip(1.0 - 0.5 * q, 0.0, None)
        tn1 = t ** (n - 1)
        P = np.polynomial.polynomial.polyval(q, c)
        dP = np.polynomial.polynomial.polyval(q, np.polynomial.polynomial.polyder(c))
        # d/dq [t^n P] = t^(n-1) (t P' - (n/2) P)
        return tn1 * t * P, tn1 * (t * dP - 0.5 * n * P)

    def normalisation(self, dim: int) -> float:
        """sigma_d of the form used in ``dim`` dimensions (see the module docstring)."""
        return self.sigmas[dim]


@attrs.frozen
class WendlandC2(_Wendland):
    """Wendland C2: ``(1-q/2)^4 (2q + 1)`` in 2-D/3-D, ``(1-q/2)^3 (3q/2 + 1)`` in 1-D."""

    forms: ClassVar[dict[str, tuple[int, tuple[float, ...]]]] = {
        "1": (3, (1.0, 1.5)),
        "n": (4, (1.0, 2.0)),
    }
    sigmas: ClassVar[dict[int, float]] = {1: 5.0 / 8.0, 2: 7.0 / (4.0 * math.pi),
                                          3: 21.0 / (16.0 * math.pi)}


@attrs.frozen
class WendlandC4(_Wendland):
    """Wendland C4: ``(1-q/2)^6 (35q²/12 + 3q + 1)`` in 2-D/3-D, ``(1-q/2)^5 (2q² + 5q/2 + 1)``
    in 1-D."""

    forms: ClassVar[dict[str, tuple[int, tuple[float, ...]]]] = {
        "1": (5, (1.0, 2.5, 2.0)),
        "n": (6, (1.0, 3.0, 35.0 / 12.0)),
    }
    sigmas: ClassVar[dict[int, float]] = {1: 3.0 / 4.0, 2: 9.0 / (4.0 * math.pi),
                                          3: 495.0 / (256.0 * math.pi)}


@attrs.frozen
class WendlandC6(_Wendland):
    """Wendland C6: ``(1-q/2)^8 (4q³ + 25q²/4 + 4q + 1)`` in 2-D/3-D,
    ``(1-q/2)^7 (21q³/8 + 19q²/4 + 7q/2 + 1)`` in 1-D."""

    forms: ClassVar[dict[str, tuple[int, tuple[float, ...]]]] = {
        "1": (7, (1.0, 3.5, 4.75, 2.625)),
        "n": (8, (1.0, 4.0, 6.25, 4.0)),
    }
    sigmas: ClassVar[dict[int, float]] = {1: 55.0 / 64.0, 2: 39.0 / (14.0 * math.pi),
                                          3: 1365.0 / (512.0 * math.pi)}
