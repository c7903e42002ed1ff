"""The :class:`Kernel` abstraction: a radially symmetric smoothing function W(r, h).

Contract
--------
A kernel is defined by a dimensionless shape ``f(q)`` of ``q = r/h`` that
vanishes for ``q >= support``, its derivative ``f'(q)``, and a normalisation
``sigma_d`` per dimension ``d`` chosen so that ``∫ W dV = 1`` (eq. 14, M0):

    W(r, h) = sigma_d / h**d * f(r / h)            [1/m**d]
    dW/dr   = sigma_d / h**(d+1) * f'(r / h)       [1/m**(d+1)]
    ∇_a W_ab = (x_a - x_b) / r_ab * dW/dr          [1/m**(d+1)]   (eq. 10)

A subclass implements :attr:`support`, :meth:`normalisation` and the shape
as one static method::

    @staticmethod
    def scalar(q):
        return f(q), f'(q)        # one float q >= 0, plain arithmetic

``scalar`` is what the compiled pair loops call (numba compiles it; use
``max``/``min``/``math`` rather than numpy), and the array methods here
(:meth:`shape`, :meth:`W`, :meth:`gradW`, ...) run it over arrays through a
compiled loop, so the values a user checks are the values the simulation
uses. A kernel whose shape depends on the dimension (Wendland's) overrides
:meth:`scalar_function` instead. A kernel written only with numpy array
methods (``shape`` and ``dshape``) still works: the pipeline then evaluates
it outside the compiled loops, slower, and says so.

This base class scales with ``h``, builds gradient vectors, guards
``r -> 0`` (where the gradient of a smooth radial kernel is zero) and
enforces the support: ``W`` and ``dW/dr`` are exactly zero for
``r >= support * h``, whatever the shape returns there (so ``q = r/h``
rounding just below the support changes nothing).

``consistency_order`` declares the highest moment order ``n`` for which the
continuous moments ``M_1 .. M_n`` of eq. (14) vanish. A non-negative symmetric
kernel has order 1 (M1 = 0 by symmetry, M2 > 0).
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, ClassVar

import attrs
import numpy as np

from ..errors import ConfigurationError
from ..validators import one_of

_APPLY: dict[Any, Callable[..., None]] = {}


def _compiled_apply(fn: Callable[[float], tuple[float, float]]) -> Callable[..., None]:
    """``apply(q, f, df)`` over arrays for the scalar shape ``fn`` (compiled once, cached)."""
    key = getattr(fn, "py_func", fn)
    apply = _APPLY.get(key)
    if apply is None:
        from ..pipeline import codegen, loops

        apply = codegen.load(loops.kernel_source("numba"), {"shape": fn}, tag="kernel").apply
        _APPLY[key] = apply
    return apply


@attrs.frozen
class Kernel(ABC):
    """Radially symmetric smoothing kernel with compact support, in 1, 2 or 3 dimensions.

    Parameters
    ----------
    dim:
        Number of space dimensions (1, 2 or 3).
    """

    dim: int = attrs.field(default=2, validator=one_of((1, 2, 3)))

    #: Declared consistency order (see module docstring).
    consistency_order: ClassVar[int] = 1
    #: Registry group (see :mod:`pysph_lite.registry`).
    group: ClassVar[str] = "kernels"

    def __attrs_post_init__(self) -> None:
        cls = type(self)
        if self.scalar_function() is None and (cls.shape is Kernel.shape
                                               or cls.dshape is Kernel.dshape):
            raise ConfigurationError(
                f"{cls.__name__} defines no shape: implement the static method scalar(q) -> "
                "(f, f') (or the numpy methods shape(q) and dshape(q))")

    @property
    @abstractmethod
    def support(self) -> float:
        """Support radius in units of h: W = 0 for r >= support * h."""

    @abstractmethod
    def normalisation(self, dim: int) -> float:
        """sigma_d such that ``sigma_d * ∫ f(|y|) d^d y = 1`` (y dimensionless)."""

    @staticmethod
    def scalar(q: float) -> tuple[float, float]:
        """``(f(q), f'(q))`` for one ``q >= 0`` in plain arithmetic (see the module docstring)."""
        raise NotImplementedError

    def scalar_function(self) -> Callable[[float], tuple[float, float]] | None:
        """The kernel's scalar shape ``q -> (f, f')`` (None: it has none)."""
        fn = type(self).scalar
        return None if fn is Kernel.scalar else fn

    def compiled_shape(self) -> Callable[[float], tuple[float, float]] | None:
        """The function the compiled loops call: the scalar shape, unless a subclass
        redefines the shape with numpy methods (which then take precedence); None then."""
        return None if _numpy_shape_wins(type(self)) else self.scalar_function()

    @classmethod
    def execution(cls) -> str:
        """Where the kernel is evaluated: ``"compiled"`` or ``"numpy"`` (no scalar shape)."""
        has_scalar = (cls.scalar is not Kernel.scalar
                      or cls.scalar_function is not Kernel.scalar_function)
        if has_scalar and not _numpy_shape_wins(cls):
            return "compiled"
        return "numpy (outside the compiled loops: define scalar(q) to compile it)"

    # ---- array evaluation ---------------------------------------------------------------
    def _scalar_arrays(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        fn = self.scalar_function()
        if fn is None:
            raise NotImplementedError(f"{type(self).__name__} has no scalar shape")
        q = np.asarray(q, dtype=float)
        flat = np.ascontiguousarray(q.reshape(-1))
        f = np.empty_like(flat)
        df = np.empty_like(flat)
        _compiled_apply(fn)(flat, f, df)
        return f.reshape(q.shape), df.reshape(q.shape)

    def shape_and_derivative(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f(q) and f'(q) over an array (the compiled scalar shape, or ``shape`` and
        ``dshape`` where a subclass defines them)."""
        if _numpy_shape_wins(type(self)):
            return self.shape(q), self.dshape(q)
        return self._scalar_arrays(q)

    def shape(self, q: np.ndarray) -> np.ndarray:
        """Dimensionless shape f(q), q = r/h >= 0; zero for q >= support."""
        return self._scalar_arrays(q)[0]

    def dshape(self, q: np.ndarray) -> np.ndarray:
        """Derivative df/dq; zero for q >= support."""
        return self._scalar_arrays(q)[1]

    # ---- provided by the base class -------------------------------------------------
    @property
    def sigma(self) -> float:
        """Normalisation constant for this kernel's dimension."""
        return self.normalisation(self.dim)

    def radius(self, h: float) -> float:
        """Support radius in metres for smoothing length ``h``."""
        _check_h(h)
        return self.support * h

    def W(self, r: np.ndarray | float, h: float) -> np.ndarray:
        """Kernel value W(r, h) in 1/m**d; exactly 0 for ``r >= support * h``."""
        _check_h(h)
        r = np.asarray(r, dtype=float)
        w = self.sigma / h**self.dim * self.shape(r / h)
        return np.where(r >= self.support * h, 0.0, w)

    def dWdr(self, r: np.ndarray | float, h: float) -> np.ndarray:
        """Radial derivative dW/dr in 1/m**(d+1); exactly 0 for ``r >= support * h``."""
        _check_h(h)
        r = np.asarray(r, dtype=float)
        dw = self.sigma / h ** (self.dim + 1) * self.dshape(r / h)
        return np.where(r >= self.support * h, 0.0, dw)

    def evaluate(self, r: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """(W, dW/dr) at distances ``r`` (m) in one call; both zero for r >= support·h."""
        _check_h(h)
        r = np.asarray(r, dtype=float)
        f, df = self.shape_and_derivative(r / h)
        s = self.sigma / h**self.dim
        outside = r >= self.support * h
        W = np.where(outside, 0.0, s * f)
        dW = np.where(outside, 0.0, (s / h) * df)
        return W, dW

    def lattice_sum(self, h: float, spacing: float) -> float:
        """``Σ_b Δ^d W(x_b, h)`` over the cubic lattice of spacing ``Δ`` (m) through the
        origin, the origin included: the kernel sum ``Σ_b V_b W_ab`` of a particle on that
        lattice, 1 up to the kernel's lattice-sum error (dimensionless)."""
        _check_h(h)
        if not (math.isfinite(spacing) and spacing > 0):
            raise ConfigurationError(f"lattice spacing must be a positive number (m), "
                                     f"got {spacing!r}")
        n = math.ceil(self.support * h / spacing)
        axis = np.arange(-n, n + 1) * spacing
        grid = np.meshgrid(*([axis] * self.dim), indexing="ij")
        r = np.sqrt(sum(g * g for g in grid))
        return float(spacing**self.dim * np.sum(self.W(r, h)))

    def gradW(self, dx: np.ndarray, h: float, r: np.ndarray | None = None) -> np.ndarray:
        """Gradient ∇_a W(x_a - x_b) for separation vectors ``dx = x_a - x_b`` of shape (..., d)."""
        dx = np.asarray(dx, dtype=float)
        if dx.shape[-1] != self.dim:
            raise ConfigurationError(
                f"separation vectors have {dx.shape[-1]} components but the kernel is {self.dim}-D"
            )
        if r is None:
            r = np.sqrt(np.einsum("...k,...k->...", dx, dx))
        return dx * radial_to_vector(self.dWdr(r, h), r)[..., None]


_SCALAR = ("scalar", "scalar_function")
_NUMPY = ("shape", "dshape", "shape_and_derivative")


@functools.lru_cache(maxsize=256)
def _numpy_shape_wins(cls: type) -> bool:
    """True if the most derived definition of the shape in ``cls``'s hierarchy is a numpy
    one (``shape``/``dshape``), e.g. a subclass of the cubic spline that changes its shape."""
    for klass in cls.__mro__:
        if klass is Kernel:
            return False
        names = vars(klass)
        if any(n in names for n in _NUMPY):
            return True
        if any(n in names for n in _SCALAR):
            return False
    return False


def radial_to_vector(dWdr: np.ndarray, r: np.ndarray) -> np.ndarray:
    """dW/dr / r with the r -> 0 limit taken as 0 (the gradient of a smooth radial kernel)."""
    r = np.asarray(r, dtype=float)
    out = np.zeros_like(r)
    np.divide(dWdr, r, out=out, where=r > 0)
    return out


def _check_h(h: float) -> None:
    if not (isinstance(h, (int, float, np.floating)) and math.isfinite(h) and h > 0):
        raise ConfigurationError(f"smoothing length h must be a finite number > 0 (m), got {h!r}")
