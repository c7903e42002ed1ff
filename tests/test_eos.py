"""Every registered equation of state against its contract, by the conformance kit.

Monotone, finite, sound speed equal to sqrt(dp/dρ) across [0.5, 2] ρ0,
p -> ρ -> p round trips where the inverse exists, bad sound speeds refused
(:mod:`pysph_lite.testing.eos`).
"""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite import registry
from pysph_lite.testing import EOS_CHECKS, check_eos

EOS = registry.names("eos")


@pytest.mark.parametrize("name", EOS)
@pytest.mark.parametrize("check", EOS_CHECKS)
def test_eos_contract(name, check):
    check_eos(name, checks=[check])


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
