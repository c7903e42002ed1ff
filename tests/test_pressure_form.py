"""The two forms of the pressure term: eq. (12) and its tensile-instability control."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite import Particles, Simulation, registry
from pysph_lite.boundaries import PeriodicBoundary
from pysph_lite.errors import ConfigurationError
from pysph_lite.particles import lattice
from pysph_lite.pipeline.probe import pair_view

N, DX, RHO0, C = 12, 0.1, 1.0, 1.0
L = N * DX


def box(form: str, rho: np.ndarray | float, p_background: float = 0.0, seed: int = 0,
        density: str = "summation", backend: str = "auto") -> Simulation:
    """A doubly periodic box of disordered particles at rest, no viscosity."""
    rng = np.random.default_rng(seed)
    x = (lattice(DX, (N, N)) + rng.uniform(-0.2, 0.2, (N * N, 2)) * DX) % L
    n = N * N
    p = Particles(x=x, v=np.zeros((n, 2)), m=np.full(n, RHO0 * DX * DX),
                  rho=np.broadcast_to(np.asarray(rho, dtype=float), (n,)).copy(),
                  fluid=np.ones(n, bool))
    return Simulation(
        particles=p, kernel=registry.create("kernels", "cubic_spline", dim=2), h=1.3 * DX,
        eos=registry.create("eos", "linear", c=C, rho0=RHO0, p_background=p_background),
        density=registry.create("density", density),
        boundaries=[PeriodicBoundary(0, 0.0, L), PeriodicBoundary(1, 0.0, L)],
        integrator=registry.create("integrators", "leapfrog"), pressure_form=form,
        backend=backend, density_band=None)


def direct(sim: Simulation) -> np.ndarray:
    """The tensile-control form summed pair by pair in numpy, from the particles' p and ρ."""
    p = sim.particles
    pv = pair_view(p, sim.kernel, sim.h, sim.box)
    i, j = pv.i, pv.j
    grad = pv.F[:, None] * pv.dx.T                              # ∇_i W_ij
    s = p.p[i] / p.rho[i] ** 2 + p.p[j] / p.rho[j] ** 2
    d = (p.p[j] - p.p[i]) / (p.rho[i] * p.rho[j])
    on_i = np.where(p.p[i] < 0, d, s)                           # what particle i sees of j
    on_j = np.where(p.p[j] < 0, -d, s)                          # (p_i - p_j)/(ρ_i ρ_j)
    a = np.zeros_like(p.x)
    np.add.at(a, i, -(p.m[j] * on_i)[:, None] * grad)
    np.add.at(a, j, (p.m[i] * on_j)[:, None] * grad)
    return a


@pytest.mark.parametrize("backend", ["numba", "python"])
def test_tensile_control_is_the_pair_sum_it_states(backend):
    # Summation density on a disordered box scatters ρ about ρ0, so with p_b = 0 the
    # pressures have both signs (checked) and every combination of the switch occurs.
    sim = box("tensile_control", RHO0, backend=backend)
    a = sim.accelerations().dvdt
    p = sim.particles.p
    assert (p < 0).sum() > 20 and (p > 0).sum() > 20
    expected = direct(sim)
    assert np.abs(a - expected).max() < 1e-12 * np.abs(expected).max()


def test_tensile_control_is_eq_12_where_no_pressure_is_negative():
    # A background pressure above c²|ρ - ρ0| keeps every p > 0: the two forms are then the
    # same sum, to the bit.
    sym = box("symmetric", RHO0, p_background=1.0)
    tic = box("tensile_control", RHO0, p_background=1.0)
    a_sym, a_tic = sym.accelerations().dvdt, tic.accelerations().dvdt
    assert np.all(sym.particles.p > 0)
    assert np.abs(a_sym).max() > 0.1
    assert np.array_equal(a_sym, a_tic)


def test_tensile_control_does_not_feel_a_uniform_negative_pressure():
    # Continuity density keeps the uniform initial ρ = 0.99 ρ0 through the evaluation, so
    # p = -0.01 c²ρ0 everywhere. Eq. (12) turns it into forces on a disordered arrangement
    # (pulling particles together); the difference form, which every particle then takes,
    # has none.
    sym = box("symmetric", 0.99 * RHO0, density="continuity")
    tic = box("tensile_control", 0.99 * RHO0, density="continuity")
    a_sym, a_tic = sym.accelerations().dvdt, tic.accelerations().dvdt
    assert np.all(tic.particles.p == pytest.approx(-0.01 * C**2 * RHO0))
    assert np.abs(a_sym).max() > 1e-3
    assert np.abs(a_tic).max() < 1e-12


def test_tensile_control_conserves_momentum_only_while_no_pressure_is_negative():
    # With every p > 0 each pair's forces are equal and opposite; where p < 0 the
    # difference form is not antisymmetric, and the total force is not zero (this is what
    # the docstring of Simulation.pressure_form warns of).
    pos = box("tensile_control", RHO0, p_background=1.0)
    mixed = box("tensile_control", RHO0)
    for sim, zero in ((pos, True), (mixed, False)):
        a = sim.accelerations().dvdt
        total = np.abs((sim.particles.m[:, None] * a).sum(axis=0)).max()
        scale = (sim.particles.m[:, None] * np.abs(a)).sum()
        assert (total < 1e-12 * scale) == zero


def test_the_pressure_form_is_validated():
    with pytest.raises(ConfigurationError,
                       match=r"pressure_form must be one of \('symmetric', 'tensile_control'\), "
                             r"got 'difference'"):
        box("difference", RHO0)
