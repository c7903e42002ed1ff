"""Consistent operators: quadratic-exact gradient and Laplacian, and what they buy."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.least_squares import fit_gradient, fit_laplacian

L, NU, F = 1e-3, 1e-6, 2e-4


def jittered(case, amplitude, seed=2):
    """A built simulation with fluid particles moved randomly by up to ``amplitude`` Δ."""
    sim = case.build()
    p = sim.particles
    rng = np.random.default_rng(seed)
    p.x[p.fluid] += rng.uniform(-amplitude, amplitude, (p.n_fluid, 2)) * case.spacing
    p.x[:, 0] %= case.length
    return sim


def sheared(case, seed=0):
    """Every fluid row slid along x by a random fraction of the spacing (a sheared lattice)."""
    sim = case.build()
    p = sim.particles
    rng = np.random.default_rng(seed)
    rows = np.round(p.x[:, 1] / case.spacing, 6)
    for y in np.unique(rows[p.fluid]):
        sel = p.fluid & (rows == y)
        p.x[sel, 0] = (p.x[sel, 0] + rng.uniform(0, case.spacing)) % case.length
    return sim


def test_fit_is_exact_for_quadratic_fields_on_disordered_particles():
    # Weighted least squares with all monomials of degree <= 2 reproduces any quadratic:
    # the gradient and Laplacian must match to round-off (1e-9 relative allows for
    # the conditioning of the 5 x 5 moment matrices).
    case = PoiseuilleCase()
    sim = jittered(case, 0.3)
    p = sim.particles
    sim.accelerations()
    ctx = sim.last_evaluation
    rng = np.random.default_rng(4)
    c = rng.normal(size=(6, 2))
    X, Y = p.x[:, 0] / L, p.x[:, 1] / L
    p.v[:] = np.stack([c[0, k] + c[1, k] * X + c[2, k] * Y + c[3, k] * Y * Y
                       + c[4, k] * X * Y + c[5, k] * X * X for k in range(2)], 1)
    G = fit_gradient(ctx, p.v)
    lap = fit_laplacian(ctx, p.v)
    # fluid particles whose neighbourhood does not cross the periodic seam (the test
    # field is not periodic)
    reach = sim.kernel.radius(sim.h)
    inner = p.fluid & (p.x[:, 0] > reach) & (p.x[:, 0] < case.length - reach)
    gx = np.stack([c[1, k] + c[4, k] * Y + 2 * c[5, k] * X for k in range(2)], 1) / L
    gy = np.stack([c[2, k] + 2 * c[3, k] * Y + c[4, k] * X for k in range(2)], 1) / L
    scale = np.abs(c).max() / L
    np.testing.assert_allclose(G[inner, 0], gx[inner], atol=1e-9 * scale)
    np.testing.assert_allclose(G[inner, 1], gy[inner], atol=1e-9 * scale)
    exact_lap = 2 * (c[3] + c[5]) / L**2
    np.testing.assert_allclose(lap[inner], np.broadcast_to(exact_lap, lap[inner].shape),
                               atol=1e-9 * np.abs(exact_lap).max())
    # a cubic is not reproduced: the test can tell an exact operator from a wrong one
    p.v[:, 0] = (Y - 0.5) ** 3
    sim.accelerations()
    lap3 = fit_laplacian(sim.last_evaluation, p.v)[inner, 0]
    assert np.abs(lap3 - 6 * (Y[inner] - 0.5) / L**2).max() > 1e-6 / L**2


@pytest.mark.parametrize("shear_seed", [0, 1])
def test_steady_poiseuille_is_an_exact_equilibrium_on_a_sheared_lattice(shear_seed):
    # Rows of particles slide past each other in any shear flow. With the default
    # preset the exact steady profile must still give zero acceleration (to round-off,
    # 1e-10 F), and the density must not change; with Morris's operator and summation
    # density the first moment of the kernel no longer cancels and the residual is
    # of order 1e-3 F (measured 4e-3 to 1e-2 F).
    for preset, bound, expect_exact in (("default", 1e-10, True), ("morris", 1e-3, False)):
        case = PoiseuilleCase(preset=preset)
        sim = sheared(case, shear_seed)
        p = sim.particles
        fl = p.fluid
        p.v[fl, 0] = F / (2 * NU) * p.x[fl, 1] * (L - p.x[fl, 1])
        rates = sim.accelerations()
        residual = np.abs(rates.dvdt[fl]).max() / F
        if expect_exact:
            assert residual < bound, residual
            assert np.abs(rates.drhodt[fl]).max() < 1e-12 * case.rho0 * NU / L**2
        else:
            assert residual > bound, residual


def test_plain_continuity_density_changes_on_a_sheared_lattice():
    # The contrast for the consistent divergence: Σ m v_ab·∇W is the time derivative
    # of summation density and is not zero when rows slide.
    case = PoiseuilleCase(density="continuity")
    sim = sheared(case)
    p = sim.particles
    fl = p.fluid
    p.v[fl, 0] = F / (2 * NU) * p.x[fl, 1] * (L - p.x[fl, 1])
    drho = sim.accelerations().drhodt
    assert np.abs(drho[fl]).max() > 1e-9 * case.rho0 * (case.v0 / case.spacing)
