"""Moment and consistency conditions (eq. 14) for every registered kernel, in 1, 2 and 3-D.

Kernels are taken from the registry, so an installed plugin kernel is checked too.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import integrate

from pysph_lite import registry

KERNELS = registry.names("kernels")
DIMS = (1, 2, 3)
SPHERE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}  # surface of the unit sphere

hs = st.floats(min_value=1e-4, max_value=10.0, allow_nan=False, allow_infinity=False)


def make(name: str, dim: int):
    return registry.create("kernels", name, dim=dim)


def lattice_points(dim: int, spacing: float, reach: float, offset: np.ndarray) -> np.ndarray:
    n = math.ceil(reach / spacing) + 1
    ax = np.arange(-n, n + 1) * spacing
    grid = np.stack(np.meshgrid(*([ax] * dim), indexing="ij"), axis=-1).reshape(-1, dim)
    return grid + offset * spacing


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", DIMS)
@given(h=hs)
def test_normalised(name, dim, h):
    # M0 = ∫ W dV = 1, by adaptive radial quadrature (relative accuracy ~1e-10).
    k = make(name, dim)
    val, _ = integrate.quad(lambda r: k.W(r, h) * SPHERE[dim] * r ** (dim - 1),
                            0.0, k.support * h, limit=200,
                            points=[h * q for q in (0.5, 1.0, 1.5, 2.0, 2.5) if q < k.support])
    assert val == pytest.approx(1.0, abs=1e-8)


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", DIMS)
@given(h=hs, offset=st.lists(st.floats(0, 1), min_size=3, max_size=3))
def test_first_moment_and_gradient_integral_vanish(name, dim, h, offset):
    # M1 = ∫ (x - x') W dx' = 0 and ∫ ∇W dx' = 0, by a fine Riemann sum around an
    # arbitrary point. The midpoint-like sum of a smooth compactly supported
    # integrand converges fast; at spacing h/12 (h/6 in 3-D) the odd moments
    # cancel to round-off only for a symmetric grid, so the shift makes it an
    # honest check; the bound is the sum's discretisation error, far below
    # the moments' natural scale (h for M1, 1/h for ∫∇W).
    k = make(name, dim)
    spacing = h / (12.0 if dim < 3 else 6.0)
    pts = lattice_points(dim, spacing, k.support * h, np.array(offset[:dim]))
    r = np.linalg.norm(pts, axis=1)
    dV = spacing**dim
    m0 = np.sum(k.W(r, h)) * dV
    m1 = np.sum(pts * k.W(r, h)[:, None], axis=0) * dV
    grad = np.sum(k.gradW(pts, h, r), axis=0) * dV
    assert m0 == pytest.approx(1.0, abs=2e-3)
    assert np.all(np.abs(m1) < 2e-3 * h)
    assert np.all(np.abs(grad) < 2e-2 / h)


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", DIMS)
@given(h=hs, q=st.lists(st.floats(0.0, 5.0), min_size=1, max_size=50))
def test_non_negative_and_compact(name, dim, h, q):
    k = make(name, dim)
    r = np.asarray(q) * h
    W = k.W(r, h)
    assert np.all(W >= 0)
    outside = r >= k.support * h
    assert np.all(W[outside] == 0)
    assert np.all(k.dWdr(r, h)[outside] == 0)
    # at the support radius itself
    assert k.W(k.support * h, h) == 0 and k.dWdr(k.support * h, h) == 0


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", DIMS)
@given(h=hs, q=st.floats(0.05, 0.97))
def test_gradient_matches_finite_difference(name, dim, h, q):
    k = make(name, dim)
    r = q * k.support * h
    eps = 1e-6 * h
    fd = (k.W(r + eps, h) - k.W(r - eps, h)) / (2 * eps)
    scale = k.sigma / h ** (dim + 1)  # natural size of dW/dr
    assert float(k.dWdr(r, h)) == pytest.approx(float(fd), abs=1e-5 * scale)
    # gradient vector = (x/r) dW/dr, and zero at r = 0
    direction = np.zeros(dim)
    direction[0] = 1.0
    g = k.gradW(direction * r, h)
    assert g[0] == pytest.approx(float(k.dWdr(r, h)))
    assert np.all(k.gradW(np.zeros(dim), h) == 0)


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", DIMS)
@given(h=hs, q=st.lists(st.floats(0.0, 4.0), min_size=1, max_size=20))
def test_scaling_with_h(name, dim, h, q):
    # W(r, h) = h^-d W(r/h, 1)
    k = make(name, dim)
    r = np.asarray(q) * h
    np.testing.assert_allclose(k.W(r, h), h ** (-dim) * k.W(r / h, 1.0), rtol=1e-12, atol=0)


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", DIMS)
@given(reach=st.floats(4.0, 6.0), offset=st.lists(st.floats(0, 1), min_size=3, max_size=3))
def test_partition_of_unity_on_lattice(name, dim, reach, offset):
    # Σ_b (m_b/ρ_b) W_ab ≈ 1 at any point of a uniform lattice away from boundaries.
    # By Poisson summation the error is the kernel's Fourier transform at the
    # lattice wavenumbers. The support radius spans 4-6 spacings (h/Δ in [2, 3]
    # for support 2h, [4/3, 2] for support 3h): the error is below 3e-4 for the
    # cubic B-spline in 1-3D and smaller for the smoother kernels, so 5e-3
    # leaves room for rougher plugin kernels while a wrong constant (>= 1e-2) fails.
    k = make(name, dim)
    spacing = 1.0
    h = reach / k.support * spacing
    pts = lattice_points(dim, spacing, k.support * h, np.array(offset[:dim]))
    r = np.linalg.norm(pts, axis=1)
    assert np.sum(k.W(r, h)) * spacing**dim == pytest.approx(1.0, abs=5e-3)


@pytest.mark.parametrize("name", KERNELS)
def test_bad_dimension_and_h_are_refused(name):
    from pysph_lite.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="dim"):
        make(name, 4)
    with pytest.raises(ConfigurationError, match="h must be"):
        make(name, 2).W(0.1, -1.0)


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
