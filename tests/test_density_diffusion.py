"""The density diffusion of δ-SPH: the Laplacian of a density wave, nothing for a uniform
density, and the fluid's volume kept next to virtual particles."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite import ConfigurationError, Particles, registry
from pysph_lite.density.builtin import ContinuityDensity
from pysph_lite.density.consistent import ConsistentContinuityDensity
from pysph_lite.neighbours import Box
from pysph_lite.particles import lattice
from pysph_lite.testing import build_evaluation

KERNEL = registry.create("kernels", "wendland_c2", dim=2)


def _wave(eps: float, n: int = 40, fluid: np.ndarray | None = None):
    """``ρ = 1 + eps sin(k x)`` on a periodic lattice of the unit square, at rest."""
    L = 1.0
    dx, k = L / n, 2 * np.pi / L
    x = lattice(dx, (n, n))
    rho = 1.0 + eps * np.sin(k * x[:, 0])
    p = Particles(x=x, v=np.zeros_like(x), m=np.full(n * n, dx * dx), rho=rho,
                  fluid=np.ones(n * n, bool) if fluid is None else fluid)
    ctx = build_evaluation(p, KERNEL, 1.5 * dx, registry.create("eos", "linear", c=2.0),
                           box=Box(np.zeros(2), np.full(2, L)))
    return p, ctx, k, dx


@pytest.mark.parametrize("scheme", [ContinuityDensity, ConsistentContinuityDensity])
def test_diffusion_is_the_laplacian_of_the_density(scheme):
    # At rest the continuity part is zero, so dρ/dt = δ h c ∇²ρ = -δ h c k² eps sin(k x).
    # The pair sum is Brookshaw's Laplacian: second order, 0.5 % off at k Δ = 2π/40
    # (Wendland C2, h = 1.5 Δ); 2 % allowed.
    delta, eps = 0.1, 1e-3
    p, ctx, k, dx = _wave(eps)
    rate = scheme(diffusion=delta).evaluate(ctx)
    exact = -delta * 1.5 * dx * 2.0 * k**2 * eps * np.sin(k * p.x[:, 0])
    assert np.abs(rate - exact).max() < 0.02 * np.abs(exact).max()
    assert np.abs(scheme().evaluate(ctx)).max() < 1e-12     # no diffusion by default


def test_diffusion_leaves_a_uniform_density_and_keeps_the_fluids_volume():
    p, ctx, _, _ = _wave(0.0)
    assert np.abs(ContinuityDensity(diffusion=0.1).evaluate(ctx)).max() < 1e-12
    # a third of the particles virtual (a wall, a buffer) at a different density: no flux
    # between them and the fluid, so the fluid's Σ V dρ/dt is zero and the fluid next to
    # them is not drained
    fluid = p.x[:, 0] < 0.66
    q, ctx, _, _ = _wave(1e-3, fluid=fluid)
    q.rho[~fluid] = 0.99
    rate = ContinuityDensity(diffusion=0.1).evaluate(ctx)
    V = q.m / q.rho
    assert abs(np.sum(V[fluid] * rate[fluid])) < 1e-12 * np.abs(V * rate).sum()


def test_diffusion_refuses_bad_input():
    with pytest.raises(ConfigurationError, match="diffusion"):
        ContinuityDensity(diffusion=-0.1)
