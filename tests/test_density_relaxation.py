"""The relaxation of an integrated density towards summation density: zero on the starting
lattice, the particles' volumes tied to their spacing, a compression left alone, and the
lattice sum it is normalised by."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite import ConfigurationError, Particles, registry
from pysph_lite.density.builtin import ContinuityDensity, SummationDensity
from pysph_lite.density.consistent import ConsistentContinuityDensity
from pysph_lite.neighbours import Box
from pysph_lite.particles import lattice
from pysph_lite.testing import build_evaluation

KERNEL = registry.create("kernels", "wendland_c2", dim=2)
RHO0, N, L, TAU = 1.0, 30, 1.0, 0.2
SPACING = L / N
H = 1.5 * SPACING
S0 = KERNEL.lattice_sum(H, SPACING)


def _lattice(stretch: float, rho: float):
    """A periodic lattice at rest of spacing ``stretch Δ``, particles of mass ``ρ0 Δ²`` at
    density ``rho``."""
    dx = stretch * SPACING
    x = lattice(dx, (N, N))
    p = Particles(x=x, v=np.zeros_like(x), m=np.full(N * N, RHO0 * SPACING**2),
                  rho=np.full(N * N, rho), fluid=np.ones(N * N, bool))
    return build_evaluation(p, KERNEL, H, registry.create("eos", "linear", c=2.0),
                            box=Box(np.zeros(2), np.full(2, stretch * L)))


@pytest.mark.parametrize("name", registry.names("kernels"))
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_lattice_sum_is_the_summation_density_of_a_lattice(name, dim):
    # Σ_b Δ^d W_ab is ρ/ρ0 of summation density on a periodic lattice of particles of mass
    # ρ0 Δ^d (the pipeline's pair loop against the kernel's own sum over the lattice), for
    # every registered kernel, plugins included
    kernel = registry.create("kernels", name, dim=dim)
    n, dx = (12, 1.0 / 12) if dim < 3 else (8, 1.0 / 8)
    h = 1.3 * dx
    if kernel.radius(h) > 0.5:
        pytest.skip(f"{name}: support {kernel.support} h wider than half the periodic box")
    x = lattice(dx, (n,) * dim)
    p = Particles(x=x, v=np.zeros_like(x), m=np.full(len(x), dx**dim), rho=np.ones(len(x)),
                  fluid=np.ones(len(x), bool))
    ctx = build_evaluation(p, kernel, h, registry.create("eos", "linear", c=1.0),
                           box=Box(np.zeros(dim), np.ones(dim)))
    rho = SummationDensity().evaluate(ctx)
    np.testing.assert_allclose(rho, kernel.lattice_sum(h, dx), rtol=1e-12)


def test_lattice_sum_refuses_bad_spacing():
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ConfigurationError, match="spacing"):
            KERNEL.lattice_sum(H, bad)


@pytest.mark.parametrize("scheme", [ContinuityDensity, ConsistentContinuityDensity])
def test_relaxation_is_zero_on_the_starting_lattice(scheme):
    ctx = _lattice(1.0, RHO0)
    rate = scheme(relaxation=TAU, rest_sum=S0).evaluate(ctx)
    assert np.abs(rate).max() < 1e-12 * RHO0 / TAU
    # without the lattice's sum the target is S0 ρ0: the kernel's lattice-sum error
    # (0.5 % for Wendland C2 at h = 1.5 Δ) would become a pressure
    rate = scheme(relaxation=TAU).evaluate(ctx)
    np.testing.assert_allclose(rate, (S0 - 1.0) * RHO0 / TAU, rtol=1e-10)
    assert np.abs(scheme().evaluate(ctx)).max() < 1e-12     # none by default


@pytest.mark.parametrize("stretch", [0.98, 1.03])
def test_relaxation_ties_the_volumes_to_the_spacing(stretch):
    # Particles spread to a spacing 3 % wider (or 2 % closer) with their density still at
    # ρ0, as the drift of docs/open_boundaries.md leaves them: their volumes m/ρ are then
    # Δ² while each fills (stretch Δ)². The rate takes ρ towards the density of that
    # arrangement, ρ0/stretch² up to the lattice-sum error at the new spacing.
    ctx = _lattice(stretch, RHO0)
    rate = ConsistentContinuityDensity(relaxation=TAU, rest_sum=S0).evaluate(ctx)
    target = RHO0 / stretch**2 * KERNEL.lattice_sum(H, stretch * SPACING) / S0
    np.testing.assert_allclose(rate, (target - RHO0) / TAU, rtol=1e-10)
    assert np.all(np.sign(rate) == np.sign(1.0 - stretch))
    # within 0.05 % of the volume's own error (the lattice sum moves by 1.5·10⁻⁴ per 1 %)
    np.testing.assert_allclose(rate, (RHO0 / stretch**2 - RHO0) / TAU, rtol=1e-2)


def test_relaxation_leaves_a_compression_alone():
    # A lattice 1 % closer whose density the flow raised with it (ρ = ρ0/0.99²): ρ and the
    # arrangement's density agree, so the rate is the lattice sum's change only, under 2 %
    # of what the same excess would relax at if the target were ρ0
    stretch = 0.99
    rho = RHO0 / stretch**2
    ctx = _lattice(stretch, rho)
    rate = ConsistentContinuityDensity(relaxation=TAU, rest_sum=S0).evaluate(ctx)
    assert np.abs(rate).max() < 0.02 * (rho - RHO0) / TAU


def test_relaxation_refuses_bad_input_and_fixed_points():
    with pytest.raises(ConfigurationError, match="relaxation"):
        ConsistentContinuityDensity(relaxation=-0.1)
    with pytest.raises(ConfigurationError, match="rest_sum"):
        ContinuityDensity(relaxation=0.1, rest_sum=0.0)
    import pysph_lite as sl
    from pysph_lite.cases.dfg import DFGCylinderCase

    with pytest.raises(ConfigurationError, match=r"density_relaxation = 0.2 needs moving.*"
                                                 r"'eulerian'"):
        DFGCylinderCase(benchmark="2D-1", preset="eulerian", n=10, density_relaxation=0.2)
    kwargs = DFGCylinderCase(benchmark="2D-1", preset="eulerian", n=10).setup()
    kwargs["density"] = ConsistentContinuityDensity(relaxation=0.2, rest_sum=S0)
    with pytest.raises(ConfigurationError, match="needs particles that move"):
        sl.Simulation(**kwargs)
    with pytest.raises(ConfigurationError, match="density 'summation' has none"):
        DFGCylinderCase(benchmark="2D-2", n=10, density="summation", density_relaxation=0.2)
