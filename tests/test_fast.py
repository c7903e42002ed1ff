"""The compiled fast path gives the numpy path's results, and falls back when it must."""

from __future__ import annotations

import attrs
import numpy as np
import pytest

pytest.importorskip("numba")

from pysph_lite import ConfigurationError, Particles, Simulation, registry
from pysph_lite.boundaries import AdamiWall, PeriodicBoundary
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.density import DensityScheme, SummationDensity
from pysph_lite.kernels import CubicSpline
from pysph_lite.particles import lattice

# After 100 steps the two paths differ only by the order of summation and a
# few fused multiply-adds: relative differences of order 1e-15 that this
# stable, diffusive flow does not amplify. 1e-12 is the required bound.
TOL = 1e-12


def rebuilt(sim: Simulation, **changes) -> Simulation:
    """A copy of ``sim``'s configuration (fresh particles) with some fields changed."""
    kw = {f.name: getattr(sim, f.name) for f in attrs.fields(Simulation) if f.init}
    kw["particles"] = sim.particles.copy()
    kw.update(changes)
    return Simulation(**kw)


def run_both(make, steps=100, **fast_opts):
    out = {}
    for backend in ("numpy", "numba"):
        sim = make(backend, **(fast_opts if backend == "numba" else {}))
        assert sim.backend_in_use == backend
        dt = sim.stability_limits()["dt"]
        for _ in range(steps):
            sim.step(dt)
        out[backend] = sim.particles
    return out["numpy"], out["numba"]


def assert_close(a: Particles, b: Particles, fields=("x", "v", "rho", "p")) -> None:
    for name in fields:
        A, B = getattr(a, name), getattr(b, name)
        scale = np.max(np.abs(A))
        assert np.max(np.abs(A - B)) <= TOL * scale, (name, np.max(np.abs(A - B)) / scale)


@pytest.mark.parametrize("preset", ["seed", "seed-walls-fixed", "morris"])
def test_poiseuille_presets_agree(preset):
    a, b = run_both(lambda be, **kw: PoiseuilleCase(preset=preset, backend=be).build())
    assert_close(a, b)
    assert np.abs(a.v).max() > 0  # the flow has started: the comparison is not of zeros


def test_two_threads_agree():
    a, b = run_both(lambda be, **kw: rebuilt(PoiseuilleCase(preset="seed").build(),
                                             backend=be, **kw), threads=2)
    assert_close(a, b)


def periodic_box(backend, dim=2, kernel=None, density="summation", viscosity="morris",
                 eos="tait", integrator="leapfrog", threads=1, n=10):
    rng = np.random.default_rng(3)
    dx = 0.1
    L = n * dx
    x = (lattice(dx, (n,) * dim) + rng.uniform(-0.1, 0.1, (n**dim, dim)) * dx) % L
    v = rng.normal(0.0, 0.05, x.shape)
    N = len(x)
    p = Particles(x=x, v=v, m=np.full(N, 1000.0 * dx**dim), rho=np.full(N, 1000.0),
                  fluid=np.ones(N, bool))
    return Simulation(
        particles=p, kernel=kernel or registry.create("kernels", "cubic_spline", dim=dim),
        h=1.3 * dx, eos=registry.create("eos", eos, c=1.0, rho0=1000.0),
        density=registry.create("density", density),
        viscosity=registry.create("viscosity", viscosity, mu=2.0),
        boundaries=[PeriodicBoundary(a, 0.0, L) for a in range(dim)],
        integrator=registry.create("integrators", integrator), xsph=0.2, backend=backend,
        threads=threads)


@pytest.mark.parametrize(("dim", "density", "viscosity", "integrator"), [
    (2, "continuity", "strain_rate", "verlet"),
    (2, "summation", "morris", "euler"),
    (3, "summation", "strain_rate", "leapfrog"),
    (3, "continuity", "morris", "leapfrog"),
    (1, "summation", "morris", "leapfrog"),
])
def test_periodic_boxes_agree(dim, density, viscosity, integrator):
    n = {1: 40, 2: 12, 3: 7}[dim]
    a, b = run_both(lambda be, **kw: periodic_box(be, dim, density=density, viscosity=viscosity,
                                                  integrator=integrator, n=n, **kw), steps=40)
    assert_close(a, b)


@attrs.frozen
class NoScalarCubic(CubicSpline):
    """The cubic spline without its compiled shape: evaluated by numpy inside the fast path."""

    scalar = None


def test_kernel_without_scalar_runs_on_the_fast_path():
    a, b = run_both(lambda be, **kw: periodic_box(be, kernel=NoScalarCubic(dim=2)), steps=30)
    assert_close(a, b)


def test_adami_wall_agrees():
    def make(backend, **kw):
        base = PoiseuilleCase(preset="morris", ny=21, nx=11).build()
        walls = [AdamiWall(indices=b.indices) for b in base.boundaries
                 if not isinstance(b, PeriodicBoundary)]
        return rebuilt(base, boundaries=[base.boundaries[0], *walls], backend=backend)

    a, b = run_both(make, steps=60)
    assert_close(a, b)


@attrs.frozen
class MyDensity(DensityScheme):
    """A user's density scheme: plain Python, no fast path."""

    def evaluate(self, ctx):
        return SummationDensity().evaluate(ctx)


def test_user_component_falls_back_to_numpy():
    base = PoiseuilleCase(ny=21, nx=11).build()
    sim = rebuilt(base, density=MyDensity(), backend="auto")
    assert sim.backend_in_use == "numpy"
    sim.step(1e-4)
    with pytest.raises(ConfigurationError, match="density scheme MyDensity has no fast path"):
        rebuilt(base, density=MyDensity(), backend="numba")


def test_plugins_table_shows_fast_path():
    from pysph_lite.cli import plugins_table

    table = plugins_table()
    line = next(ln for ln in table.splitlines() if ln.strip().startswith("cubic_spline"))
    assert "fast: compiled" in line
