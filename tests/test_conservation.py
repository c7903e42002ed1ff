"""Conservation in a doubly periodic box with no body force: mass exact, momentum to round-off."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite import Particles, Simulation, registry
from pysph_lite.boundaries import PeriodicBoundary
from pysph_lite.particles import lattice


def periodic_box(viscosity: str, density: str, eos: str, xsph: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    n, dx = 16, 0.1
    L = n * dx
    x = lattice(dx, (n, n)) + rng.uniform(-0.15, 0.15, (n * n, 2)) * dx
    x %= L
    v = rng.normal(0.0, 0.05, (n * n, 2))
    m = np.full(n * n, 1000.0 * dx * dx) * rng.uniform(0.9, 1.1, n * n)
    p = Particles(x=x, v=v, m=m, rho=np.full(n * n, 1000.0), fluid=np.ones(n * n, bool))
    return Simulation(
        particles=p, kernel=registry.create("kernels", "cubic_spline", dim=2), h=1.3 * dx,
        eos=registry.create("eos", eos, c=1.0, rho0=1000.0),
        density=registry.create("density", density),
        viscosity=registry.create("viscosity", viscosity, mu=5.0),
        boundaries=[PeriodicBoundary(0, 0.0, L), PeriodicBoundary(1, 0.0, L)],
        integrator=registry.create("integrators", "leapfrog"), xsph=xsph,
    )


@pytest.mark.parametrize("viscosity", ["morris", "strain_rate", "strain_rate_corrected"])
@pytest.mark.parametrize("density", ["summation", "continuity"])
@pytest.mark.parametrize("eos", ["isothermal", "tait"])
def test_momentum_and_mass(viscosity, density, eos):
    sim = periodic_box(viscosity, density, eos, xsph=0.3)
    p = sim.particles
    mass0 = p.m.sum()
    mom0 = (p.m[:, None] * p.v).sum(axis=0)
    scale = (p.m[:, None] * np.abs(p.v)).sum()
    sim.run(40 * sim.stability_limits()["dt"])
    mom = (p.m[:, None] * p.v).sum(axis=0)
    # Pairwise antisymmetric forces cancel exactly; what remains is the
    # round-off of summing ~10⁴ terms per step over 40 steps.
    assert np.all(np.abs(mom - mom0) < 1e-12 * scale)
    assert p.m.sum() == mass0 and p.n == 256
    assert np.all((p.x >= 0) & (p.x < 1.6))
    # the flow really changed: the test would notice forces that do nothing
    assert np.abs(p.v - periodic_box(viscosity, density, eos, 0.3).particles.v).max() > 1e-4
