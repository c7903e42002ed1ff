"""Integrators: the conformance kit's contract (order, evaluations, restarts), and the
symplectic schemes' bounded energy error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pysph_lite import registry
from pysph_lite.integrators import Rates
from pysph_lite.testing import INTEGRATOR_CHECKS, check_integrator


class Oscillator:
    """x'' = -ω² x - γ x' as a one-particle system; γ > 0 makes the force velocity-dependent."""

    def __init__(self, omega=1.0, gamma=0.0):
        self.omega, self.gamma = omega, gamma
        self.x = np.array([[1.0]])
        self.v = np.array([[0.0]])
        self.rho = np.array([1.0])

    def accelerations(self, state):
        return Rates(-self.omega**2 * state.x - self.gamma * state.v)

    def drift_velocity(self, state):
        return state.v.copy()

    def exact(self, t):
        w, g = self.omega, self.gamma
        wd = math.sqrt(w * w - g * g / 4)
        return math.exp(-g * t / 2) * (math.cos(wd * t) + g / (2 * wd) * math.sin(wd * t))


@pytest.mark.parametrize("name", registry.names("integrators"))
@pytest.mark.parametrize("check", INTEGRATOR_CHECKS)
def test_integrator_contract(name, check):
    # Order in x, v and ρ on a multi-particle 2-D system, evaluations per step,
    # ρ untouched without a density rate, exact restarts
    # (pysph_lite.testing.integrators).
    check_integrator(name, checks=[check])


@pytest.mark.parametrize("name", ["leapfrog", "verlet"])
def test_symplectic_energy_bounded(name):
    # A symplectic scheme conserves a shadow energy: the true energy error of
    # leapfrog on x'' = -ω²x oscillates with amplitude (ω dt)²/4 and does not
    # drift. Check the bound (with 20 % margin) over 1000 periods, and that
    # the last 100 periods are no worse than the first 100.
    sys_ = Oscillator()
    integ = registry.create("integrators", name)
    dt = 0.1
    e0 = 0.5
    n = int(1000 * 2 * math.pi / dt)
    errs = np.empty(n)
    for k in range(n):
        integ.step(sys_, dt, sys_)
        errs[k] = abs(0.5 * sys_.v[0, 0] ** 2 + 0.5 * sys_.x[0, 0] ** 2 - e0) / e0
    assert errs.max() < 1.2 * dt**2 / 4
    block = n // 10
    assert errs[-block:].max() < 1.05 * errs[:block].max()


def test_incomplete_integrator_cannot_be_instantiated():
    from pysph_lite.integrators import Integrator

    class NoStep(Integrator):
        order = 1

    with pytest.raises(TypeError):
        NoStep()
