"""Moving walls, packing, forces on bodies and the cavity case."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite import registry
from pysph_lite.boundaries.periodic import PeriodicBoundary
from pysph_lite.boundaries.walls import (
    AdamiWall,
    AngularPulse,
    ExtrapolatedWall,
    FixedWall,
    kabsch,
)
from pysph_lite.errors import ConfigurationError
from pysph_lite.forces import SurfaceQuadrature, body_forces
from pysph_lite.geometry import Circle, Domain, Rectangle
from pysph_lite.geometry import packing as packing_mod
from pysph_lite.geometry.packing import PackingSettings, pack
from pysph_lite.geometry.surface import surface_quadrature
from pysph_lite.particles import Particles
from pysph_lite.simulation import Simulation

CYLINDER = Domain(Rectangle((0, 0), (1, 1)), solids={"cyl": Circle((0.5, 0.5), 0.2)},
                  periodic={0: (0, 1), 1: (0, 1)})


def _ring(n: int = 40) -> Particles:
    """A ring of n virtual particles (indices 1..n) around one fluid particle (index 0)."""
    ang = 2 * np.pi * np.arange(n) / n
    x = np.vstack([[0.5, 0.5], np.column_stack([0.5 + 0.2 * np.cos(ang),
                                                0.5 + 0.2 * np.sin(ang)])])
    fluid = np.zeros(n + 1, dtype=bool)
    fluid[0] = True
    return Particles(x=x, v=np.zeros_like(x), m=np.ones(n + 1), rho=np.ones(n + 1),
                     fluid=fluid)


@pytest.mark.parametrize("cls", [FixedWall, AdamiWall])
def test_rotating_wall_velocity_is_rigid_body(cls):
    p = _ring()
    wall = cls(indices=np.arange(1, p.n), velocity=[0.1, 0.0], angular_velocity=2.0,
               centre=[0.5, 0.5])
    wall.prepare(p)
    x = p.x[1:]
    v = wall.velocity_at(x)
    r = x - 0.5
    assert np.allclose(v, [0.1, 0.0] + 2.0 * np.column_stack([-r[:, 1], r[:, 0]]))
    # centripetal acceleration ω × (ω × r) = -ω² r
    assert np.allclose(wall.acceleration_at(x), -4.0 * r)


def test_rotating_wall_stays_rigid_under_many_steps():
    """Integrating x += u dt along circles drifts outwards; the wall refits its pose."""
    p = _ring()
    wall = FixedWall(indices=np.arange(1, p.n), angular_velocity=3.0, centre=[0.5, 0.5])
    wall.prepare(p)
    x0 = p.x[1:].copy()
    dt = 0.01
    for _ in range(2000):
        idx, u = wall.drift_velocity(p)
        p.x[idx] += dt * u
        wall.follow(p)
    R, _, _ = kabsch(x0, p.x[1:])
    assert np.allclose(np.linalg.norm(p.x[1:] - 0.5, axis=1), 0.2, atol=1e-12)
    # 2000 steps of ω dt = 0.03: the angle turned is 60 rad to within the
    # first-order phase error of explicit steps, O(ω dt) relative
    angle = np.arctan2(R[1, 0], R[0, 0])
    assert abs(np.angle(np.exp(1j * (angle - 60.0)))) < 0.03 * 60


def test_sliding_wall_keeps_its_particles():
    p = _ring()
    wall = FixedWall(indices=np.arange(1, p.n), velocity=[1.0, 0.0], moves=False)
    wall.prepare(p)
    assert wall.drift_velocity(p) is None


@pytest.mark.parametrize("kwargs, match", [
    ({"angular_velocity": [1.0, 2.0]}, "angular_velocity must be one number"),
    ({"angular_velocity": 1.0}, "needs centre"),
    ({"moves": "yes"}, "moves"),
])
def test_bad_motion_is_refused(kwargs, match):
    p = _ring()
    with pytest.raises(ConfigurationError, match=match):
        wall = FixedWall(indices=np.arange(1, p.n), **kwargs)
        wall.prepare(p)


def test_angular_pulse_rises_and_falls_smoothly():
    pulse = AngularPulse(peak=2.0, start=0.5, duration=0.4)
    assert [pulse(t) for t in (0.0, 0.5, 0.9, 1.3)] == [0.0, 0.0, 0.0, 0.0]
    assert pulse(0.7) == pytest.approx(2.0, rel=1e-15)
    assert pulse(0.6) == pytest.approx(1.0, rel=1e-12)  # sin²(π/4)
    # the rate is the derivative (central differences, error O(ε²) ~ 1e-9 relative)
    eps = 1e-5
    for t in (0.45, 0.52, 0.6, 0.7, 0.83, 0.95):
        fd = (pulse(t + eps) - pulse(t - eps)) / (2 * eps)
        assert pulse.rate(t) == pytest.approx(fd, rel=1e-7, abs=1e-9)
    # continuous with its rate at both ends: no impulse on the fluid
    # (ω grows as peak (π ε/duration)², its rate falls to 0 as ε)
    eps, k = 1e-6, np.pi / 0.4
    assert pulse(0.5 + eps) == pytest.approx(2.0 * (k * eps) ** 2, rel=1e-6)
    assert pulse.rate(0.9 - eps) == pytest.approx(-2.0 * k * 2 * k * eps, rel=1e-6)
    for kwargs, match in (({"duration": 0.0}, "duration must be a finite number > 0"),
                          ({"start": -1.0}, "start must be a finite number >= 0"),
                          ({"peak": float("nan")}, "peak must be a finite number")):
        with pytest.raises(ConfigurationError, match=match):
            AngularPulse(**{"peak": 1.0, "start": 0.0, "duration": 1.0, **kwargs})


def test_a_wall_spun_by_a_function_of_time():
    p = _ring()
    pulse = AngularPulse(peak=2.0, start=0.5, duration=0.4)
    wall = FixedWall(indices=np.arange(1, p.n), angular_velocity=pulse, centre=[0.5, 0.5],
                     moves=False)
    wall.prepare(p)
    x = p.x[1:]
    r = x - 0.5
    perp = np.column_stack([-r[:, 1], r[:, 0]])
    assert wall.rotating and np.all(wall.velocity_at(x) == 0.0)  # ω(0) = 0
    for t in (0.6, 0.7, 0.8):
        wall.at_time(t)
        w, dw = pulse(t), pulse.rate(t)
        assert np.allclose(wall.velocity_at(x), w * perp, rtol=0, atol=1e-15)
        # centripetal -ω² r plus the angular acceleration's dω/dt × r
        assert np.allclose(wall.acceleration_at(x), -w**2 * r + dw * perp, rtol=0,
                           atol=1e-14)
    wall.at_time(1.0)
    assert np.all(wall.velocity_at(x) == 0.0) and np.all(wall.acceleration_at(x) == 0.0)
    with pytest.raises(ConfigurationError, match="needs centre"):
        FixedWall(indices=np.arange(1, p.n), angular_velocity=pulse).prepare(p)
    bad = FixedWall(indices=np.arange(1, p.n), angular_velocity=lambda t: float("nan") * t,
                    centre=[0.5, 0.5])
    with pytest.raises(ConfigurationError, match=r"angular_velocity\(0\) must be one number"):
        bad.prepare(p)


def _spinning_cylinder() -> tuple[Simulation, ExtrapolatedWall]:
    """A cylinder at rest in fluid at rest, spun once from t = 0.1 s for 0.4 s (peak ω 0.5
    rad/s, ω R = 0.1 m/s), ``mls``-type wall, periodic box."""
    dx = 0.05
    disc = pack(CYLINDER, dx, 3 * dx).discretisation
    p = disc.to_particles(1.0)
    w = disc.wall_indices("cyl")
    wall = ExtrapolatedWall(indices=w, surface_points=disc.surface[w], body="cyl",
                            angular_velocity=AngularPulse(peak=0.5, start=0.1, duration=0.4),
                            centre=[0.5, 0.5], moves=False)
    sim = Simulation(
        particles=p, kernel=registry.create("kernels", "cubic_spline", dim=2), h=1.5 * dx,
        eos=registry.create("eos", "linear", c=2.0, rho0=1.0),
        density=registry.create("density", "summation"),
        viscosity=registry.create("viscosity", "consistent_laplacian", mu=0.1),
        integrator=registry.create("integrators", "leapfrog"),
        boundaries=[PeriodicBoundary(axis=0, lo=0.0, hi=1.0),
                    PeriodicBoundary(axis=1, lo=0.0, hi=1.0), wall])
    return sim, wall


def test_a_spinning_cylinder_drags_the_fluid_round(tmp_path, monkeypatch):
    """The spin of :func:`_spinning_cylinder`: the fluid next to the cylinder follows the
    wall's no-slip velocity, and keeps the sense of the rotation the spin gave it while
    the wall is at rest again."""
    monkeypatch.setattr(packing_mod, "_cache_path", lambda key: tmp_path / f"{key}.npz")
    sim, wall = _spinning_cylinder()
    dx = 0.05
    fl = sim.particles.fluid

    def ring_speed() -> tuple[float, float]:
        """Mean azimuthal velocity of the first fluid ring, and the fluid's angular momentum
        about the axis per unit mass (m²/s)."""
        q = sim.particles
        r = q.x[fl] - 0.5
        ut = (r[:, 0] * q.v[fl, 1] - r[:, 1] * q.v[fl, 0])
        dist = np.linalg.norm(r, axis=1)
        first = dist < 0.2 + 1.0 * dx
        return float(np.mean(ut[first] / dist[first])), float(np.sum(q.m[fl] * ut)
                                                              / np.sum(q.m[fl]))

    sim.run(0.1)
    rest = ring_speed()
    sim.run(0.3)  # the pulse's peak
    peak = ring_speed()
    # the no-slip velocity the wall imposes on its surface is ω × r of the latest
    # evaluation, which lies within a step (about 9 ms) of the peak, where ω is within
    # (π 9 ms/0.4 s)² = 0.5 % of it
    s, _, vs = wall._surface
    r = s - 0.5
    assert np.array_equal(vs, wall.omega[0] * np.column_stack([-r[:, 1], r[:, 0]]))
    assert 0.99 * 0.5 < wall.omega[0] <= 0.5
    sim.run(0.8)
    after = ring_speed()
    assert np.all(wall._surface[2] == 0.0)
    # before the spin nothing moves (ω = 0 exactly)
    assert abs(rest[0]) < 1e-12 and abs(rest[1]) < 1e-12
    # At the peak the first ring turns with the wall: slower than its ω R = 0.1 m/s (the
    # azimuthal velocity diffuses from the wall, and under a rising wall speed the fluid
    # stays below it), but not much, the viscous length √(ν t) = 0.14 m over the rise
    # being three spacings.
    assert 0.5 * 0.1 < peak[0] < 0.1
    # After the spin the wall at rest brakes the fluid, which keeps the sense of rotation.
    assert 0.0 < after[1] < peak[1] and peak[1] > 0.0


def test_restart_of_a_spinning_wall_is_bit_identical(tmp_path, monkeypatch):
    # ω is a function of the time, which the state holds: a run restarted in the middle of
    # the spin ends bit for bit where the uninterrupted one does.
    monkeypatch.setattr(packing_mod, "_cache_path", lambda key: tmp_path / f"{key}.npz")
    ref, _ = _spinning_cylinder()
    saved: dict[int, dict] = {}
    ref.run(0.35, step_observers=[lambda s: saved.__setitem__(s.step_count, s.state_dict())])
    final = ref.state_dict()
    k = min(k for k, st in saved.items() if st["t"] > 0.2)
    sim, _ = _spinning_cylinder()
    sim.load_state_dict(saved[k])
    sim.run(0.35)
    out = sim.state_dict()
    assert out.keys() == final.keys()
    for key in final:
        assert np.array_equal(out[key], final[key], equal_nan=True), key
    assert np.abs(final["particles/v"]).max() > 0.01  # the spin did move the fluid


def test_surface_quadrature_of_a_circle():
    q = surface_quadrature(CYLINDER, 0.025, "cyl")
    # marching squares: the perimeter is short by O((Δ/a)²)
    assert q.size == pytest.approx(2 * np.pi * 0.2, rel=1e-3)
    assert np.allclose(np.linalg.norm(q.points - 0.5, axis=1), 0.2, atol=1e-12)
    assert np.allclose(q.normals, (q.points - 0.5) / 0.2, atol=1e-9)


def test_packing_reaches_its_residual_and_is_cached(tmp_path, monkeypatch):
    monkeypatch.setattr(packing_mod, "_cache_path", lambda key: tmp_path / f"{key}.npz")
    settings = PackingSettings(max_iter=1500)
    first = pack(CYLINDER, 0.05, 0.15, settings=settings)
    assert first.stopped in ("tolerance", "stagnated")
    assert not first.cached
    # The relaxation removes most of the non-uniformity the curved wall leaves: from
    # 0.031 (lattice with the surface constraint applied) to below a fifth of it.
    assert first.final_residual < 0.2 * first.initial_residual
    assert first.max_residual[1] < 0.3 * first.max_residual[0]
    disc = first.discretisation
    phi = CYLINDER.region(disc.x, 0.2).signed_distance(disc.x)
    assert np.all(phi[disc.fluid] <= -0.5 * 0.05 + 1e-12)
    w = disc.wall_indices("cyl")
    assert np.allclose(np.linalg.norm(disc.surface[w] - 0.5, axis=1), 0.2, atol=1e-10)
    again = pack(CYLINDER, 0.05, 0.15, settings=settings)
    assert again.cached
    assert np.array_equal(again.discretisation.x, disc.x)
    other = pack(CYLINDER, 0.05, 0.15, settings=PackingSettings(max_iter=1500, beta=0.4))
    assert not other.cached


def test_a_body_at_rest_in_fluid_at_rest_stays_at_rest(tmp_path, monkeypatch):
    monkeypatch.setattr(packing_mod, "_cache_path", lambda key: tmp_path / f"{key}.npz")
    dx = 0.05
    disc = pack(CYLINDER, dx, 3 * dx).discretisation
    p = disc.to_particles(1.0)
    w = disc.wall_indices("cyl")
    wall = ExtrapolatedWall(indices=w, surface_points=disc.surface[w], body="cyl",
                            quadrature=surface_quadrature(CYLINDER, dx, "cyl"))
    c = 1.0
    sim = Simulation(
        particles=p, kernel=registry.create("kernels", "cubic_spline", dim=2), h=1.5 * dx,
        eos=registry.create("eos", "linear", c=c, rho0=1.0),
        density=registry.create("density", "summation"),
        viscosity=registry.create("viscosity", "consistent_laplacian", mu=0.1),
        integrator=registry.create("integrators", "leapfrog"),
        boundaries=[PeriodicBoundary(axis=0, lo=0.0, hi=1.0),
                    PeriodicBoundary(axis=1, lo=0.0, hi=1.0), wall])
    sim.run(1.0)
    fl = sim.particles.fluid
    drho = np.abs(sim.particles.rho[fl] - 1.0).max()
    # A density error δρ drives at most an acoustic velocity c δρ/ρ0; the packed
    # arrangement keeps δρ/ρ0 below 1 %.
    assert drho < 1e-2
    assert np.abs(sim.particles.v[fl]).max() < c * drho
    f = body_forces(sim)["cyl"]
    # ρ0 c² δρ/ρ0 on the perimeter would be 5e-3 N/m; by symmetry far less remains.
    assert np.linalg.norm(f) < 1e-10


def test_poiseuille_plates_carry_the_exact_wall_shear():
    from pysph_lite.cases.poiseuille import PoiseuilleCase

    case = PoiseuilleCase(ny=21)
    sim = case.build()
    sim.run(1.0)
    f = body_forces(sim)
    eps = 1e-9
    dvdy = (case.exact(np.array([eps]), 1.0) - case.exact(np.array([0.0]), 1.0))[0] / eps
    exact = case.rho0 * case.nu * dvdy * case.length  # τ_w L per plate (steady: ρ F l/2 L)
    assert exact == pytest.approx(case.rho0 * case.driving_force() * case.l / 2 * case.length,
                                  rel=1e-3)
    for body in ("lower", "upper"):
        # the quadratic fit is exact for the parabola: what remains is the SPH solution's
        # own error near the plate (L2 2e-4 at ny = 21)
        assert f[body][0] == pytest.approx(exact, rel=5e-4)
        assert abs(f[body][1]) < 1e-6 * exact


def test_quadrature_rejects_bad_input():
    with pytest.raises(ConfigurationError, match="unit vectors"):
        SurfaceQuadrature([[0.0, 0.0]], [[2.0, 0.0]], [1.0])
    with pytest.raises(ConfigurationError, match="weights"):
        SurfaceQuadrature([[0.0, 0.0]], [[1.0, 0.0]], [1.0, 2.0])


def test_cavity_short_run_trend_and_files(tmp_path):
    """A coarse Re = 100 cavity to t = 4 L/U: the flow approaches Ghia's steady profile.

    The full runs (docs/cavity.md) reach steady state at t = 30 L/U; here only the
    approach is checked: the deviation falls between t = 2 and 4 and is below 0.06 U
    at t = 4 (0.031 U at nx = 64, where the steady state comes within 0.01 U).
    """
    from pysph_lite.cases.cavity import CavityCase
    from pysph_lite.runner import run_case

    case = CavityCase(nx=24)
    out = tmp_path / "cav"
    summary = run_case(case, t_end=4.0, out=out, plot=True)
    errs = [e["max"] for e in summary["errors"]]
    assert errs[-1] < errs[0]
    assert errs[-1] < 0.06
    u = np.loadtxt(out / "u_centreline.csv", delimiter=",", skiprows=1)
    v = np.loadtxt(out / "v_centreline.csv", delimiter=",", skiprows=1)
    assert u[0, 0] == 0.0 and u[-1, 0] == 1.0 and v.shape[1] == 2
    assert (out / "cavity.png").is_file()
    with open(out / "u_centreline.csv") as fh:
        assert fh.readline().strip() == "y,u"


def test_cavity_particles_stay_put():
    from pysph_lite.cases.cavity import CavityCase

    sim = CavityCase(nx=16).build()
    x0 = sim.particles.x.copy()
    sim.run(0.2)
    assert np.array_equal(sim.particles.x, x0)
    assert np.abs(sim.particles.v[sim.particles.fluid]).max() > 1e-3


def test_cavity_refuses_other_reynolds_numbers():
    from pysph_lite.cases.cavity import CavityCase

    with pytest.raises(ConfigurationError, match="re"):
        CavityCase(re=400)
