"""Bad configuration raises ConfigurationError naming the value and what is allowed."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite import ConfigurationError, Particles, Simulation, registry
from pysph_lite.boundaries import ExtrapolatedWall, FixedWall, PeriodicBoundary
from pysph_lite.cases.poiseuille import PoiseuilleCase


def base_kwargs(n=16, dim=2):
    x = np.stack(np.meshgrid(np.arange(4.0), np.arange(4.0)), -1).reshape(-1, 2)[:n] * 0.1
    p = Particles(x=x, v=np.zeros_like(x), m=np.full(len(x), 10.0), rho=np.full(len(x), 1e3),
                  fluid=np.ones(len(x), bool))
    return dict(particles=p, kernel=registry.create("kernels", "cubic_spline", dim=dim), h=0.13,
                eos=registry.create("eos", "linear", c=1.0),
                density=registry.create("density", "summation"),
                integrator=registry.create("integrators", "leapfrog"))


def test_valid_configuration_builds():
    Simulation(**base_kwargs())


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"h": 0.0}, "Simulation.h must be a finite number > 0, got 0.0"),
        ({"h": -1.0}, "got -1.0"),
        ({"dt": -1e-3}, "Simulation.dt must be a finite number > 0"),
        ({"xsph": 1.5}, "Simulation.xsph must lie in [0, 1], got 1.5"),
        ({"kernel": "cubic"}, "Simulation.kernel must be a kernel"),
        ({"body_force": [1.0, 2.0, 3.0]}, "body_force must be 2 finite numbers"),
        ({"dt": 10.0}, "exceeds the stability limit"),
    ],
)
def test_simulation_parameters(change, message):
    kw = base_kwargs()
    kw.update(change)
    with pytest.raises(ConfigurationError) as err:
        Simulation(**kw)
    assert message in str(err.value)


def test_kernel_dimension_must_match():
    kw = base_kwargs()
    kw["kernel"] = registry.create("kernels", "cubic_spline", dim=3)
    with pytest.raises(ConfigurationError, match="kernel is 3-D but the particles are 2-D"):
        Simulation(**kw)


def test_duplicate_positions_are_refused():
    kw = base_kwargs()
    p = kw["particles"]
    p.x[3] = p.x[7]
    with pytest.raises(ConfigurationError, match="sit at the same position"):
        Simulation(**kw)


def test_particles_outside_periodic_box():
    kw = base_kwargs()
    with pytest.raises(ConfigurationError, match=r"outside the periodic interval \[0.0, 0.2\)"):
        Simulation(**kw, boundaries=[PeriodicBoundary(0, 0.0, 0.2)])


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("m", 0.0, "Particles.m must be finite and > 0"),
        ("rho", -1.0, "Particles.rho must be finite and > 0"),
        ("x", np.nan, "Particles.x is not finite for particle(s) [0]"),
    ],
)
def test_particle_values(field, value, message):
    x = np.array([[0.0, 0.0], [1.0, 0.0]])
    arrays = dict(x=x, v=np.zeros_like(x), m=np.ones(2), rho=np.ones(2), fluid=[True, True])
    arrays[field] = np.array(arrays[field], dtype=float)
    arrays[field].flat[0] = value
    with pytest.raises(ConfigurationError) as err:
        Particles(**arrays)
    assert message in str(err.value)


def test_zero_particles_and_no_fluid():
    with pytest.raises(ConfigurationError, match="N >= 1"):
        Particles(x=np.zeros((0, 2)), v=np.zeros((0, 2)), m=[], rho=[], fluid=[])
    with pytest.raises(ConfigurationError, match="no fluid particles"):
        Particles(x=[[0.0, 0.0]], v=[[0.0, 0.0]], m=[1.0], rho=[1.0], fluid=[False])


def test_walls_check_their_particles():
    kw = base_kwargs()
    with pytest.raises(ConfigurationError, match="are fluid particles"):
        Simulation(**kw, boundaries=[FixedWall(indices=[0, 1])])
    kw = base_kwargs()
    with pytest.raises(ConfigurationError, match=r"indices must lie in \[0, 16\)"):
        Simulation(**kw, boundaries=[FixedWall(indices=[99])])
    with pytest.raises(ConfigurationError, match="surface_points must have shape"):
        p = kw["particles"]
        p.fluid[:4] = False
        Simulation(**kw, boundaries=[ExtrapolatedWall(indices=[0, 1, 2, 3],
                                                     surface_points=np.zeros((3, 2)))])


def test_case_parameters():
    with pytest.raises(ConfigurationError, match=r"PoiseuilleCase\.placement must be one of"):
        PoiseuilleCase(placement="middle")
    with pytest.raises(ConfigurationError, match="unknown preset"):
        PoiseuilleCase(preset="best")
