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


def make(name: str, dim: int):
    return registry.create("kernels", name, dim=dim)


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


@pytest.mark.parametrize("name", ["wendland_c2", "wendland_c4", "wendland_c6"])
@pytest.mark.parametrize("dim", DIMS)
def test_wendland_kernels_are_positive_definite(name, dim):
    # Wendland's functions have a non-negative Fourier transform in the dimension
    # they are built for (the 1-D forms use a lower-degree polynomial), which is
    # what spares them the pairing instability. Transform by radial quadrature;
    # 1e-9 of the k = 0 value is far above the quadrature error, far below the
    # negative lobes of a kernel that is not positive definite (cubic B-spline:
    # about -1e-3 in 2-D).
    from scipy.special import j0

    k = make(name, dim)
    radial = {1: lambda q, w: 2.0 * np.cos(w * q),
              2: lambda q, w: 2.0 * math.pi * q * j0(w * q),
              3: lambda q, w: 4.0 * math.pi * q * q * np.sinc(w * q / math.pi)}[dim]

    def transform(w):
        val, _ = integrate.quad(lambda q: k.W(q, 1.0) * radial(q, w), 0.0, 2.0, limit=400,
                                epsabs=1e-13)
        return val

    assert transform(0.0) == pytest.approx(1.0, abs=1e-10)
    values = np.array([transform(w) for w in np.linspace(0.5, 40.0, 80)])
    assert values.min() > -1e-9, values.min()


def test_wendland_one_dimensional_forms_differ():
    # In 1-D the Wendland C2 function is (1-s)^3 (3s+1), not the 2-D/3-D (1-s)^4 (4s+1).
    from pysph_lite.kernels import WendlandC2

    q = np.array([0.5, 1.0, 1.5])
    s = q / 2
    np.testing.assert_allclose(WendlandC2(dim=1).shape(q), (1 - s) ** 3 * (3 * s + 1))
    np.testing.assert_allclose(WendlandC2(dim=2).shape(q), (1 - s) ** 4 * (4 * s + 1))
    np.testing.assert_allclose(WendlandC2(dim=3).shape(q), (1 - s) ** 4 * (4 * s + 1))


def test_cubic_spline_is_not_positive_definite():
    # The contrast that makes the Wendland test meaningful: the 2-D transform of
    # the cubic B-spline has negative lobes.
    from scipy.special import j0

    k = make("cubic_spline", 2)
    vals = [integrate.quad(lambda q, w=w: k.W(q, 1.0) * 2 * math.pi * q * j0(w * q), 0, 2,
                           limit=400)[0] for w in np.linspace(0.5, 40, 80)]
    assert min(vals) < -1e-5
