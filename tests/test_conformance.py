"""The conformance kit over every registered density scheme, boundary and correction.

Kernels, equations of state and integrators have their own files
(test_kernels.py, test_eos.py, test_integrators.py). Components come from
the registry, so an installed plugin is checked here too.
"""

from __future__ import annotations

import pytest

from pysph_lite import registry
from pysph_lite.boundaries import PeriodicBoundary
from pysph_lite.testing import check_boundary, check_correction, check_density_scheme

#: Factories for boundaries that the kit's default factory (wall indices) cannot build.
FACTORIES = {"periodic": lambda ch: PeriodicBoundary(axis=0, lo=0.0, hi=ch.length)}
#: Polynomial degree of shear fields each built-in wall continues exactly.
REPRODUCES = {"mls_wall": 2}


@pytest.mark.parametrize("name", registry.names("density"))
def test_density_scheme_contract(name):
    check_density_scheme(name)


@pytest.mark.parametrize("name", registry.names("boundaries"))
def test_boundary_contract(name):
    check_boundary(name, factory=FACTORIES.get(name), reproduces=REPRODUCES.get(name))


@pytest.mark.parametrize("name", registry.names("corrections"))
def test_correction_contract(name):
    check_correction(name)


def test_the_pytest_plugin_fixture(check_conformance):
    # The fixture the pytest11 entry point provides dispatches to the group's check.
    assert "normalisation[dim=2]" in check_conformance("kernels", "cubic_spline", dims=(2,),
                                                        max_examples=3)
    with pytest.raises(ValueError, match="no conformance check for group 'cases'"):
        check_conformance("cases", "poiseuille")
