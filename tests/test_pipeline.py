"""One pipeline: compiled and uncompiled runs of the same code agree; what cannot be compiled
runs uncompiled with a warning, or is refused on backend="numba"; the terms' contract."""

from __future__ import annotations

import logging
from pathlib import Path

import attrs
import numpy as np
import pytest

from pysph_lite import ConfigurationError, Particles, Simulation, registry
from pysph_lite.boundaries import AdamiWall, PeriodicBoundary
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.density import DensityScheme
from pysph_lite.density.builtin import summation_pair
from pysph_lite.kernels import CubicSpline
from pysph_lite.particles import lattice
from pysph_lite.pipeline.model import schedule
from pysph_lite.pipeline.terms import Term

# Compiled and uncompiled runs of one code differ only in the rounding of a few fused
# multiply-adds (fast-math contraction): relative differences of order 1e-15 that these
# stable, diffusive flows do not amplify. 1e-12 is the bound the pipeline promises.
TOL = 1e-12


def rebuilt(sim: Simulation, **changes) -> Simulation:
    """A copy of ``sim``'s configuration (fresh particles) with some fields changed."""
    kw = {f.name: getattr(sim, f.name) for f in attrs.fields(Simulation) if f.init}
    kw["particles"] = sim.particles.copy()
    kw.update(changes)
    return Simulation(**kw)


def run_both(make, steps):
    out = {}
    for backend in ("python", "numba"):
        sim = make(backend)
        assert sim.backend_in_use == backend
        dt = sim.stability_limits()["dt"]
        for _ in range(steps):
            sim.step(dt)
        out[backend] = sim.particles
    return out["python"], out["numba"]


def assert_close(a: Particles, b: Particles, fields=("x", "v", "rho")) -> None:
    for name in fields:
        A, B = getattr(a, name), getattr(b, name)
        scale = np.max(np.abs(A))
        assert np.max(np.abs(A - B)) <= TOL * scale, (name, np.max(np.abs(A - B)) / scale)


@pytest.mark.parametrize("preset", ["default", "seed", "seed-walls-fixed", "morris"])
def test_poiseuille_presets_agree(preset):
    a, b = run_both(lambda be: PoiseuilleCase(preset=preset, ny=12, nx=11).build(backend=be),
                    steps=8)
    assert_close(a, b)
    assert np.abs(a.v).max() > 0  # the flow has started: the comparison is not of zeros


def periodic_box(backend, dim=2, kernel=None, density="summation", viscosity="morris",
                 eos="tait", integrator="leapfrog", n=10, shifting=None):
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
        shifting=shifting)


@pytest.mark.parametrize(("dim", "density", "viscosity", "integrator"), [
    (2, "continuity", "strain_rate", "verlet"),
    (2, "renormalised_continuity", "strain_rate_corrected", "euler"),
    (2, "consistent_continuity", "consistent_laplacian", "leapfrog"),
    (3, "summation", "strain_rate", "leapfrog"),
    (3, "consistent_continuity", "consistent_laplacian", "leapfrog"),
    (3, "renormalised_continuity", "morris", "leapfrog"),
    (1, "summation", "morris", "leapfrog"),
    (1, "consistent_continuity", "consistent_laplacian", "verlet"),
])
def test_every_component_agrees_in_every_dimension(dim, density, viscosity, integrator):
    n = {1: 40, 2: 10, 3: 6}[dim]
    a, b = run_both(lambda be: periodic_box(be, dim, density=density, viscosity=viscosity,
                                            integrator=integrator, n=n), steps=5)
    assert_close(a, b)


def test_shifting_agrees():
    shift = registry.create("shifting", "fickian")
    a, b = run_both(lambda be: periodic_box(be, density="continuity", shifting=shift), steps=5)
    assert_close(a, b)


@attrs.frozen
class NumpyCubic(CubicSpline):
    """The cubic spline written with numpy array methods only (no scalar shape)."""

    def scalar_function(self):
        return None

    def shape(self, q):
        q = np.asarray(q, dtype=float)
        t2, t1 = np.clip(2.0 - q, 0.0, None), np.clip(1.0 - q, 0.0, None)
        return (t2**3 - 4.0 * t1**3) / 6.0

    def dshape(self, q):
        q = np.asarray(q, dtype=float)
        t2, t1 = np.clip(2.0 - q, 0.0, None), np.clip(1.0 - q, 0.0, None)
        return -0.5 * t2**2 + 2.0 * t1**2


def test_kernel_without_scalar_runs_with_numpy_values_and_says_so(caplog):
    with caplog.at_level(logging.WARNING):
        sim = periodic_box("auto", kernel=NumpyCubic(dim=2))
    assert sim.backend_in_use == "mixed"
    assert any("NumpyCubic" in f and "scalar" in f for f in sim.fallbacks)
    assert any("NumpyCubic" in r.getMessage() for r in caplog.records
               if r.levelno == logging.WARNING)
    ref = periodic_box("numba")
    for s in (sim, ref):
        for _ in range(5):
            s.step(1e-3)
    assert_close(sim.particles, ref.particles)
    with pytest.raises(ConfigurationError, match="NumpyCubic"):
        periodic_box("numba", kernel=NumpyCubic(dim=2))


def test_adami_wall_agrees():
    def make(backend):
        base = PoiseuilleCase(preset="morris", ny=12, nx=11).build()
        walls = [AdamiWall(indices=b.indices) for b in base.boundaries
                 if not isinstance(b, PeriodicBoundary)]
        return rebuilt(base, boundaries=[base.boundaries[0], *walls], backend=backend)

    a, b = run_both(make, steps=6)
    assert_close(a, b)


_LOOKUP = {"mass": 1.0}


def uncompilable_pair(i, j, dx, r, W, F, P, prm, acc):
    # A dictionary look-up: fine in Python, not something numba compiles.
    c = _LOOKUP["mass"]
    acc[i, 0] += c * P.m[j] * W
    acc[j, 0] += c * P.m[i] * W


def plain_end(i, P, prm, acc):
    P.rho[i] = acc[i, 0] + P.m[i] * prm[0]


@attrs.frozen
class DictDensity(DensityScheme):
    """Summation density written with a Python dictionary in its pair function."""

    def terms(self, setup):
        return (Term("dictionary summation", "density", pair=uncompilable_pair, end=plain_end,
                     params=(setup.W0,), width=1),)


@attrs.frozen
class CompiledDensity(DensityScheme):
    """The same scheme without the dictionary."""

    def terms(self, setup):
        return (Term("summation", "density", pair=summation_pair, end=plain_end,
                     params=(setup.W0,), width=1),)


def test_a_term_numba_cannot_compile_runs_uncompiled_with_a_warning(caplog):
    # separate bases: a simulation's integrator and boundaries keep state between steps
    with caplog.at_level(logging.WARNING):
        sim = rebuilt(periodic_box("auto"), density=DictDensity(), backend="auto")
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("dictionary summation (DictDensity)" in w and "uncompiled" in w for w in warned)
    assert sim.backend_in_use == "mixed"
    assert sim.fallbacks and "DictDensity" in sim.fallbacks[0]
    ref = rebuilt(periodic_box("auto"), density=CompiledDensity(), backend="numba")
    for s in (sim, ref):
        for _ in range(5):
            s.step(1e-3)
    assert_close(sim.particles, ref.particles)
    with pytest.raises(ConfigurationError, match="backend='numba' is not possible: "
                                                 "dictionary summation"):
        rebuilt(periodic_box("auto"), density=DictDensity(), backend="numba")


def test_required_terms_run_once_in_the_earliest_phase():
    fit = Term("fit", "force", pair=summation_pair, width=1)
    a = Term("a", "force", end=plain_end, requires=(fit,))
    b = Term("b", "density", end=plain_end, requires=(fit,))
    by_phase = schedule([a, b])
    assert [t.name for t in by_phase["density"]] == ["fit", "b"]
    assert [t.name for t in by_phase["force"]] == ["a"]


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"phase": "forces"}, "phase must be one of"),
    ({"targets": "walls"}, "targets must be 'fluid' or 'all'"),
    ({"fields": {"x": ("n",)}}, "core field"),
    ({"fields": {"g": ("d", "n")}}, "'n' .* only first"),
    ({"width": -1}, "width must be an integer >= 0"),
    ({"pair": None}, "has no function"),
    ({"params": ("a",)}, "params must be a sequence of numbers"),
])
def test_term_validation_names_the_problem(kwargs, message):
    base = {"name": "t", "phase": "force", "pair": summation_pair}
    with pytest.raises(ConfigurationError, match=message):
        Term(**{**base, **kwargs})


def test_numpy_backend_is_refused_with_the_reason():
    with pytest.raises(ConfigurationError, match="'python' runs the same code uncompiled"):
        periodic_box("numpy")


def test_plugins_table_shows_how_each_component_runs():
    from pysph_lite.cli import plugins_table

    table = plugins_table()
    line = next(ln for ln in table.splitlines() if ln.strip().startswith("cubic_spline"))
    assert "runs: compiled" in line
    line = next(ln for ln in table.splitlines() if ln.strip().startswith("consistent_laplacian"))
    assert "runs: compiled" in line
    assert "fail" not in table.lower()


# ---- pair bodies written into the loop -------------------------------------------------
def _with_returns(i, j, dx, r, W, F, P, prm, acc):
    if r > 1.0:
        return
    P.a[i, 0] += W


def test_a_pair_body_is_unrolled_with_its_row_sums_in_registers():
    from pysph_lite.motion import pressure_pair
    from pysph_lite.pipeline.inlining import field_reads, specialise

    body = specialise(pressure_pair, 3, 2, {"a"})
    assert body is not None
    text = "\n".join(body.lines)
    assert "for " not in text and "dx[" not in text and "d1" in text
    assert dict(body.registers) == {"_r3_a_0": "P.a[i, 0]", "_r3_a_1": "P.a[i, 1]"}
    assert "P.a[j, 1] +=" in text  # the other particle's sum stays in memory
    # ... and is stored after the body's other statements, from a local computed in place
    stores = [k for k, line in enumerate(body.lines) if line.startswith("P.a[j, ")]
    assert stores == list(range(len(body.lines) - 2, len(body.lines)))
    assert all(body.lines[k].endswith(f"_j3_{n}") for n, k in enumerate(stores))
    # a field read by a pair function keeps its sums in memory
    kept = specialise(pressure_pair, 3, 2, set())
    assert kept is not None and kept.registers == () and "P.a[i, 0] -=" in "\n".join(kept.lines)
    assert field_reads(pressure_pair) == {"p_rho2", "m"}
    # what the rewrite does not understand is called as written
    assert specialise(_with_returns, 0, 2, {"a"}) is None


@pytest.mark.parametrize("preset", ["default", "seed"])
def test_written_in_bodies_give_the_called_functions_results(preset, monkeypatch):
    # The rewrite changes only the order of the floating-point sums.
    from pysph_lite.pipeline import loops

    def run():
        sim = PoiseuilleCase(preset=preset, ny=12, nx=11).build()
        dt = sim.stability_limits()["dt"]
        for _ in range(8):
            sim.step(dt)
        return sim.particles

    inlined = run()
    monkeypatch.setattr(loops, "specialise", lambda *args, **kwargs: None)
    called = run()
    assert_close(inlined, called)
    assert np.abs(called.v).max() > 0


# ---- gather phases (mirrored terms) ----------------------------------------------------
#: Every registered component that builds terms, with what it needs to be built.
TERM_GROUPS = {"density": {}, "viscosity": {"mu": 1.0}, "shifting": {}, "corrections": {}}


@pytest.mark.parametrize(("group", "name"), [(g, n) for g in TERM_GROUPS
                                             for n in registry.names(g)])
def test_mirrored_terms_gather_what_the_pair_sweep_sums(group, name):
    from pysph_lite.testing import check_mirrored

    component = registry.create(group, name, **TERM_GROUPS[group])
    done = check_mirrored(component, max_examples=2)
    if name in ("consistent_continuity", "consistent_laplacian"):  # they require the fit
        assert done == ["mirrored[dim=1]", "mirrored[dim=2]", "mirrored[dim=3]"]


def test_a_gather_lists_each_pair_from_both_ends():
    # In 3-D the default preset's density phase (the quadratic fit, 58 sums per pair) is a
    # gather: its loop makes no store into another particle's row, and its list of pairs by
    # second member is the transpose of the half list. In 2-D (22 sums) it is not.
    from pysph_lite.pipeline import loops

    assert not loops.gathers(PoiseuilleCase(ny=12, nx=11).build().model.phases["density"].terms, 2)
    sim = PoiseuilleCase(ny=12, nx=11, nz=11, dim=3).build()
    sim.step(sim.stability_limits()["dt"])
    model = sim.model
    fn = model.phases["density"].sweeps[0][0]
    src = Path(fn.py_func.__code__.co_filename).read_text()
    assert "gathered density phase" in src and "'reassoc'" in src
    assert "acc0[j" not in src and "for t in range(tbeg[i], tbeg[i + 1])" in src
    n = sim.particles.n
    beg, end = model._beg.astype(np.int64), model._end.astype(np.int64)
    first = np.repeat(np.arange(n), end - beg)
    q = np.concatenate([np.arange(b, e) for b, e in zip(beg, end, strict=True)])
    second = model._act[q].astype(np.int64)
    order = np.lexsort((first, second))  # by second member, then by first
    tbeg = model._tbeg.astype(np.int64)
    assert np.array_equal(np.diff(tbeg), np.bincount(second, minlength=n))
    assert np.array_equal(model._tk[:tbeg[-1]], first[order])
    # with the pair indices too (as in 1-D and 2-D, where the sweeps read stored geometry)
    counts = np.zeros(n + 1, np.uint64)
    counts[1:] = np.bincount(second, minlength=n)
    tq, tk = np.zeros(q.size, np.uint32), np.zeros(q.size, np.uint32)
    model._geo_mod.transpose(n, model._beg, model._end, model._act, counts, tq, tk, True)
    assert np.array_equal(counts, model._tbeg)
    assert np.array_equal(tq, q[order]) and np.array_equal(tk, first[order])
    # the fit's accumulator is one row seen by every particle (stride 0)
    fit = next(t for t in model.phases["density"].terms if t.name == "quadratic velocity fit")
    assert model._accs[fit].strides[0] == 0


def test_term_mirrored_must_be_a_flag():
    with pytest.raises(ConfigurationError, match="mirrored must be True or False, got 'yes'"):
        Term("t", "force", pair=summation_pair, mirrored="yes")
