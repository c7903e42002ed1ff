"""Integrators: observed order of accuracy, and leapfrog's bounded energy error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pysph_lite import registry
from pysph_lite.integrators import Rates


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


def final_error(name, dt, gamma, T=5.0):
    sys_ = Oscillator(gamma=gamma)
    integ = registry.create("integrators", name)
    n = round(T / dt)
    for _ in range(n):
        integ.step(sys_, dt, sys_)
    return abs(sys_.x[0, 0] - sys_.exact(n * dt))


@pytest.mark.parametrize("name", registry.names("integrators"))
@pytest.mark.parametrize("gamma", [0.0, 0.3])
def test_observed_order(name, gamma):
    # Halving dt three times: the error ratio tends to 2^order. The observed
    # order must reach the declared one within 0.2 (asymptotic regime at
    # ω dt <= 0.05).
    cls = registry.get("integrators", name)
    errs = [final_error(name, dt, gamma) for dt in (0.05, 0.025, 0.0125)]
    orders = [math.log2(errs[k] / errs[k + 1]) for k in range(2)]
    assert orders[-1] > cls.order - 0.2, (name, errs, orders)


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


def test_state_dict_round_trip():
    a, b = Oscillator(gamma=0.2), Oscillator(gamma=0.2)
    ia = registry.create("integrators", "leapfrog")
    for _ in range(10):
        ia.step(a, 0.01, a)
    b.x, b.v = a.x.copy(), a.v.copy()
    ib = registry.create("integrators", "leapfrog")
    ib.load_state_dict(ia.state_dict())
    for _ in range(10):
        ia.step(a, 0.01, a)
        ib.step(b, 0.01, b)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)


def test_incomplete_integrator_cannot_be_instantiated():
    from pysph_lite.integrators import Integrator

    class NoStep(Integrator):
        order = 1

    with pytest.raises(TypeError):
        NoStep()
