"""The wall contract: what a channel case passes to its wall, and which classes it accepts.

A wall is any boundary condition whose constructor takes ``indices`` and
``velocity`` (:mod:`pysph_lite.boundaries.base`); ``surface_points``,
``ghost_velocity`` and ``ghost_gradient`` are passed where the constructor
takes them. The conformance kit builds a wall the same way, so a class that
passes ``check_boundary`` with its default factory runs as ``--set wall=NAME``.
"""

from __future__ import annotations

import importlib.metadata as md
from typing import Any

import attrs
import numpy as np
import pytest

from pysph_lite import ConfigurationError, registry
from pysph_lite.boundaries import BoundaryCondition, is_wall_class, make_wall
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.cli import main
from pysph_lite.testing import check_boundary


class PlainWall(BoundaryCondition):
    """A zero-velocity wall written as a plain class: no attrs, no WallBoundary."""

    uses_pairs = False
    virtual_pairs = False

    def __init__(self, indices, velocity, surface_points=None):
        self.indices = np.asarray(indices, dtype=np.intp)
        self.velocity = np.asarray(velocity, dtype=float)
        self.received_surface_points = surface_points is not None
        self._rho = None

    def prepare(self, particles):
        self._rho = particles.rho[self.indices].copy()

    def set_velocity(self, ctx):
        ctx.particles.v[self.indices] = self.velocity

    def set_pressure(self, ctx):
        ctx.particles.rho[self.indices] = self._rho
        ctx.particles.p[self.indices] = ctx.eos.pressure(self._rho)

    def drift_velocity(self, particles):
        return self.indices, self.velocity

    def state_dict(self):
        return {"rho": self._rho.copy()}

    def load_state_dict(self, data):
        self._rho = np.array(data["rho"], dtype=float)


class KwargsWall(PlainWall):
    """Takes anything: gets every argument the case has."""

    def __init__(self, indices, velocity, **options):
        super().__init__(indices, velocity)
        self.options = options


@attrs.define(eq=False)
class IndicesOnly(BoundaryCondition):
    """Owns particles but has no velocity: not a wall."""

    indices: np.ndarray = attrs.field(converter=np.asarray)

    def prepare(self, particles):
        pass


@attrs.define
class FakeEntryPoint:
    name: str
    target: type
    value: str = "tests:Wall"
    dist: object = attrs.field(factory=lambda: type("Dist", (), {"name": "my-walls"})())

    def load(self):
        return self.target


@pytest.fixture
def walls():
    real = md.entry_points

    def source(group):
        eps = list(real(group=group))
        if group == "pysph_lite.boundaries":
            eps += [FakeEntryPoint("plain_wall", PlainWall), FakeEntryPoint("kw_wall", KwargsWall),
                    FakeEntryPoint("indices_only", IndicesOnly)]
        return eps

    registry.set_entry_point_source(source)
    yield
    registry.set_entry_point_source(None)


def test_a_plain_subclass_passes_the_kit_and_runs_as_a_channel_wall(walls, tmp_path):
    assert is_wall_class(PlainWall) and not is_wall_class(IndicesOnly)
    assert "rest" in check_boundary("plain_wall", max_examples=3)
    # the same physics as the built-in fixed wall, bit for bit, on both paths
    for backend in ("python", "auto"):
        a = PoiseuilleCase(preset="seed", ny=11, nx=11, wall="plain_wall")
        b = PoiseuilleCase(preset="seed", ny=11, nx=11, wall="fixed_wall")
        sa, sb = a.build(backend=backend), b.build(backend=backend)
        sa.run(0.01)
        sb.run(0.01)
        assert np.array_equal(sa.particles.v, sb.particles.v)
        assert np.array_equal(sa.particles.x, sb.particles.x)
    assert main(["run", "poiseuille", "--preset", "seed", "--ny", "11", "--nx", "11",
                 "--t-end", "0.005", "--set", "wall=plain_wall", "--no-plot", "-q",
                 "--out", str(tmp_path / "r")]) == 0


def test_the_case_passes_what_the_constructor_takes(walls):
    sim = PoiseuilleCase(ny=11, nx=11, wall="plain_wall").build()
    plain = [b for b in sim.boundaries if isinstance(b, PlainWall)]
    assert len(plain) == 2 and all(w.received_surface_points for w in plain)
    assert np.array_equal(plain[0].velocity, [0.0, 0.0])
    sim = PoiseuilleCase(ny=11, nx=11, wall="kw_wall", ghost_velocity="wall").build()
    kw = [b for b in sim.boundaries if isinstance(b, KwargsWall)]
    # the channel's plates are bodies with a surface quadrature (their force is reported)
    assert set(kw[0].options) == {"surface_points", "ghost_velocity", "quadrature", "body"}
    assert kw[0].options["ghost_velocity"] == "wall"


def test_a_boundary_without_velocity_is_refused_with_the_contract(walls):
    with pytest.raises(ConfigurationError,
                       match=r"wall must name a wall, a boundary condition whose constructor "
                             r"takes indices and velocity .*'indices_only' \(IndicesOnly\) takes "
                             r"indices"):
        PoiseuilleCase(wall="indices_only")
    with pytest.raises(ConfigurationError, match=r"'periodic' \(PeriodicBoundary\) takes axis"):
        PoiseuilleCase(wall="periodic")


def test_make_wall_refuses_unknown_arguments():
    with pytest.raises(TypeError, match="unknown wall argument"):
        make_wall(PlainWall, np.arange(3), np.zeros(2), colour="red")


def _plates(radius: float | None = None, eos: Any = None) -> tuple[Any, np.ndarray, float]:
    """Fluid on a lattice between two ``mls_wall`` plates at rest (periodic along them),
    Wendland C2 at h = 1.5 Δ, with random fluid velocities of rms ``ε``, after one
    evaluation: ``(simulation, the plates' particles, ε)``."""
    import pysph_lite as sl
    from pysph_lite.boundaries.periodic import PeriodicBoundary
    from pysph_lite.geometry import Domain, Rectangle

    d, L, H, eps = 0.01, 0.2, 0.12, 1e-3
    kernel = registry.create("kernels", "wendland_c2", dim=2)
    h = 1.5 * d
    disc = Domain(Rectangle((0.0, 0.0), (L, H)), periodic={0: (0.0, L)},
                  wall_name="plates").discretise(d, kernel.radius(h))
    p = disc.to_particles(1.0)
    idx = disc.wall_indices("plates")
    wall = make_wall(registry.get("boundaries", "mls_wall"), idx, np.zeros(2),
                     surface_points=disc.surface[idx])
    if radius is not None:
        wall = attrs.evolve(wall, radius=radius)
    p.v[p.fluid] = eps * np.random.default_rng(3).standard_normal((int(p.fluid.sum()), 2))
    sim = sl.Simulation(particles=p, kernel=kernel, h=h,
                        eos=eos or registry.create("eos", "linear", c=1.0, rho0=1.0),
                        density=registry.create("density", "consistent_continuity"),
                        viscosity=registry.create("viscosity", "consistent_laplacian", mu=1e-3),
                        boundaries=[PeriodicBoundary(0, 0.0, L), wall],
                        integrator=registry.create("integrators", "leapfrog"))
    sim.model.rates(sim.particles, 0.0)
    return sim, idx, eps


def _ghost_noise_gain(radius: float | None = None) -> dict[float, float]:
    """rms of the ``mls_wall`` virtual particles' velocities over the rms ``ε`` of random
    fluid velocities, per depth (in spacings) of their layer (:func:`_plates`)."""
    sim, idx, eps = _plates(radius)
    d, H = 0.01, 0.12
    y = sim.particles.x[idx, 1]
    depth = np.round(np.minimum(np.abs(y), np.abs(y - H)) / d, 6)
    v = sim.particles.v[idx]
    return {float(k): float(np.sqrt(np.mean(v[depth == k] ** 2)) / eps)
            for k in np.unique(depth)}


def test_mls_wall_does_not_amplify_particle_noise_into_the_wall():
    # The virtual particles lie outside the fitted data and the quadratic extrapolation
    # multiplies the fluid's particle-scale noise; they are in the support of every fluid
    # particle next to the wall, which feeds it back. For independent noise the rms gain is
    # the 2-norm of the extrapolation weights: 2.0 at 1.5 Δ deep with the fit over 1.5
    # supports the DFG case uses, 6.0 with one support (the default), which grew into a
    # particle-scale oscillation along the plates of the DFG channel
    # (ExtrapolatedWall.radius). 3 allowed.
    assert max(_ghost_noise_gain(radius=1.5).values()) < 3.0
    assert max(_ghost_noise_gain().values()) > 5.0     # the test sees the difference
    from pysph_lite.cases.dfg import DFGCylinderCase

    walls = [b for b in DFGCylinderCase(n=10).build().boundaries if hasattr(b, "radius")]
    assert len(walls) == 2 and all(w.radius == 1.5 for w in walls)


def test_a_fit_with_too_few_fluid_particles_in_reach_is_refused_naming_them():
    # A fit radius of 0.3 supports holds one or two fluid particles per surface point, fewer
    # than the 5 coefficients of the quadratic.
    with pytest.raises(ConfigurationError,
                       match=r"virtual particle\(s\) \[\d+.*\] have fewer than 5 fluid "
                             r"particles within the fit radius"):
        _ghost_noise_gain(radius=0.3)


def test_an_eos_whose_inverse_gives_one_density_for_all_sets_the_wall_density():
    from pysph_lite.eos.builtin import LinearEOS

    @attrs.frozen
    class OneDensity(LinearEOS):
        def density(self, p):
            return np.float64(0.75)  # one value for every pressure

    sim, idx, _ = _plates(eos=OneDensity(c=1.0, rho0=1.0))
    assert np.all(sim.particles.rho[idx] == 0.75)
