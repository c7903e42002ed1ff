"""Every registered kernel against its contract (eq. 14), in 1, 2 and 3-D, by the conformance kit.

Kernels are taken from the registry, so an installed plugin kernel is checked
too. :mod:`pysph_lite.testing.kernels` lists the conditions and their
tolerances: normalisation to 1e-8 by quadrature, the moments up to the
declared consistency order, compact support, symmetry, the gradient against
finite differences, h-scaling and the lattice partition of unity.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from pysph_lite import registry
from pysph_lite.testing import KERNEL_CHECKS, check_kernel

KERNELS = registry.names("kernels")
DIMS = (1, 2, 3)
SPHERE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}  # surface of the unit sphere


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("check", [c for c in KERNEL_CHECKS if c != "input"])
def test_kernel_contract(name, check):
    check_kernel(name, checks=[check])


@pytest.mark.parametrize("name", KERNELS)
def test_bad_dimension_and_h_are_refused(name):
    check_kernel(name, checks=["input"])


def test_incomplete_kernel_cannot_be_instantiated():
    from pysph_lite.kernels import Kernel

    class OnlyShape(Kernel):
        support = 1.0

        def shape(self, q):
            return np.clip(1 - q, 0, None)

    with pytest.raises(TypeError):
        OnlyShape(dim=1)


def test_subclass_needs_only_four_things():
    # A user's kernel: shape, derivative, support, normalisation -- the base does the rest.
    from pysph_lite.kernels import Kernel

    class Bump(Kernel):
        support = 1.0

        def shape(self, q):
            return np.clip(1 - q * q, 0, None) ** 3

        def dshape(self, q):
            return -6 * q * np.clip(1 - q * q, 0, None) ** 2

        def normalisation(self, dim):
            # 1 / ∫ (1 - |y|²)³ d^d y over the unit ball
            return {1: 35 / 32, 2: 4 / math.pi, 3: 315 / (64 * math.pi)}[dim]

    for dim in DIMS:
        k = Bump(dim=dim)
        val, _ = integrate.quad(lambda r, k=k, dim=dim: k.W(r, 0.3) * SPHERE[dim] * r ** (dim - 1),
                                0, 0.3)
        assert val == pytest.approx(1.0, abs=1e-10)
        assert np.allclose(k.gradW(np.full((1, dim), 0.05), 0.3)[0],
                           k.dWdr(0.05 * math.sqrt(dim), 0.3) / math.sqrt(dim))
    # ... and it passes the whole contract.
    check_kernel(Bump, max_examples=10)
