"""The Runge-Kutta plugin passes pysph_lite's integrator conformance checks and works by name."""

from __future__ import annotations

import attrs
import pytest
from pysph_lite import registry
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.runner import run_case
from pysph_lite.testing import ConformanceError, check_integrator

from pysph_lite_rk import RK4, SSPRK3


@pytest.mark.parametrize("name", ["rk4", "ssprk3"])
def test_conforms(name):
    check_integrator(name)


def test_registered_from_this_distribution():
    entries = {e.name: e for e in registry.entries("integrators")}
    assert entries["rk4"].cls is RK4 and entries["ssprk3"].cls is SSPRK3
    assert {entries[n].distribution for n in ("rk4", "ssprk3")} == {"pysph-lite-rk"}


def test_a_wrong_tableau_is_caught():
    # Heun's second-order weights under a class that declares order 3.
    @attrs.define
    class NotThird(SSPRK3):
        A = ((), (1.0,), (0.0, 0.0))
        b = (0.5, 0.5, 0.0)

    with pytest.raises(ConformanceError, match=r"observed order 2\.\d\d .* declares order 3"):
        check_integrator(NotThird, checks=["order"])


@pytest.mark.parametrize("integrator", ["rk4", "ssprk3"])
def test_poiseuille_with_runge_kutta(integrator):
    # The same case and step size as with the leapfrog: the spatial error dominates,
    # so the errors agree with the leapfrog's to within a small fraction of v0.
    ref = run_case(PoiseuilleCase(ny=21, nx=11), t_end=0.045)["errors"][-1]["l2"]
    got = run_case(PoiseuilleCase(ny=21, nx=11, integrator=integrator),
                   t_end=0.045)["errors"][-1]["l2"]
    assert got < 0.01
    assert abs(got - ref) < 1e-3, (got, ref)
