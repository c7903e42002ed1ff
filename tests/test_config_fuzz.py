"""Random bad configurations raise ConfigurationError, never another exception."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pysph_lite import ConfigurationError, Particles, Simulation, config, registry
from pysph_lite.boundaries import ExtrapolatedWall, FixedWall, PeriodicBoundary
from pysph_lite.checkpoint import Checkpointer
from pysph_lite.io import SnapshotWriter

VALID = {
    "case": {"name": "poiseuille", "preset": "default", "parameters": {"ny": 11, "nx": 11}},
    "run": {"t_end": 0.05},
    "output": {"plot": False},
}

text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
junk = st.one_of(text, st.booleans(), st.lists(st.integers(-3, 3), max_size=3),
                 st.dictionaries(st.sampled_from("abc"), st.integers(), max_size=2))
not_bool = st.one_of(text, st.integers(), st.floats(), st.lists(st.booleans(), max_size=2))
bad_positive = st.one_of(st.floats(max_value=0.0), st.just(math.nan), st.just(math.inf), junk)


def bad_int(lo: int):
    return st.one_of(st.integers(max_value=lo - 1), st.floats(allow_nan=True), text,
                     st.booleans())


def bad_name(group: str):
    return st.one_of(text.filter(lambda s: s not in registry.names(group)), st.integers(),
                     st.booleans())


bad_unit = st.one_of(st.floats(min_value=1.0, exclude_min=True),
                     st.floats(max_value=0.0, exclude_max=True), st.just(math.nan), junk)


def bad_band(v) -> bool:
    try:
        lo, hi = (float(b) for b in v)
    except (TypeError, ValueError):
        return True
    return not 0 < lo < 1 < hi < math.inf


def unknown_key(allowed):
    return st.from_regex(r"[a-z_]{1,10}", fullmatch=True).filter(lambda k: k not in allowed)


# (path into the configuration, strategy of a bad value there)
CASE_PARAMETERS = {
    "ny": bad_int(3), "nx": bad_int(1), "layers": bad_int(1),
    "l": bad_positive, "rho0": bad_positive, "nu": bad_positive, "F": bad_positive,
    "h_factor": bad_positive, "c": bad_positive, "dt": bad_positive,
    "kernel": bad_name("kernels"), "density": bad_name("density"), "eos": bad_name("eos"),
    "viscosity": bad_name("viscosity"), "integrator": bad_name("integrators"),
    "wall": st.one_of(bad_name("boundaries"), st.just("periodic")),
    "placement": text.filter(lambda s: s not in ("staggered", "on-wall")),
    "xsph": bad_unit,
}
MUTATIONS = [
    *[(("case", "parameters", k), s) for k, s in CASE_PARAMETERS.items()],
    (("case", "preset"), st.one_of(text.filter(lambda s: s not in ("default", "seed")), junk)),
    (("case", "name"), bad_name("cases")),
    (("case", "parameters"), st.one_of(text, st.integers())),
    (("components", "viscosity", "mu"), bad_positive),
    (("components", "viscosity", "eta"), bad_positive),
    (("components", "viscosity", "name"), bad_name("viscosity")),
    (("components", "eos", "c"), bad_positive),
    (("components", "eos", "rho0"), bad_positive),
    (("components", "kernel", "dim"),
     st.one_of(st.sampled_from([0, 1, 3, 4, -2]), st.integers(min_value=4), text,
               st.booleans())),
    (("components", "integrator", "predict"), not_bool),
    (("components", "density", "name"), bad_name("density")),
    (("components", "viscosity"), st.one_of(text, st.integers())),
    (("simulation", "dt"), st.one_of(bad_positive, st.floats(min_value=1.0, max_value=1e6))),
    (("simulation", "allow_unstable_dt"), not_bool.filter(lambda v: not isinstance(v, bool))),
    (("simulation", "cfl"), bad_positive),
    (("simulation", "viscous_factor"), bad_positive),
    (("simulation", "force_factor"), bad_positive),
    (("simulation", "skin"), st.one_of(st.floats(max_value=0.0, exclude_max=True),
                                       st.just(math.nan), st.just(math.inf), junk)),
    (("simulation", "xsph"), bad_unit),
    (("simulation", "check_every"), bad_int(1)),
    (("simulation", "density_band"),
     st.one_of(st.lists(st.floats(), min_size=0, max_size=3), text, st.just(True),
               st.floats()).filter(bad_band)),
    (("simulation", "bounds"),
     st.one_of(text, st.floats(), st.just(True), st.lists(st.floats(), max_size=3),
               st.just([[0.0, 0.0], [1e-9, 1e-9]]), st.just([[0.0, 1.0], [1.0, 0.0]]))),
    (("simulation", "body_force"),
     st.one_of(text, st.lists(st.floats(allow_nan=False), min_size=3, max_size=3),
               st.just([math.nan, 0.0]), st.just([1.0]))),
    (("run", "t_end"), bad_positive),
    (("run", "report_times"), st.one_of(text, st.lists(bad_positive, min_size=1, max_size=3),
                                        st.just([1.0, 2.0]))),
    (("output", "plot"), not_bool),
    (("output", "directory"), st.one_of(st.integers(), st.just(""), st.booleans())),
    (("output", "snapshots", "every"), bad_int(1)),
    (("output", "snapshots", "times"), st.one_of(text, st.lists(bad_positive, min_size=1,
                                                                max_size=2))),
    (("output", "snapshots", "fields"),
     st.one_of(text, st.lists(text.filter(lambda s: s not in ("v", "rho", "p", "m")),
                              min_size=1, max_size=2))),
    (("output", "snapshots", "formats"),
     st.one_of(st.just([]), st.lists(text.filter(lambda s: s not in ("npz", "vtk")),
                                     min_size=1, max_size=2))),
    (("output", "snapshots", "directory"),
     st.sampled_from(["../x", "/tmp/x", "a/../../b", "..", "~/x", ""])),
    (("output", "snapshots", "prefix"),
     st.sampled_from(["../x", "a/b", "", ".hidden", "x\x00y"])),
    (("output", "snapshots", "initial"), not_bool),
    (("checkpoint", "every_steps"), bad_int(1)),
    (("checkpoint", "every_seconds"), bad_positive),
    (("checkpoint",), st.one_of(st.just({}), text)),
]
LEVELS = {
    (): config.TOP_KEYS, ("case",): config.CASE_KEYS, ("run",): config.RUN_KEYS,
    ("simulation",): config.SIMULATION_KEYS, ("output",): config.OUTPUT_KEYS,
    ("output", "snapshots"): config.SNAPSHOT_KEYS, ("checkpoint",): config.CHECKPOINT_KEYS,
    ("components",): tuple(config.COMPONENTS), ("case", "parameters"): (
        "ny", "nx", "l", "rho0", "nu", "F", "kernel", "h_factor", "density", "eos", "c",
        "viscosity", "wall", "placement", "xsph", "integrator", "layers", "dt"),
    ("components", "viscosity"): ("name", "mu", "eta"),
}


def place(data: dict, path: tuple, value) -> dict:
    data = copy.deepcopy(data)
    node = data
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    if path[:2] == ("output", "snapshots") and "formats" not in node:
        node["formats"] = ["npz"]
    return data


def check(data: dict, through_toml: bool) -> None:
    """``data`` must be refused with ConfigurationError (any other exception fails)."""
    with pytest.raises(ConfigurationError):
        if through_toml:
            try:
                text = config.dumps(data)
            except (TypeError, ValueError):  # not representable in TOML: try the dict
                text = None
            if text is not None:
                config.loads(text).build()
                return
        config.RunConfig.parse(data).build()


def test_the_valid_base_builds():
    _, sim = config.RunConfig.parse(VALID).build()
    assert sim.particles.n_fluid == 121


@pytest.mark.parametrize(("path", "strategy"), MUTATIONS,
                         ids=[".".join(p) for p, _ in MUTATIONS])
@settings(max_examples=15)
@given(data=st.data(), through_toml=st.booleans())
def test_a_bad_value_anywhere_raises_configuration_error(path, strategy, data, through_toml):
    check(place(VALID, path, data.draw(strategy)), through_toml)


@pytest.mark.parametrize("level", sorted(LEVELS), ids=lambda lv: ".".join(lv) or "top")
@settings(max_examples=5)
@given(data=st.data())
def test_an_unknown_key_anywhere_raises_configuration_error(level, data):
    key = data.draw(unknown_key(LEVELS[level]))
    with pytest.raises(ConfigurationError, match=r"unknown key|no parameter"):
        config.RunConfig.parse(place(VALID, (*level, key), 1)).build()


@settings(max_examples=100)
@given(text)
def test_random_text_is_not_a_configuration(source):
    with pytest.raises(ConfigurationError):
        config.loads(source)


# ---- the Python API: every public constructor refuses bad values the same way ---------
def _particles(**change):
    x = (np.stack(np.meshgrid(np.arange(4.0), np.arange(4.0)), -1).reshape(-1, 2) + 0.5) * 0.1
    arrays = dict(x=x, v=np.zeros_like(x), m=np.full(16, 10.0), rho=np.full(16, 1e3),
                  fluid=np.ones(16, bool))
    arrays.update(change)
    return Particles(**arrays)


def _simulation(**change):
    kw = dict(particles=_particles(), kernel=registry.create("kernels", "cubic_spline", dim=2),
              h=0.13, eos=registry.create("eos", "linear", c=1.0),
              density=registry.create("density", "summation"),
              integrator=registry.create("integrators", "leapfrog"))
    kw.update(change)
    return Simulation(**kw)


bad_array = st.one_of(text, st.just([[1.0, 2.0], [3.0]]), st.just({"a": 1}), st.integers(),
                      st.just([[math.nan, 0.0]] * 16), st.just(np.zeros((0, 2))),
                      st.just(np.zeros((16, 4))))
API = [
    (lambda v: _particles(x=v), bad_array),
    (lambda v: _particles(v=v), bad_array),
    (lambda v: _particles(m=v), st.one_of(bad_array, st.just(np.zeros(16)),
                                          st.just(np.full(16, -1.0)))),
    (lambda v: _particles(rho=v), st.one_of(bad_array, st.just(np.full(16, math.inf)))),
    (lambda v: _particles(fluid=v), st.one_of(text, st.just([2] * 16), st.just([0.5] * 16),
                                              st.just([False] * 16))),
    (lambda v: _simulation(particles=_particles(x=np.zeros((16, 2)) + v)),  # duplicates
     st.floats(-1.0, 1.0)),
    (lambda v: _simulation(h=v), bad_positive),
    (lambda v: _simulation(dt=v), st.one_of(bad_positive, st.floats(10.0, 1e9))),
    (lambda v: _simulation(cfl=v), bad_positive),
    (lambda v: _simulation(skin=v), st.one_of(st.floats(max_value=-1e-9), junk)),
    (lambda v: _simulation(xsph=v), bad_unit),
    (lambda v: _simulation(check_every=v), bad_int(1)),
    (lambda v: _simulation(density_band=v), st.one_of(text, st.just((2.0, 3.0)), st.floats())),
    (lambda v: _simulation(bounds=v), st.one_of(text, st.just(([0.2, 0.2], [1.0, 1.0])))),
    (lambda v: _simulation(body_force=v), st.one_of(text, st.just([1.0, 2.0, 3.0]))),
    (lambda v: _simulation(allow_unstable_dt=v), st.one_of(text, st.integers())),
    (lambda v: _simulation(kernel=v), st.one_of(text, st.integers(),
                                                st.just(registry.create("kernels",
                                                                        "cubic_spline", dim=3)))),
    (lambda v: _simulation(eos=v), st.one_of(text, st.integers())),
    (lambda v: _simulation(boundaries=v), st.one_of(st.integers(), st.just([1, 2]))),
    (lambda v: _simulation(boundaries=[PeriodicBoundary(0, 0.0, v)]),
     st.floats(0.05, 0.35)),  # particles outside, or shorter than the interaction range
    (lambda v: registry.create("kernels", "cubic_spline", dim=v),
     st.one_of(st.sampled_from([0, 4, -1, True, "2"]), st.floats(2.5, 3.5))),
    (lambda v: registry.create("eos", "tait", c=1.0, gamma=v), bad_positive),
    (lambda v: registry.create("eos", "isothermal", c=v), bad_positive),
    (lambda v: registry.create("viscosity", "morris", mu=1e-3, eta=v), bad_positive),
    (lambda v: registry.create("viscosity", "strain_rate", mu=v), bad_positive),
    (lambda v: registry.create("integrators", "leapfrog", predict=v), not_bool),
    (lambda v: registry.create("boundaries", v), bad_name("boundaries")),
    (lambda v: PeriodicBoundary(axis=v, lo=0.0, hi=1.0), bad_int(0)),
    (lambda v: PeriodicBoundary(axis=0, lo=v, hi=1.0), st.one_of(st.floats(1.0), junk)),
    (lambda v: FixedWall(indices=v), st.one_of(text, st.just([]), st.just([0.5]))),
    (lambda v: FixedWall(indices=[0], velocity=v),
     st.one_of(text, st.just("1"), st.just([math.nan, 0.0]), st.just([[1.0], [2.0, 3.0]]))),
    (lambda v: ExtrapolatedWall(indices=[0], surface_points=v),
     st.one_of(text, st.just([math.nan, 1.0]), st.just([[math.inf, 0.0]]))),
    (lambda v: SnapshotWriter("out", every=v), bad_int(1)),
    (lambda v: Checkpointer("c.npz", every_seconds=v), bad_positive),
]


@pytest.mark.parametrize("index", range(len(API)))
@settings(max_examples=10)
@given(data=st.data())
def test_public_constructors_raise_configuration_error(index, data):
    build, values = API[index]
    with pytest.raises(ConfigurationError):
        build(data.draw(values))
