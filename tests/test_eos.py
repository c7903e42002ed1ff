"""Equations of state: monotone, and p -> ρ -> p round trips where the inverse exists."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pysph_lite import registry
from pysph_lite.errors import ConfigurationError

EOS = registry.names("eos")
speeds = st.floats(1e-7, 1e3)
rho0s = st.floats(1.0, 1e4)
ratios = st.lists(st.floats(0.5, 2.0), min_size=2, max_size=40)


@pytest.mark.parametrize("name", EOS)
@given(c=speeds, rho0=rho0s, r=ratios)
def test_monotone(name, c, rho0, r):
    eos = registry.create("eos", name, c=c, rho0=rho0)
    rho = np.sort(np.asarray(r)) * rho0
    p = eos.pressure(rho)
    assert np.all(np.diff(p) >= -1e-12 * np.max(np.abs(p)))
    assert np.all(eos.sound_speed(rho) > 0)


@pytest.mark.parametrize("name", EOS)
@given(c=speeds, rho0=rho0s, r=ratios)
def test_round_trip(name, c, rho0, r):
    eos = registry.create("eos", name, c=c, rho0=rho0)
    if not eos.has_inverse:
        pytest.skip(f"{name} declares no inverse")
    rho = np.asarray(r) * rho0
    p = eos.pressure(rho)
    np.testing.assert_allclose(eos.density(p), rho, rtol=1e-9)
    np.testing.assert_allclose(eos.pressure(eos.density(p)), p,
                               rtol=1e-9, atol=1e-9 * np.max(np.abs(p)))


@pytest.mark.parametrize("name", EOS)
def test_sound_speed_is_slope(name):
    # c² = dp/dρ at ρ0, by central difference
    eos = registry.create("eos", name, c=3.0, rho0=1000.0)
    d = 1e-3
    slope = (eos.pressure(1000.0 + d) - eos.pressure(1000.0 - d)) / (2 * d)
    assert float(eos.sound_speed(np.array(1000.0))) ** 2 == pytest.approx(float(slope), rel=1e-6)


def test_paper_eos():
    eos = registry.create("eos", "isothermal", c=np.sqrt(5e-12))
    assert float(eos.pressure(1000.0)) == pytest.approx(5e-9)


@pytest.mark.parametrize("name", EOS)
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_sound_speed(name, bad):
    with pytest.raises(ConfigurationError, match="c must be"):
        registry.create("eos", name, c=bad)
