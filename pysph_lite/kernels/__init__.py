"""Smoothing kernels. Add one by subclassing :class:`Kernel` (see its docstring)."""

from .base import Kernel
from .cubic import CubicSpline
from .gaussian import TruncatedGaussian
from .quintic import QuinticSpline
from .wendland import WendlandC2, WendlandC4, WendlandC6

__all__ = ["CubicSpline", "Kernel", "QuinticSpline", "TruncatedGaussian", "WendlandC2",
           "WendlandC4", "WendlandC6"]
