"""Particle shifting: it orders a disordered set, leaves a lattice alone, is registered,
is optional, and conserves momentum exactly when it does not correct the fields."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite import ConfigurationError, Particles, Simulation, registry
from pysph_lite.boundaries import PeriodicBoundary
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.cli import plugins_table
from pysph_lite.neighbours import Box
from pysph_lite.particles import lattice
from pysph_lite.shifting import FickianShifting, ParticleShifting, disorder
from pysph_lite.shifting.base import directional_derivative
from pysph_lite.viscosity.builtin import velocity_gradient

N, L = 20, 1.0
DX = L / N
BOX = Box(np.zeros(2), np.array([L, L]))


def box_sim(x, v, *, shifting=None, c=1e-6, viscosity=None, dt=None, density="summation"):
    n = len(x)
    p = Particles(x=x, v=v, m=np.full(n, DX * DX), rho=np.ones(n), fluid=np.ones(n, bool))
    return Simulation(
        particles=p, kernel=registry.create("kernels", "cubic_spline", dim=2), h=1.3 * DX,
        eos=registry.create("eos", "linear", c=c, rho0=1.0),
        density=registry.create("density", density),
        viscosity=viscosity,
        boundaries=[PeriodicBoundary(0, 0.0, L), PeriodicBoundary(1, 0.0, L)],
        integrator=registry.create("integrators", "leapfrog"), dt=dt, shifting=shifting)


def perturbed_lattice(amplitude=0.3, seed=3):
    rng = np.random.default_rng(seed)
    return np.mod(lattice(DX, (N, N)) + rng.uniform(-amplitude, amplitude, (N * N, 2)) * DX, L)


def test_registered_and_listed():
    assert registry.get("shifting", "fickian") is FickianShifting
    assert issubclass(FickianShifting, ParticleShifting)
    table = plugins_table()
    assert "[pysph_lite.shifting]" in table and "fickian" in table


def test_disorder_measure():
    assert disorder(lattice(DX, (N, N)), BOX) < 1e-12
    rng = np.random.default_rng(0)
    # Poisson points in 2-D: nearest-neighbour distance is Rayleigh-distributed, CV = 0.52.
    assert disorder(rng.uniform(0, L, (4000, 2)), BOX) == pytest.approx(0.523, abs=0.03)
    assert 0.05 < disorder(perturbed_lattice(), BOX) < 0.3
    with pytest.raises(ConfigurationError, match="shape"):
        disorder(np.zeros((1, 2)))


def test_disordered_lattice_becomes_ordered():
    """A lattice jittered by ±0.3 Δx relaxes once the shift has carried particles 5 Δx.

    Tiny sound speed and zero velocity: pressure forces (~c²) are negligible and the
    fluid is at rest, so only the shift moves particles. Fickian shifting is diffusion
    with D = A h U; over a time t it damps a perturbation of wavenumber κ by
    exp(-D κ² t). For the longest mode of the box, κ = 2π/L, with A = 4, h = 1.3 Δx,
    U t = 5 Δx and Δx = L/20 that is exp(-2.6) = 0.07, shorter modes far more: the
    disorder must fall well below a quarter of its initial value.
    """
    x = perturbed_lattice()
    before = disorder(x, BOX)
    still = box_sim(x.copy(), np.zeros_like(x), dt=0.05 * DX)
    moved = box_sim(x.copy(), np.zeros_like(x), dt=0.05 * DX,
                    shifting=FickianShifting(speed=1.0))
    t_end = 5 * DX / 1.0
    still.run(t_end)
    moved.run(t_end)
    # Without shifting nothing happens (the test would notice a shift that does nothing) ...
    assert disorder(still.particles.x, BOX) == pytest.approx(before, rel=1e-6)
    # ... with it the set orders; the fluid stays at rest ((δu·∇)v = 0 for v = 0).
    assert disorder(moved.particles.x, BOX) < 0.25 * before
    assert np.abs(moved.particles.v).max() < 1e-9


def test_lattice_is_left_alone():
    """On a perfect periodic lattice the concentration gradient vanishes by symmetry."""
    x = lattice(DX, (N, N))
    rng = np.random.default_rng(1)
    sim = box_sim(x, rng.normal(0.0, 1.0, x.shape), shifting=FickianShifting())
    sim.accelerations()
    du = sim.shifting.velocity(sim.last_evaluation)
    U = np.linalg.norm(sim.particles.v, axis=1).max()
    assert np.abs(du).max() < 1e-12 * U


def test_shift_velocity_is_capped():
    x = perturbed_lattice(amplitude=0.45)
    rng = np.random.default_rng(2)
    sim = box_sim(x, rng.normal(0.0, 1.0, x.shape))
    sim.accelerations()
    ctx = sim.last_evaluation
    U = np.linalg.norm(sim.particles.v, axis=1).max()
    uncapped = FickianShifting(limit=1e6).velocity(ctx)
    capped = FickianShifting(limit=0.05).velocity(ctx)
    speed = np.linalg.norm(capped, axis=1)
    assert np.linalg.norm(uncapped, axis=1).max() > 0.05 * U  # the cap is active
    assert speed.max() <= 0.05 * U * (1 + 1e-12)
    # capping shortens the shift but keeps its direction
    keep = speed > 0
    cos = np.einsum("ij,ij->i", capped[keep], uncapped[keep]) / (
        speed[keep] * np.linalg.norm(uncapped[keep], axis=1))
    assert np.all(cos > 1 - 1e-12)


def test_directional_derivative_matches_gradient():
    """(δu·∇)v formed directly equals δu contracted with the full SPH velocity gradient."""
    x = perturbed_lattice()
    rng = np.random.default_rng(4)
    sim = box_sim(x, rng.normal(0.0, 1.0, x.shape))
    sim.accelerations()
    ctx = sim.last_evaluation
    du = rng.normal(0.0, 1.0, x.shape)
    G = velocity_gradient(ctx)
    expected = np.einsum("ak,akl->al", du, G)
    got, _ = directional_derivative(ctx, du)
    assert np.allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("density", ["summation", "continuity"])
def test_momentum_exact_without_correction(density):
    """Shifting that moves positions only leaves every pairwise-antisymmetric force intact."""
    rng = np.random.default_rng(5)
    x = perturbed_lattice(amplitude=0.15)
    v = rng.normal(0.0, 0.05, x.shape)
    sim = box_sim(x, v, c=1.0, density=density,
                  viscosity=registry.create("viscosity", "morris", mu=5e-3),
                  shifting=FickianShifting(correct=False))
    p = sim.particles
    mom0 = (p.m[:, None] * p.v).sum(axis=0)
    scale = (p.m[:, None] * np.abs(p.v)).sum()
    x0 = p.x.copy()
    sim.run(40 * sim.stability_limits()["dt"])
    mom = (p.m[:, None] * p.v).sum(axis=0)
    # round-off of ~10⁴ pair terms per step over 40 steps, as in test_conservation.py
    assert np.all(np.abs(mom - mom0) < 1e-12 * scale)
    assert np.abs(p.x - x0).max() > 1e-4 * DX


def test_optional_and_validated():
    # The Poiseuille presets do not shift.
    for preset in ("default", "seed"):
        assert PoiseuilleCase(preset=preset, ny=11, nx=11).build().shifting is None
    x = lattice(DX, (N, N))
    with pytest.raises(ConfigurationError, match=r"Simulation\.shifting must be a"):
        box_sim(x, np.zeros_like(x), shifting="fickian")
    with pytest.raises(ConfigurationError, match=r"FickianShifting\.coefficient must be"):
        FickianShifting(coefficient=-1.0)
    with pytest.raises(ConfigurationError, match=r"FickianShifting\.speed must be"):
        FickianShifting(speed=0.0)
    with pytest.raises(ConfigurationError, match=r"FickianShifting\.correct must be True"):
        FickianShifting(correct="yes")


def test_volume_density_rate_is_the_rate_of_summation_density():
    """With ``density_rate="volume"`` the shift adds to dρ/dt what summation density's
    rate is for particles moving with δu: on a lattice (ρ uniform, so ρ_a V_b = m_b) the
    two are the same sum, compared here with a central difference of summation density
    under the motion ``x ± δu τ`` (error O(τ²)). ``"field"`` adds ``(δu·∇)ρ``, zero for
    the uniform ρ."""
    from pysph_lite.pipeline.probe import run_terms
    from pysph_lite.pipeline.terms import Term
    from pysph_lite.shifting.base import correction_pair, volume_pair

    x = lattice(DX, (N, N))
    k = 2.0 * np.pi / L
    du = 0.1 * np.column_stack([np.sin(k * x[:, 0]) * np.cos(k * x[:, 1]),
                                np.cos(2 * k * x[:, 0] + 0.3)])
    sim = box_sim(x, np.zeros_like(x))
    sim.accelerations()
    ctx = sim.last_evaluation
    shift = {"shift": ("n", "d")}
    got = run_terms(ctx, [Term("volume", "force", pair=volume_pair, fields=shift)],
                    integrated=True, fields={"shift": du})["drho"]
    tau = 1e-4 * DX / np.abs(du).max()

    def summation(positions):
        moved = box_sim(np.mod(positions, L), np.zeros_like(x))
        moved.accelerations()
        return moved.particles.rho.copy()

    expected = (summation(x + tau * du) - summation(x - tau * du)) / (2 * tau)
    scale = np.abs(expected).max()
    assert scale > 1e-2 * k * 0.1            # the motion does change the density
    assert np.abs(got - expected).max() < 1e-6 * scale
    field = run_terms(ctx, [Term("field", "force", pair=correction_pair, params=(1.0,),
                                 fields=shift)], integrated=True, fields={"shift": du})["drho"]
    assert np.abs(field).max() < 1e-9 * scale
    # Only fluid particles shift: a virtual particle's row of the field (which may hold
    # what the particle before a renumbering left there) does not enter.
    ctx.particles.fluid[: N] = False
    stale = du.copy()
    stale[: N] = 1.0
    run = [Term("volume", "force", pair=volume_pair, fields=shift)]
    a = run_terms(ctx, run, integrated=True, fields={"shift": stale})["drho"]
    zeroed = du.copy()
    zeroed[: N] = 0.0
    b = run_terms(ctx, run, integrated=True, fields={"shift": zeroed})["drho"]
    assert np.array_equal(a[N:], b[N:])
    assert not np.allclose(b[N:], got[N:])  # the first row's shift did count while fluid


def test_density_rate_chooses_the_terms_and_is_validated():
    from pysph_lite.pipeline.terms import Setup
    from pysph_lite.shifting.eulerian import EulerianFrame

    setup = Setup(dim=2, kernel=registry.create("kernels", "cubic_spline", dim=2), h=1.3 * DX,
                  eos=registry.create("eos", "linear", c=1.0, rho0=1.0),
                  integrated_density=True)
    names = {rate: [t.name for t in FickianShifting(density_rate=rate).terms(setup)]
             for rate in ("field", "volume")}
    assert "shifting: the particles' volumes" in names["volume"]
    assert "shifting: the particles' volumes" not in names["field"]
    with pytest.raises(ConfigurationError, match=r"FickianShifting\.density_rate must be one"):
        FickianShifting(density_rate="mass")
    with pytest.raises(ConfigurationError, match=r"EulerianFrame\.density_rate must be 'field'"):
        EulerianFrame(density_rate="volume")


def test_volume_rate_shift_counts_particles_of_their_reference_volume():
    """Under ``density_rate="volume"`` (and an integrated density) the Fickian
    concentration takes ``m/ρ0``: the shift of a particle set does not change when the
    densities do, while with ``"field"`` it follows ``m/ρ``."""
    x = perturbed_lattice(amplitude=0.2, seed=7)
    sim = box_sim(x, np.zeros_like(x), c=1.0, density="continuity")
    sim.accelerations()
    ctx = sim.last_evaluation
    volume = FickianShifting(density_rate="volume", speed=1.0)
    field = FickianShifting(speed=1.0)
    base_v = volume.velocity(ctx, integrated=True)
    base_f = field.velocity(ctx, integrated=True)
    assert np.allclose(base_v, base_f, rtol=0, atol=1e-12 * np.abs(base_f).max())
    ctx.particles.rho[x[:, 0] < 0.5 * L] *= 1.5     # half of the box denser
    moved_v = volume.velocity(ctx, integrated=True)
    moved_f = field.velocity(ctx, integrated=True)
    assert np.array_equal(moved_v, base_v)
    assert np.abs(moved_f - base_f).max() > 0.1 * np.abs(base_f).max()
