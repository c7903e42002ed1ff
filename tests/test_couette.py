"""Start-up Couette flow: exact solution, moving wall, runs against the exact solution."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite.cases.couette import REPORT_TIMES, CouetteCase, couette_velocity
from pysph_lite.runner import run_case

L, NU, U = 1e-3, 1e-6, 2.5e-5


def exact(y, t):
    return couette_velocity(y, t, l=L, nu=NU, U=U)


def test_exact_solution_satisfies_the_pde_and_boundary_conditions():
    # v_t = ν v_yy inside, v(0) = 0, v(l) = U, v -> 0 inside as t -> 0+, v -> U y/l.
    y = np.linspace(0.05, 0.95, 19) * L
    for t in (0.01, 0.05, 0.3):
        dt, dy = 1e-6, 1e-6
        vt = (exact(y, t + dt) - exact(y, t - dt)) / (2 * dt)
        vyy = (exact(y + dy, t) - 2 * exact(y, t) + exact(y - dy, t)) / dy**2
        assert np.max(np.abs(vt - NU * vyy)) < 1e-4 * U / 0.1
    ends = exact(np.array([0.0, L]), 0.1)
    assert abs(ends[0]) < 1e-12 * U and abs(ends[1] - U) < 1e-12 * U
    assert np.max(np.abs(exact(y[:-3], 1e-7))) < 1e-6 * U
    np.testing.assert_allclose(exact(y, 30.0), U * y / L, atol=1e-12 * U)
    # the first term's sign: the flow starts at the moving plate, so v >= 0 everywhere
    assert np.all(exact(y, 0.0225) >= -1e-13 * U)


def test_moving_wall_particles_travel_with_the_plate():
    case = CouetteCase(ny=21, nx=11)
    sim = case.build()
    upper = sim.boundaries[2]
    x0 = sim.particles.x[upper.indices, 0].copy()
    sim.run(0.05)
    moved = (sim.particles.x[upper.indices, 0] - x0) % case.length
    np.testing.assert_allclose(moved, U * 0.05, rtol=1e-9)
    lower = sim.boundaries[1]
    np.testing.assert_allclose(sim.particles.v[upper.indices][:, 1], 0.0, atol=1e-12 * U)
    assert np.all(sim.particles.x[lower.indices, 1] < 0)


def test_default_preset_transient_at_the_papers_resolution():
    # The acceptance bar: L2 <= 0.1 % of U at ny = 41 (the preset reaches about a third).
    summary = run_case(CouetteCase(), t_end=0.045)
    assert [round(e["t"], 6) for e in summary["errors"]] == list(REPORT_TIMES[:2])
    for e in summary["errors"]:
        assert e["l2"] <= 1e-3, e


@pytest.mark.slow
def test_default_preset_reaches_the_linear_profile():
    # At ny = 21 the steady linear profile is an exact discrete equilibrium of the
    # default preset, so by t = 1 s only the decaying first mode (3e-5 U) and its
    # small decay-rate error remain: 1e-4 U is far below what a slipping or
    # zero-gradient wall gives (of order 10 %).
    summary = run_case(CouetteCase(ny=21, nx=11), t_end=1.0)
    assert summary["errors"][-1]["l2"] < 1e-4, summary["errors"][-1]
    assert all(e["l2"] < 4e-3 for e in summary["errors"])
