"""Smoothing kernels. Add one by subclassing :class:`Kernel` (see its docstring)."""

from .base import Kernel
from .cubic import CubicSpline

__all__ = ["CubicSpline", "Kernel"]
