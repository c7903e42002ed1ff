"""Lucy's quartic kernel and a fourth-order kernel, as a pysph_lite plugin."""

from .kernels import Lucy, SuperBump

__all__ = ["Lucy", "SuperBump"]
