"""The seed paper's case: exact solution, discrete equilibrium, runs against the exact solution."""

from __future__ import annotations

import numpy as np
import pytest

from pysph_lite.cases.poiseuille import REPORT_TIMES, PoiseuilleCase, poiseuille_velocity
from pysph_lite.runner import run_case

L, NU, F = 1e-3, 1e-6, 2e-4
V0 = F * L * L / (8 * NU)


def exact(y, t):
    return poiseuille_velocity(y, t, l=L, nu=NU, F=F)


def test_exact_solution_satisfies_the_pde():
    # v_t = ν v_yy + F inside, v = 0 on the plates, v = 0 at t = 0 (checked at t -> 0+).
    y = np.linspace(0.05, 0.95, 19) * L
    for t in (0.01, 0.05, 0.3):
        dt, dy = 1e-6, 1e-6
        vt = (exact(y, t + dt) - exact(y, t - dt)) / (2 * dt)
        vyy = (exact(y + dy, t) - 2 * exact(y, t) + exact(y - dy, t)) / dy**2
        assert np.max(np.abs(vt - NU * vyy - F)) < 1e-4 * F
    assert np.max(np.abs(exact(np.array([0.0, L]), 0.1))) < 1e-13 * V0
    assert np.max(np.abs(exact(y, 1e-7))) < 1e-3 * V0


def test_exact_solution_published_values():
    # Centre-line velocities of METHOD.md (Morris et al. 1997's times), as fractions of v0.
    centre = [exact(np.array([L / 2]), t)[0] / V0 for t in REPORT_TIMES[:3]]
    np.testing.assert_allclose(centre, [0.1786, 0.3388, 0.6600], atol=6e-5)
    y = np.linspace(0, L, 11)
    np.testing.assert_allclose(exact(y, 20.0), F / (2 * NU) * y * (L - y), atol=1e-12 * V0)


def test_steady_profile_is_a_discrete_equilibrium():
    # With the consistent operators and quadratic wall extrapolation, the exact
    # steady profile must give zero acceleration everywhere, F + ν ∇²v = 0, to
    # round-off (1e-10 F: the 5 x 5 least-squares solves lose a few digits). The
    # Morris preset leaves the kernel's lattice-sum error (about 2.5e-4 F for the
    # cubic B-spline at h = 2.2 Δ); zero-velocity walls are off by O(F).
    case = PoiseuilleCase()
    sim = case.build()
    p = sim.particles
    p.v[p.fluid, 0] = F / (2 * NU) * p.x[p.fluid, 1] * (L - p.x[p.fluid, 1])
    a = sim.accelerations().dvdt
    assert np.max(np.abs(a[p.fluid, 0])) < 1e-10 * F
    morris = PoiseuilleCase(preset="morris").build()
    q = morris.particles
    q.v[q.fluid, 0] = F / (2 * NU) * q.x[q.fluid, 1] * (L - q.x[q.fluid, 1])
    residual = np.max(np.abs(morris.accelerations().dvdt[q.fluid, 0]))
    assert 1e-5 * F < residual < 5e-3 * F
    seed = PoiseuilleCase(preset="seed", placement="staggered").build()
    q = seed.particles
    q.v[q.fluid, 0] = F / (2 * NU) * q.x[q.fluid, 1] * (L - q.x[q.fluid, 1])
    assert np.max(np.abs(seed.accelerations().dvdt[q.fluid, 0])) > 0.1 * F


def test_wall_extrapolation_reproduces_quadratics():
    case = PoiseuilleCase()
    sim = case.build()
    p = sim.particles
    wall = sim.boundaries[1]
    rng = np.random.default_rng(1)
    c = rng.normal(size=(2, 5))

    def field(x):
        # A general quadratic vanishing on the lower plate (y = 0).
        X, Y = x[:, 0] / L, x[:, 1] / L
        return np.stack([c[k, 0] * Y + c[k, 1] * Y * Y + c[k, 2] * X * Y for k in range(2)], 1)

    p.v[p.fluid] = field(p.x[p.fluid])
    sim.accelerations()
    # Lower-plate virtual particles whose fit region does not cross the periodic
    # seam (where the non-periodic test field jumps): the constrained fit is exact.
    xw = p.x[wall.indices]
    reach = sim.kernel.radius(sim.h)
    inner = (xw[:, 1] < 0) & (xw[:, 0] > reach) & (xw[:, 0] < case.length - reach)
    lower = wall.indices[inner]
    assert lower.size >= 20
    np.testing.assert_allclose(p.v[lower], field(p.x[lower]), atol=1e-9 * np.abs(c).max())


@pytest.mark.parametrize("preset", ["default"])
def test_default_preset_matches_exact_solution_to_steady_state(preset):
    # The acceptance bar: L2 <= 0.1 % and Linf <= 0.3 % of v0 at the four report
    # times at the paper's resolution (the preset reaches about a fifth of it). The
    # steady state is an exact discrete equilibrium, so at t = 1 s only the decaying
    # first mode's error is left (about 1e-6 v0); 1e-4 is a bound that the lattice
    # error of the Morris preset (2.5e-4) already fails.
    summary = run_case(PoiseuilleCase(preset=preset), t_end=1.0)
    assert [round(e["t"], 6) for e in summary["errors"]] == list(REPORT_TIMES)
    for e in summary["errors"]:
        assert e["l2"] <= 0.001 and e["linf"] <= 0.003, e
    assert summary["errors"][-1]["l2"] < 1e-4


def test_seed_walls_fixed_matches_exact_solution():
    # The paper's own equations with walls that continue velocity and strain rate:
    # L2 <= 0.5 %, Linf <= 1 % of v0 at every report time, a hundred times below the
    # error of the literal reading (49 % / 115 %); it reaches 0.24 % / 0.33 %.
    summary = run_case(PoiseuilleCase(preset="seed-walls-fixed"), t_end=1.0)
    for e in summary["errors"]:
        assert e["l2"] <= 5e-3 and e["linf"] <= 1e-2, e


def test_error_falls_as_spacing_is_halved():
    # Halving Δ at fixed h/Δ lowers the error (t = 0.045 s, ny = 11, 21, 41).
    errs = []
    for ny in (11, 21, 41):
        s = run_case(PoiseuilleCase(ny=ny, nx=max(11, ny // 2)), t_end=0.045)
        errs.append(s["errors"][-1]["l2"])
    assert errs[0] > errs[1] > errs[2], errs


def test_seed_preset_runs_stably_to_steady_state():
    # The literal method is far from the exact solution (reported in the
    # README), but it must stay bounded and finite to t = 1 s.
    case = PoiseuilleCase(preset="seed")
    summary = run_case(case, t_end=1.0)
    assert summary["status"] == "completed"
    assert all(np.isfinite(e["l2"]) for e in summary["errors"])
    sim_v = summary["errors"][-1]["linf"]
    assert sim_v < 3.0
