"""Open boundaries: particle exchange and mass bookkeeping, the open start-up Poiseuille
channel against the exact series, a pressure pulse leaving through the non-reflecting outlet,
and restarts that continue bit for bit while particles are created and removed."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest

import pysph_lite as sl
from pysph_lite.boundaries.open import (
    NonReflectingOutlet,
    ParabolicProfile,
    PressureBoundary,
    VelocityInlet,
)
from pysph_lite.cases.poiseuille_open import OpenPoiseuilleCase
from pysph_lite.cli import main
from pysph_lite.errors import ConfigurationError
from pysph_lite.particles import MassLedger, NewParticles, ParticleChange, apply_changes
from pysph_lite.testing.flows import acoustic_pulse

#: A fast open channel (v0 = 12.5 mm/s, Re = 12.5, Mach 0.025): a column of particles
#: crosses each face every 10 ms, so a short run creates, hands over and deletes particles.
FAST = {"ny": 8, "nx": 16, "F": 0.1, "c": 0.5, "kernel": "cubic_spline"}


def _particles(n: int = 6) -> sl.Particles:
    x = np.column_stack([np.arange(n, dtype=float), np.zeros(n)])
    fluid = np.array([False, True, True, True, True, False])[:n]
    return sl.Particles(x=x, v=np.zeros_like(x), m=np.arange(1.0, n + 1.0),
                        rho=np.ones(n), fluid=fluid)


def test_apply_changes_renumbers_and_the_ledger_balances():
    p = _particles()
    ledger = MassLedger.start(p)
    assert ledger.initial == 2 + 3 + 4 + 5
    new = NewParticles(x=[[9.0, 0.0]], v=[[1.0, 0.0]], m=[7.0], rho=[1.0], p=[0.0])
    inlet = ParticleChange(release=[0], add=new)       # particle 0 joins the fluid
    outlet = ParticleChange(claim=[4], remove=[5])     # 4 leaves the fluid, 5 is deleted
    changes = [inlet, outlet]
    ledger.record(p.m, changes)
    r = apply_changes(p, changes)
    # kept particles keep their order; the new one is appended
    assert r.n == 6 and r.kept.tolist() == [0, 1, 2, 3, 4]
    assert r.new_index.tolist() == [0, 1, 2, 3, 4, -1]
    assert r.added[0].tolist() == [5] and r.added[1].size == 0
    assert p.fluid.tolist() == [True, True, True, True, False, False]
    assert p.m.tolist() == [1, 2, 3, 4, 5, 7]
    rep = ledger.report(p)
    assert rep["inflow"] == 1.0 and rep["outflow"] == 5.0 and rep["deleted"] == 6.0
    assert rep["created"] == 7.0
    # fluid now: 1 + 2 + 3 + 4 = 10 = initial 14 + inflow 1 - outflow 5, exactly
    assert rep["fluid_now"] == 10.0 and rep["imbalance"] == 0.0
    with pytest.raises(ConfigurationError, match="deleted"):
        r.indices([5])


def test_apply_changes_refuses_inconsistent_changes():
    p = _particles()
    with pytest.raises(ConfigurationError, match="not fluid"):
        apply_changes(p, [ParticleChange(claim=[0])])
    with pytest.raises(ConfigurationError, match="two boundaries"):
        apply_changes(p, [ParticleChange(remove=[5]), ParticleChange(remove=[5])])
    with pytest.raises(ConfigurationError, match="no fluid particle"):
        apply_changes(p, [ParticleChange(claim=[1, 2, 3, 4])])
    # a released particle must be a buffer particle, and released once, and kept
    with pytest.raises(ConfigurationError, match="fluid already"):
        apply_changes(p, [ParticleChange(release=[1])])
    with pytest.raises(ConfigurationError, match="released and deleted"):
        apply_changes(p, [ParticleChange(release=[0], remove=[0])])
    with pytest.raises(ConfigurationError, match="two boundaries"):
        apply_changes(p, [ParticleChange(release=[0]), ParticleChange(release=[0])])


def test_open_boundaries_refuse_bad_input():
    p = _particles()
    with pytest.raises(ConfigurationError, match="normal must not be zero"):
        PressureBoundary([0], (0.0, 0.0), (0.0, 0.0), 1.0)
    bc = PressureBoundary([1], (0.5, 0.0), (1.0, 0.0), 1.0)
    with pytest.raises(ConfigurationError, match="fluid particles"):
        bc.prepare(p)
    bc = PressureBoundary([5], (0.5, 0.0), (1.0, 0.0), 1.0)
    with pytest.raises(ConfigurationError, match="outside the buffer"):
        bc.prepare(p)
    with pytest.raises(ConfigurationError, match="profile"):
        VelocityInlet([0], (0.5, 0.0), (1.0, 0.0), 1.0, profile="fast")
    prof = ParabolicProfile(U_max=0.3, H=0.41, ramp=1.0)
    y = np.array([[0.0, 0.0], [0.0, 0.205], [0.0, 0.41]])
    assert prof(y, 2.0)[:, 0] == pytest.approx([0.0, 0.3, 0.0])
    assert prof(y, 0.5)[1, 0] == pytest.approx(0.15)  # half-way up the cosine ramp


def test_mass_bookkeeping_of_a_run_with_crossings(tmp_path):
    # Particles enter, leave the fluid and are deleted; summary.json's account must close
    # to round-off: the masses are equal, so fluid mass now = initial + in - out exactly,
    # and fsum-accumulated sums leave nothing but the last-bit rounding of the totals.
    out = tmp_path / "run"
    args = ["run", "poiseuille_open", "--t-end", "0.08", "--out", str(out), "-q", "--no-plot"]
    for k, v in FAST.items():
        args += ["--set", f"{k}={v}"]
    assert main(args) == 0
    s = json.loads((out / "summary.json").read_text())
    mass = s["mass"]
    assert mass["particles_in"] > 0 and mass["particles_out"] > 0
    assert mass["particles_deleted"] > 0 and mass["particles_created"] == mass["particles_in"]
    assert abs(mass["relative_imbalance"]) <= 4 * np.finfo(float).eps
    m = mass["fluid_initial"] / (FAST["ny"] * FAST["nx"])
    assert mass["fluid_now"] == pytest.approx(s["n_fluid"] * m, rel=1e-14)
    assert mass["inflow"] == pytest.approx(mass["particles_in"] * m, rel=1e-14)


def test_open_poiseuille_follows_the_exact_start_up():
    # Against the exact series at three times of the start-up, at ny = 20 (half the case's
    # default resolution, for CI): the periodic channel driven by the body force is run
    # alongside, and the open ends may add at most 0.05 % of v0 (half the periodic case's
    # L2 bar of 0.1 %) to its L2 error and stay under its L∞ bar of 0.3 %. The pressure
    # term sees the driving gradient through the lattice's first moment, which for the
    # quintic spline at h = 1.5 Δ differs from -1 by 1.6e-4.
    from pysph_lite.cases.poiseuille import PoiseuilleCase

    case = OpenPoiseuilleCase(ny=20, nx=40)
    periodic = PoiseuilleCase(ny=20, nx=20)
    sim, ref = case.build(), periodic.build()
    for t in (0.0225, 0.045, 0.1125):
        sim.run(t)
        ref.run(t)
        err, err_ref = case.errors(sim), periodic.errors(ref)
        assert err["l2"] <= err_ref["l2"] + 5e-4 and err["linf"] <= 3e-3, (t, err, err_ref)
    assert sim.ledger is not None and sim.ledger.report(sim.particles)["imbalance"] == 0.0


def _amplitude(sim: sl.Simulation) -> float:
    p = sim.particles
    return float(np.abs(p.p[p.fluid]).max())


def test_a_pressure_pulse_leaves_through_the_nonreflecting_outlet():
    # The pulse (centre x = 0.5 m) reaches the outlet at t = 0.5 s and has left it by
    # t = 0.7 s; at t = 1.2 s anything in the strip is what came back. The incident
    # amplitude is measured at t = 0.4 s (the numerical damping on the way counts for
    # both). A face held at fixed pressure reflects with coefficient -1: the control must
    # show it (> 0.7 of the incident wave, the rest the damping on the way back); the
    # characteristic outlet must let at least 90 % of the amplitude out (it lets out 95 %).
    coeff = {}
    for kind in ("nonreflecting", "pressure"):
        sim = acoustic_pulse(kind)
        sim.run(0.4)
        incident = _amplitude(sim)
        assert incident > 0.9e-3
        sim.run(1.2)
        coeff[kind] = _amplitude(sim) / incident
    assert coeff["pressure"] > 0.7, coeff
    assert coeff["nonreflecting"] < 0.1, coeff


def _assert_restarts_bit_identical(build: Any, t_end: float) -> None:
    """Run ``build()`` to ``t_end`` while particles cross, then restart it from the step before
    the first exchange, the step that made it and the step after the last one: each restart
    must end bit for bit where the uninterrupted run ends."""
    ref = build()
    saved: dict[int, dict] = {}
    exchanged: list[int] = []

    def observe(s: sl.Simulation) -> None:
        saved[s.step_count] = s.state_dict()
        if s.ledger is not None and s.ledger.exchanges > len(exchanged):
            exchanged.append(s.step_count)

    ref.run(t_end, step_observers=[observe])
    final = ref.state_dict()
    assert len(exchanged) >= 2 and ref.ledger.n_in > 0, "the run must exchange particles"
    for k in sorted({exchanged[0] - 1, exchanged[0], exchanged[-1] + 1}):
        sim = build()
        sim.load_state_dict(saved[k])
        sim.run(t_end)
        out = sim.state_dict()
        assert out.keys() == final.keys()
        for key in final:
            assert np.asarray(out[key]).dtype == np.asarray(final[key]).dtype, key
            assert np.array_equal(out[key], final[key], equal_nan=True), (k, key)


def test_restart_is_bit_identical_while_particles_cross():
    _assert_restarts_bit_identical(OpenPoiseuilleCase(**FAST).build, 0.08)


@pytest.mark.parametrize(("benchmark", "preset", "t_end"),
                         [("2D-1", "default", 0.03), ("2D-2", "default", 0.03),
                          ("2D-1", "eulerian", 0.03)])
def test_dfg_short_run_reports_the_benchmark_quantities(tmp_path, benchmark, preset, t_end):
    # A few report times of the coarsest resolution (D/Δ = 10) during the inflow's ramp:
    # the plumbing of the benchmark (forces.csv, cd/cl/dp in summary.json, the mass
    # account of inlet and outlet). Its accuracy is measured by long runs
    # (docs/open_boundaries.md).
    from pysph_lite.cases.dfg import DFGCylinderCase

    out = tmp_path / "dfg"
    assert main(["run", "dfg", "--benchmark", benchmark, "--preset", preset, "--set", "n=10",
                 "--t-end", str(t_end), "--out", str(out), "-q", "--no-plot"]) == 0
    s = json.loads((out / "summary.json").read_text())
    rows = [ln.split(",") for ln in (out / "forces.csv").read_text().splitlines()]
    header, rows = rows[0], rows[1:]
    assert header[:4] == ["t", "body", "fx", "fy"]
    cyl = [r for r in rows if r[1] == "cylinder"]
    assert len(cyl) == round(t_end / 0.01)
    assert {r[1] for r in rows} == {"cylinder", "cylinder_balance"}
    case = DFGCylinderCase(benchmark=benchmark, n=10)
    cd, cl = case.coefficients(np.array([float(cyl[-1][2]), float(cyl[-1][3])]))
    assert s["benchmark"] == benchmark and s["resolution"] == 10
    assert math.isfinite(s["cd"]) and math.isfinite(s["cl"])
    bal = [r for r in rows if r[1] == "cylinder_balance"]
    if benchmark == "2D-2":  # no lift period yet in so short a run: no St nor Δp half a period on
        assert s["st"] is None and s["dp"] is None
        # the maxima of the balance's force, too few samples to be filtered; the surface's
        assert s["low_pass_hz"] is None
        assert s["cd"] == pytest.approx(max(case.coefficients(np.array(
            [float(r[2]), float(r[3])]))[0] for r in bal), rel=1e-12)
        assert s["cd_surface"] == pytest.approx(max(case.coefficients(np.array(
            [float(r[2]), float(r[3])]))[0] for r in cyl), rel=1e-12)
    if benchmark == "2D-1":  # the means over the window: of the momentum balance's force
        assert math.isfinite(s["dp"]) and len(bal) == len(cyl)
        assert s["cd"] == pytest.approx(np.mean([case.coefficients(np.array(
            [float(r[2]), float(r[3])]))[0] for r in bal]), rel=1e-12)
        assert s["cd_surface"] == pytest.approx(np.mean([case.coefficients(np.array(
            [float(r[2]), float(r[3])]))[0] for r in cyl]), rel=1e-12)
        assert cd != 0.0 and cl != 0.0
    assert abs(s["mass"]["relative_imbalance"]) <= 4 * np.finfo(float).eps
    # the volume flux through the sections, in profiles.csv and (against the inflow's) in
    # the summary; during the ramp's start the sound has not reached the outlet yet
    assert "q_section" in (out / "profiles.csv").read_text().splitlines()[0].split(",")
    assert len(s["flux_ratio"]) == 2 and all(map(math.isfinite, s["flux_ratio"]))
    # the fluid's particles stand for the channel's area (the lattice cut by the cylinder
    # 1.6e-4 short of it, the exchange lag up to 0.23 %)
    assert s["volume_ratio"] == pytest.approx(1.0, abs=5e-3)
    if preset == "eulerian":  # fixed points: nothing crosses a face
        assert s["mass"]["exchanges"] == 0 and s["mass"]["particles_in"] == 0


def test_dfg_background_pressure_leaves_the_benchmark_quantities_unchanged():
    # p_b enters the equation of state and the outlet's reference pressure; a constant
    # added to p has no gradient, so the force on the closed cylinder (its quadrature's
    # normals sum to zero), the momentum balance over the closed box and Δp must not see it.
    from pysph_lite.boundaries.open import NonReflectingOutlet
    from pysph_lite.cases.dfg import DFGCylinderCase

    case = DFGCylinderCase(benchmark="2D-2", n=10, p_background=5.0)
    assert case.background_pressure == 5.0
    sim = case.build()
    assert sim.eos.p_background == 5.0
    assert sim.eos.pressure(np.array([1.0]))[0] == 5.0
    outlet = [bc for bc in sim.boundaries if isinstance(bc, NonReflectingOutlet)]
    assert len(outlet) == 1 and outlet[0].pressure == 5.0
    p = sim.particles
    # a smooth flow-like state: a stagnation-point pressure and a sheared velocity
    p.p[:] = 2.0 * np.exp(-((p.x[:, 0] - 0.15) ** 2 + (p.x[:, 1] - 0.2) ** 2) / 0.01)
    p.v[:, 0] = 4.0 * p.x[:, 1] * (0.41 - p.x[:, 1]) / 0.41**2
    before = case.forces(sim), case.pressure_difference(sim)
    p.p += 5.0
    after = case.forces(sim), case.pressure_difference(sim)
    for body in ("cylinder", "cylinder_balance"):
        assert np.abs(before[0][body]).max() > 1e-3  # the state does push on the cylinder
        np.testing.assert_allclose(after[0][body], before[0][body], rtol=0, atol=1e-10)
    assert after[1] == pytest.approx(before[1], abs=1e-12) and before[1] > 0.5
    with pytest.raises(ConfigurationError, match=r"p_background must be a finite number >= 0"):
        DFGCylinderCase(benchmark="2D-2", p_background=-1.0)


def test_dfg_runs_the_tensile_control_without_a_background_pressure(tmp_path):
    # The defaults on moving particles, for both benchmarks: the pressure term's
    # tensile-instability control, the density's relaxation towards summation density
    # (τ = 0.05 s) and p_b = 0, which the outlet holds; on fixed points (2D-1's eulerian
    # preset) eq. (12) and no relaxation. A [simulation] pressure_form replaces the case's.
    from pysph_lite.boundaries.open import NonReflectingOutlet
    from pysph_lite.cases.dfg import DFGCylinderCase
    from pysph_lite.config import RunConfig, tomllib

    sim = DFGCylinderCase(benchmark="2D-2", n=10).build()
    assert sim.pressure_form == "tensile_control"
    assert sim.density.relaxation == 0.05 and sim.eos.p_background == 0.0
    assert [b.pressure for b in sim.boundaries if isinstance(b, NonReflectingOutlet)] == [0.0]
    sim = DFGCylinderCase(benchmark="2D-1", n=10).build()
    assert sim.pressure_form == "tensile_control" and sim.density.relaxation == 0.05
    assert sim.eos.p_background == 0.0
    sim = DFGCylinderCase(benchmark="2D-1", preset="eulerian", n=10).build()
    assert sim.pressure_form == "symmetric" and sim.density.relaxation == 0.0
    assert sim.eos.p_background == 0.0
    cfg = RunConfig.parse({"case": {"name": "dfg", "parameters": {"benchmark": "2D-2",
                                                                   "n": 10}},
                           "simulation": {"pressure_form": "symmetric"}})
    assert cfg.build()[1].pressure_form == "symmetric"
    out = tmp_path / "sym"
    assert main(["run", "dfg", "--benchmark", "2D-2", "--set", "n=10", "--set",
                 "pressure_form=symmetric", "--t-end", "0.01", "--out", str(out), "-q",
                 "--no-plot"]) == 0
    resolved = tomllib.loads((out / "config.resolved.toml").read_text())
    assert resolved["simulation"]["pressure_form"] == "symmetric"


def _shedding_inputs(case, t, cd, cl, dp, **profile):
    """The records and forces of a 2D-2 run whose balance and surface give the force
    coefficients ``cd``, ``cl`` and whose surface pressure is ``dp`` at the front point
    (0 elsewhere) at the report times ``t``; ``profile`` adds entries to every profile."""
    q = 0.5 * 1.0 * case.U**2 * 0.1
    forces = [(tk, body, cd[k] * q, cl[k] * q) for k, tk in enumerate(t)
              for body in ("cylinder", "cylinder_balance")]
    th = np.arange(0.0, 360.0, 5.0)
    records = [{"t": tk, "profile": {"theta": th, "p_surface": np.where(th == 180.0, dp[k], 0.0),
                                     **profile}}
               for k, tk in enumerate(t)]
    return records, forces


def test_dfg_shedding_quantities_see_through_the_acoustic_modes():
    # 2D-2's series: a lift at f = 3 Hz (St = D f/U = 0.3) of amplitude 1 and a drag
    # 3.2 + 0.02 sin(2·2πft), each with an acoustic oscillation of half the lift's size at
    # the channel's transverse mode c/(2H) = 27.4 Hz (and 29 Hz). The filter must give St,
    # the maxima and Δp half a period after a lift maximum as without the acoustics; its
    # attenuation at 2f is 0.1 %, at f far less, and the window holds 4.5 periods.
    from pysph_lite.cases.dfg import DFGCylinderCase

    case = DFGCylinderCase(benchmark="2D-2", n=10)
    assert case.low_pass_cutoff == pytest.approx(0.25 * 22.5 / 0.41)
    f = 3.0
    t = np.round(0.01 * np.arange(1, 601), 6)
    w = 2 * np.pi * f * t
    cl = np.sin(w) + 0.5 * np.sin(2 * np.pi * 27.4 * t)
    cd = 3.2 + 0.02 * np.sin(2 * w) + 0.5 * np.sin(2 * np.pi * 29.0 * t + 1.0)
    dp = 2.48 + 0.02 * np.sin(w) + 0.3 * np.sin(2 * np.pi * 27.4 * t)
    # the volume flux through the sections, 1 + x/20 times the inflow's (U H)
    xs = np.linspace(0.05, 2.15, 72)
    r = case.results(*_shedding_inputs(case, t, cd, cl, dp, x_section=xs,
                                       q_section=case.U * 0.41 * (1 + xs / 20)))
    assert r["flux_ratio"] == pytest.approx([1.0025, 1.1075], rel=1e-12)
    assert r["low_pass_hz"] == pytest.approx(13.72, abs=0.01)
    assert r["st"] == pytest.approx(0.3, rel=1e-3)
    assert r["cl"] == pytest.approx(1.0, abs=5e-3)
    assert r["cd"] == pytest.approx(3.22, abs=5e-3)
    # half a period after a maximum of the lift, sin(w) is at its minimum
    assert r["dp"] == pytest.approx(2.46, abs=5e-3)
    # over whole periods the mean is the offset, the range the oscillation's extremes
    assert r["dp_mean"] == pytest.approx(2.48, abs=3e-3)
    assert r["dp_range"] == pytest.approx([2.46, 2.50], abs=5e-3)
    # the periodic parts: the same values, and nothing left over but the filtered modes'
    # remainder
    assert r["harmonics"] == 4                      # 4 f = 12 Hz, below the cut-off
    assert r["cd_periodic"] == pytest.approx(3.22, abs=5e-3)
    assert r["cl_periodic"] == pytest.approx(1.0, abs=5e-3)
    assert r["dp_periodic"] == pytest.approx(2.46, abs=5e-3)
    assert max(r["periodic_rms"].values()) < 5e-3


def test_dfg_periodic_parts_see_through_a_noise_the_filter_passes():
    # The series of the test above with a noise inside the filter's band: sines of 0.1 at
    # 7.5 and 10.5 Hz in c_D, at 10.5 Hz in c_L, of 0.5 Pa at 7.5 Hz in Δp. Midway between
    # the harmonics of f = 3 Hz they are two cycles from them over the window (1.35 s),
    # so a fit by the harmonics hardly sees them (one nearer a harmonic would leak in, as
    # any noise at the shedding's own frequencies must). The maxima of the low-passed
    # series take the noise's excursions; the periodic parts do not, and their residual
    # is the noise's rms (0.1 in c_D, two sines of 0.1, the filter's attenuation at
    # 10.5 Hz aside).
    from pysph_lite.cases.dfg import DFGCylinderCase

    case = DFGCylinderCase(benchmark="2D-2", n=10)
    t = np.round(0.01 * np.arange(1, 601), 6)
    w = 2 * np.pi * 3.0 * t
    cl = np.sin(w) + 0.5 * np.sin(2 * np.pi * 27.4 * t) + 0.1 * np.sin(2 * np.pi * 10.5 * t)
    cd = (3.2 + 0.02 * np.sin(2 * w) + 0.5 * np.sin(2 * np.pi * 29.0 * t + 1.0)
          + 0.1 * np.sin(2 * np.pi * 7.5 * t) + 0.1 * np.sin(2 * np.pi * 10.5 * t + 2.0))
    dp = 2.48 + 0.02 * np.sin(w) + 0.5 * np.sin(2 * np.pi * 7.5 * t + 1.0)
    r = case.results(*_shedding_inputs(case, t, cd, cl, dp))
    assert r["st"] == pytest.approx(0.3, rel=1e-3)
    assert r["cd"] > 3.22 + 0.1 and r["cl"] > 1.0 + 0.05     # the noise's excursions
    assert r["cd_periodic"] == pytest.approx(3.22, abs=5e-3)
    assert r["cl_periodic"] == pytest.approx(1.0, abs=5e-3)
    assert r["dp_periodic"] == pytest.approx(2.46, abs=1e-2)
    assert r["periodic_rms"]["cd"] == pytest.approx(0.1, rel=0.1)
    assert r["run_errors"]["cd_periodic"] < 0.01 < r["run_errors"]["cd_max"]


def test_dfg_shedding_frequency_is_not_taken_from_a_slow_drift():
    # A lift of amplitude 0.5 at f = 3 Hz riding on a drift that rises by 3 over the
    # window (a wake not yet periodic): through the window the drift's spectrum peaks at
    # 0.7 Hz, above the shedding's; St, and the periodic part fitted at its frequency,
    # must come from the shedding.
    from pysph_lite.cases.dfg import DFGCylinderCase

    case = DFGCylinderCase(benchmark="2D-2", n=10)
    t = np.round(0.01 * np.arange(1, 601), 6)
    w = 2 * np.pi * 3.0 * t
    cl = 0.5 * np.sin(w) + 3.0 * ((t - 4.5) / 1.35) ** 2
    cd = 3.2 + 0.02 * np.sin(2 * w)
    r = case.results(*_shedding_inputs(case, t, cd, cl, np.zeros(t.size)))
    assert r["st"] == pytest.approx(0.3, rel=2e-3)
    assert r["cd_periodic"] == pytest.approx(3.22, abs=5e-3)
    assert 1 <= r["harmonics"] <= 4


def test_dfg_early_reports_of_a_noisy_lift_give_no_frequency():
    # The first reports of a run: 9 samples (0.09 s) of a lift that is noise, crossing its
    # trend at every sample. No frequency below the filter's cut-off (13.7 Hz at D/Δ = 10)
    # has 1.5 periods in 0.09 s, so there is no St yet, and the report must say so rather
    # than divide by a frequency of zero (which stopped such a run at t = 0.09 s).
    from pysph_lite.cases.dfg import DFGCylinderCase, _dominant_frequency

    case = DFGCylinderCase(benchmark="2D-2", n=10)
    t = np.round(0.01 * np.arange(1, 10), 6)
    cl = 1e-4 * (-1.0) ** np.arange(t.size)
    cd = 0.1 * t / t[-1]
    r = case.results(*_shedding_inputs(case, t, cd, cl, np.zeros(t.size)))
    assert r["st"] is None and r["dp"] is None
    assert r["cd"] == pytest.approx(0.1, rel=1e-6)
    assert _dominant_frequency(t, cl, case.low_pass_cutoff) is None
    # a lift with no spectrum left once its trend is removed has no frequency either
    long_t = np.round(0.01 * np.arange(1, 601), 6)
    assert _dominant_frequency(long_t, 1.0 + long_t**2, case.low_pass_cutoff) is None
    # and a long enough series of the same noise gives a frequency below the cut-off
    assert 0.0 < _dominant_frequency(long_t, np.sin(2 * np.pi * 5.0 * long_t),
                                     case.low_pass_cutoff) == pytest.approx(5.0, abs=0.01)


def test_dfg_section_flux_is_exact_for_a_velocity_quadratic_in_x_and_y():
    # u = 4 U_m y (H - y)/H² + ε x on the fluid particles of the lattice: the fit is exact
    # for it and Gauss-Legendre integrates it exactly over the fluid part of each section,
    # the plates' 0..H or, through the cylinder, 0..y_low and y_high..H.
    from pysph_lite.cases.dfg import FLUX_SECTIONS, DFGCylinderCase

    case = DFGCylinderCase(benchmark="2D-1", n=10)
    sim = case.build()
    p = sim.particles
    H, U_m, eps = 0.41, case.U_m, 0.05
    p.v[:, 0] = 4 * U_m * p.x[:, 1] * (H - p.x[:, 1]) / H**2 + eps * p.x[:, 0]
    p.v[:, 1] = 0.3 * p.x[:, 0] * p.x[:, 1]  # the flux must not see v

    def integral(a, b, xs):  # of the field over a <= y <= b
        F = lambda y: 4 * U_m * (H * y**2 / 2 - y**3 / 3) / H**2 + eps * xs * y  # noqa: E731
        return F(b) - F(a)

    expected = []
    for xs in FLUX_SECTIONS:
        dx = abs(xs - 0.2)
        half = np.sqrt(0.05**2 - dx**2) if dx < 0.05 else 0.0
        expected.append(integral(0, H, xs) - integral(0.2 - half, 0.2 + half, xs))
    assert sum(abs(FLUX_SECTIONS - 0.2) < 0.05) >= 2  # some sections cross the cylinder
    np.testing.assert_allclose(case.section_flux(p.x, p.v[:, 0], p.fluid), expected,
                               rtol=1e-10)
    # and the inflow's flux through an empty section: 2/3 U_m H
    assert case.section_flux(p.x, p.v[:, 0], p.fluid, np.array([1.0]))[0] == pytest.approx(
        2 / 3 * U_m * H + eps * H, rel=1e-10)


@pytest.mark.parametrize(("options", "wall", "t_end"), [
    ({"plate_wall": "adami_wall", "density_relaxation": 0.0}, "AdamiWall", 1.0),
    ({"density_rate": "volume", "density_relaxation": 0.0}, "ExtrapolatedWall", 1.5),
    ({}, "ExtrapolatedWall", 1.5),
], ids=["adami-plates", "volume-rate", "defaults"])
def test_dfg_channel_without_the_cylinder_keeps_its_volume(options, wall, t_end):
    # 2D-2's channel, inflow and outlet without the cylinder (Re = 100, D/Δ = 10), to the
    # end of the 1 s ramp or half a second beyond. The exact flow fills the channel and
    # passes U H through every section. The fluid's particles stand for the volume Σ m/ρ;
    # the exchange lag (Δ/4 at each end) moves the fluid's ends by up to 0.23 % of the
    # length, so it is within 0.5 % of the channel's area. The flux may ring with the
    # channel's acoustic modes: a density swing of Ma² ≈ 0.5 % over the quarter-wave
    # period 4 L/c ≈ 0.4 s stores about 3.5 % of U H along the channel, so the flux is
    # within 6 %. With mls_wall on the plates, the shift's density rate "field" and no
    # relaxation of the density (density_relaxation=0) the fluid next to the plates flows
    # off them while the shift keeps its particles in place, a volume source: 1 % of the
    # volume lost by t = 1 s, 2 % by 1.5 s, and the flux 9.5 % high at the outlet at 1 s
    # (docs/open_boundaries.md). adami_wall on the plates, the density rate "volume" (the
    # particles' densities follow their shifted motion) or the defaults' relaxation
    # towards summation density over τ = 0.05 s (their volumes tied to their spacing)
    # removes it.
    from pysph_lite.boundaries import WallBoundary
    from pysph_lite.cases.dfg import DFGCylinderCase

    case = DFGCylinderCase(benchmark="2D-2", n=10, **options)
    sim = sl.Simulation(**case.setup(cylinder=False))
    walls = [b for b in sim.boundaries if isinstance(b, WallBoundary)]
    assert [(type(b).__name__, b.body) for b in walls] == [(wall, "plates")]
    assert sim.shifting.density_rate == options.get("density_rate", "field")
    sim.run(t_end)
    p = sim.particles
    assert case.volume_ratio(p.m, p.rho, p.fluid, cylinder=False) == pytest.approx(1.0,
                                                                                 abs=5e-3)
    sections = np.array([0.1, 0.6, 1.2, 2.1])
    q = case.section_flux(p.x, p.v[:, 0], p.fluid, sections=sections) / case.inflow_flux(t_end)
    assert np.all(np.abs(q - 1.0) < 0.06), q


def test_dfg_refuses_fixed_points_for_the_shedding_benchmark():
    from pysph_lite.cases.dfg import DFGCylinderCase

    with pytest.raises(ConfigurationError, match=r"2D-2 needs moving particles.*'eulerian'"):
        DFGCylinderCase(benchmark="2D-2", preset="eulerian", n=10)
    with pytest.raises(ConfigurationError, match="cell Reynolds number"):
        DFGCylinderCase(benchmark="2D-2", shifting="eulerian", n=10)


def test_dfg_gives_its_preset_values_only_to_components_that_take_them():
    # Summation density integrates no rate, and p = c²ρ has its own background c²ρ0: 2D-2's
    # δ = 0.05 and τ = 0.05 s do not apply to the first, the outlet then holds p(ρ0), and a
    # value that is asked for is refused with the components that take one.
    from pysph_lite.boundaries.open import NonReflectingOutlet
    from pysph_lite.cases.dfg import DFGCylinderCase
    from pysph_lite.density.builtin import SummationDensity

    def outlet_pressure(sim):
        return [b.pressure for b in sim.boundaries if isinstance(b, NonReflectingOutlet)]

    sim = DFGCylinderCase(benchmark="2D-2", n=10).build()
    assert sim.density.diffusion == 0.05 and sim.density.relaxation == 0.05
    assert outlet_pressure(sim) == [0.0]
    case = DFGCylinderCase(benchmark="2D-2", n=10, density="summation", eos="isothermal")
    assert case.density_diffusion == 0.0 and case.relaxation_time == 0.0
    sim = case.build()
    assert isinstance(sim.density, SummationDensity)
    assert outlet_pressure(sim) == [pytest.approx(sim.eos.c**2 * 1.0, rel=1e-14)]
    with pytest.raises(ConfigurationError,
                       match=r"diffusion = 0.1 .* density 'summation' has none .*continuity"):
        DFGCylinderCase(benchmark="2D-2", n=10, density="summation", diffusion=0.1)
    with pytest.raises(ConfigurationError,
                       match=r"p_background = 2.0 .* eos 'isothermal' has none .*linear"):
        DFGCylinderCase(benchmark="2D-2", n=10, eos="isothermal", p_background=2.0)
    assert DFGCylinderCase(benchmark="2D-2", n=10, density="summation", diffusion=0.0)


def test_dfg_kick_spins_the_cylinder_once():
    # kick: the cylinder's surface speed at the spin's peak over U (0.5 for 2D-2 unless
    # set, none for the steady 2D-1); by default from the ramp's end for one shedding
    # period of St = 0.3, the cylinder spinning in place. 2D-2 runs to 5 s by default.
    from pysph_lite.boundaries.walls import AngularPulse, WallBoundary
    from pysph_lite.cases.dfg import DFGCylinderCase

    def cylinder(sim):
        return next(b for b in sim.boundaries if isinstance(b, WallBoundary)
                    and b.body == "cylinder")

    assert cylinder(DFGCylinderCase(benchmark="2D-1", n=10).build()).angular_velocity is None
    assert DFGCylinderCase(benchmark="2D-2", n=10, kick=0.0).kick_pulse is None
    assert DFGCylinderCase(benchmark="2D-1").default_t_end == 8.0
    assert DFGCylinderCase(benchmark="2D-2").default_t_end == 5.0
    wall = cylinder(DFGCylinderCase(benchmark="2D-2", n=10).build())
    # ω R = 0.5 U = 0.5 m/s with R = 0.05 m; one period D/(St U) = 1/3 s from t = 1 s
    pulse = wall.angular_velocity
    assert isinstance(pulse, AngularPulse)
    assert (pulse.peak, pulse.start) == (pytest.approx(10.0, rel=1e-14), 1.0)
    assert pulse.duration == pytest.approx(1.0 / 3.0, rel=1e-14)
    assert wall.moves is False and np.array_equal(wall.centre, [0.2, 0.2])
    later = DFGCylinderCase(benchmark="2D-2", n=10, kick=-1.0, kick_start=2.0,
                            kick_duration=0.5).kick_pulse
    assert later == AngularPulse(peak=-20.0, start=2.0, duration=0.5)
    for key, value, match in (("kick", float("nan"), "kick must be a finite number"),
                              ("kick_start", -1.0, "kick_start must be a finite number >= 0"),
                              ("kick_duration", 0.0,
                               "kick_duration must be a finite number > 0")):
        with pytest.raises(ConfigurationError, match=match):
            DFGCylinderCase(benchmark="2D-2", n=10, **{"kick": 0.5, key: value})


def test_an_inlet_deletes_fluid_pushed_back_into_its_lattice():
    # Buffer particles at x = -0.5, -1.5 (face x = 0, depth 2); fluid at 0.5, 1.5, and one
    # fluid particle pushed back to x = -0.2: it leaves the run (booked as outflow), while a
    # buffer particle that crossed the face is released and replaced one depth behind.
    x = np.array([[-0.5, 0.0], [-1.5, 0.0], [0.5, 0.0], [1.5, 0.0], [-0.2, 0.0]])
    p = sl.Particles(x=x, v=np.zeros_like(x), m=np.array([1.0, 1.0, 2.0, 3.0, 4.0]),
                     rho=np.ones(5), fluid=np.array([False, False, True, True, True]))
    inlet = VelocityInlet([0, 1], (0.0, 0.0), (1.0, 0.0), 2.0, profile=(1.0, 0.0))
    inlet.prepare(p)
    p.x[0, 0] = 0.1                      # crossed into the domain
    ledger = MassLedger.start(p)
    ch = inlet.exchange(p, 0.0, 0.1)
    assert ch is not None and ch.release.tolist() == [0] and ch.remove.tolist() == [4]
    ledger.record(p.m, [ch])
    r = apply_changes(p, [ch])
    inlet.renumber(r, p, r.added[0])
    assert p.n == 5 and p.fluid.sum() == 3     # 0 released, 4 deleted, one new buffer one
    assert p.x[inlet.indices, 0].tolist() == pytest.approx([-1.5, 0.1 - 2.0])
    rep = ledger.report(p)
    assert rep["outflow"] == 4.0 and rep["inflow"] == 1.0 and rep["imbalance"] == 0.0
    # an outlet's buffer takes such a particle over instead, and adds nothing
    q = sl.Particles(x=x, v=np.zeros_like(x), m=np.ones(5), rho=np.ones(5),
                     fluid=np.array([False, False, True, True, True]))
    outlet = NonReflectingOutlet([0, 1], (0.0, 0.0), (1.0, 0.0), 2.0)
    outlet.prepare(q)
    q.x[0, 0] = 0.1
    ch = outlet.exchange(q, 0.0, 0.1)
    assert ch.claim.tolist() == [4] and ch.remove.size == 0 and ch.add is None



def _uniform_stream(n: int = 40, ny: int = 8, shifting: object = None,
                    outlet: type = PressureBoundary) -> sl.Simulation:
    """A uniform stream ``U = 0.1`` m/s along the strip [0, 1] m (periodic across), from a
    velocity inlet to an outlet (of class ``outlet``) held at ``p = 0``; c = 1 m/s,
    ρ0 = 1 kg/m³, no force."""
    from pysph_lite.boundaries.periodic import PeriodicBoundary
    from pysph_lite.registry import create
    from pysph_lite.testing.flows import strip_lattice

    L, c, rho0, U = 1.0, 1.0, 1.0, 0.1
    d, k, nb, x = strip_lattice(n, ny)
    v = np.zeros_like(x)
    v[:, 0] = U
    parts = sl.Particles(x=x, v=v, m=np.full(len(x), rho0 * d * d), rho=np.full(len(x), rho0),
                         fluid=(x[:, 0] > 0) & (x[:, 0] < L))
    left, right = np.flatnonzero(x[:, 0] < 0), np.flatnonzero(x[:, 0] > L)
    bcs = [VelocityInlet(left, (0.0, 0.0), (1.0, 0.0), nb * d, lag=0.25 * d,
                         profile=(U, 0.0)),
           outlet(right, (L, 0.0), (-1.0, 0.0), nb * d, lag=0.25 * d, pressure=0.0,
                  feeds=False),
           PeriodicBoundary(1, 0.0, ny * d)]
    return sl.Simulation(
        particles=parts, kernel=k, h=d, eos=create("eos", "linear", c=c, rho0=rho0),
        density=create("density", "consistent_continuity"),
        viscosity=create("viscosity", "morris", mu=1e-4), boundaries=bcs,
        integrator=create("integrators", "leapfrog"), shifting=shifting,
        bounds=(np.array([-nb * d, -np.inf]), np.array([L + nb * d, np.inf])))


def test_open_boundaries_keep_their_points_in_the_eulerian_frame():
    # With fixed points, the buffers must not move either: a buffer that drifted with its
    # velocity would release a column every 0.1 s at U = 0.1 m/s (Δ = 0.025 m) into a
    # fluid that stays where it is, and the two lattices would overlap. The uniform stream
    # is an exact steady state, so the fields must stay as they are too.
    from pysph_lite.shifting.eulerian import EulerianFrame

    sim = _uniform_stream(shifting=EulerianFrame())
    x0 = sim.particles.x.copy()
    sim.run(0.5)
    p = sim.particles
    report = sim.ledger.report(p)
    assert report["exchanges"] == 0 and report["particles_in"] == 0
    assert np.array_equal(p.x, x0)
    f = p.fluid
    assert np.max(np.abs(p.v[f] - [0.1, 0.0])) < 1e-12
    assert np.max(np.abs(p.rho[f] - 1.0)) < 1e-12


def test_the_outlets_buffer_drifts_with_the_fluid_not_with_its_characteristic():
    # A uniform stream at a pressure P1 above the outlet's reference: the characteristic
    # then gives the buffer u_b = U + P1/(2 Z) (Z = ρ0 c = 1), 5 % faster than the fluid
    # that fills it. A buffer that moved with u_b would drain by that much; next to a wall,
    # where the fluid is slow, such a difference emptied the buffer's rows. It must move
    # with the fluid's normal velocity, U (exact for a uniform field, to round-off), and
    # carry u_b in its velocity for the fluid's sums.
    sim = _uniform_stream(outlet=NonReflectingOutlet)
    P1, U = 0.01, 0.1
    p = sim.particles
    p.rho[p.fluid] += P1                              # c = 1: ρ - ρ0 = p/c²
    outlet = sim.boundaries[1]
    u = sim.drift_velocity()
    own = outlet.indices
    assert own.size == 4 * 8                         # four columns of eight
    np.testing.assert_allclose(u[own], np.tile([U, 0.0], (own.size, 1)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(p.v[own, 0], U + 0.5 * P1, rtol=0, atol=1e-9)


def test_restart_with_a_nonreflecting_outlet_is_bit_identical():
    # The stream of the test above, 0.01 Pa over the outlet's reference, so that the outlet's
    # drift (the fluid's velocity) and its carried velocity (the characteristic's) differ.
    def build() -> sl.Simulation:
        sim = _uniform_stream(n=20, outlet=NonReflectingOutlet)
        p = sim.particles
        p.rho[p.fluid] += 0.01
        return sim

    _assert_restarts_bit_identical(build, 0.4)


def test_released_inlet_particles_enter_with_the_flows_density():
    # A uniform stream is an exact steady state at any uniform pressure: no force, no
    # change of density. Run it at p = 0, then raise the pressure of the fluid and of the
    # outlet to P1 (the state stays exact) and run on while columns of particles enter.
    # The inlet's buffer takes the fluid's pressure, and so density, at every evaluation;
    # a particle it releases must carry that density into the fluid. One that enters with
    # the density the integrator kept for it (the buffer particle has no density rate, so
    # that is the value of its first evaluation, ρ0 here) is a column P1/c² too light: a
    # pressure deficit of P1 at every release.
    sim = _uniform_stream()
    sim.run(0.1)
    P1 = 0.01
    p = sim.particles
    p.rho[p.fluid] += P1                              # c = 1: ρ - ρ0 = p/c²
    p.p[p.fluid] = P1
    sim.boundaries[1].pressure = P1
    sim.run(0.85)                                     # three columns released and replaced
    p = sim.particles
    assert sim.ledger.report(p)["particles_in"] >= 3 * 8
    f = p.fluid
    # 1 % of the deficit: the buffer's fitted pressure is exact for a uniform field and the
    # lattice moves rigidly, so what is left is round-off.
    assert np.max(np.abs(p.rho[f] - (1.0 + P1))) < 0.01 * P1
    assert np.max(np.abs(p.p[f] - P1)) < 0.01 * P1


def test_dfg_momentum_balance_is_exact_for_quadratic_fields():
    # The balance F = ∮ (σ·n - ρ u (u·n)) dS over the box, from fits at its sides, for a
    # fluid state where the fit is exact: p = a x and u = (y², 0). Then the pressure gives
    # -a A e_x (A the box's area), the viscous stress μ ∫ ∇²u dA = 2 μ A e_x, and the
    # momentum fluxes through opposite sides cancel; nothing else is left. The midpoint
    # quadrature is exact for these integrands and the quadratic fits reproduce the
    # fields, so only round-off remains (|F| ≈ 0.03 N/m).
    import types

    from pysph_lite.cases.dfg import BALANCE_BOX, NU, RHO, DFGCylinderCase
    from pysph_lite.registry import create

    d = 0.01
    X, Y = np.meshgrid(np.arange(0.0, 0.5, d), np.arange(0.0, 0.41, d), indexing="xy")
    x = np.column_stack([X.ravel(), Y.ravel()])
    a = 0.3
    v = np.column_stack([x[:, 1] ** 2, np.zeros(len(x))])
    parts = sl.Particles(x=x, v=v, m=np.full(len(x), RHO * d * d), rho=np.full(len(x), RHO),
                         fluid=np.ones(len(x), dtype=bool), p=a * x[:, 0])
    # moving particles, steady: no acceleration, the drift the flow itself ((u·∇)u = 0)
    model = types.SimpleNamespace(latest_acceleration=np.zeros_like(v), latest_drift_velocity=v)
    sim = types.SimpleNamespace(particles=parts, h=1.5 * d, shifting=None, model=model,
                                kernel=create("kernels", "wendland_c2", dim=2))
    x0, x1, y0, y1 = BALANCE_BOX
    area = (x1 - x0) * (y1 - y0)
    F = DFGCylinderCase(benchmark="2D-1", n=10).momentum_balance(sim)
    assert pytest.approx([(-a + 2.0 * NU * RHO) * area, 0.0], abs=1e-9) == F
    # With fixed points the balance takes the momentum's rate of change inside the box
    # out: a uniform ∂v/∂t = g gives ρ A g, the lattice cells tiling the box exactly.
    from pysph_lite.shifting.eulerian import EulerianFrame

    g = np.array([0.7, -0.2])
    steady = (-a + 2.0 * NU * RHO) * area
    sim.shifting = EulerianFrame()
    sim.model = types.SimpleNamespace(latest_acceleration=np.tile(g, (len(x), 1)))
    F = DFGCylinderCase(benchmark="2D-1", n=10).momentum_balance(sim)
    assert pytest.approx([steady - RHO * area * g[0], -RHO * area * g[1]], abs=1e-9) == F
    # Moving particles: the local rate ∂u/∂t = a - (ẋ·∇)u, fitted in the box outside the
    # cylinder. With a = g and a drift ẋ = (0, s) across u = (y², 0): ∂u/∂t = g - (2 s y, 0),
    # whose integral over the box less the disc is known. The fits are exact for these
    # fields; the cells whose centres lie outside the disc approximate it, within the
    # band |r - R| < Δ/√2 around its rim (area 2πR·√2Δ) times the integrand's size.
    s_ = 0.5
    sim.shifting = None
    sim.model = types.SimpleNamespace(latest_acceleration=np.tile(g, (len(x), 1)),
                                      latest_drift_velocity=np.tile([0.0, s_], (len(x), 1)))
    F = DFGCylinderCase(benchmark="2D-1", n=10).momentum_balance(sim)
    R, yc = 0.05, 0.2
    int_y = 0.5 * (x1 - x0) * (y1**2 - y0**2) - yc * math.pi * R**2
    rate = RHO * np.array([g[0] * (area - math.pi * R**2) - 2.0 * s_ * int_y,
                           g[1] * (area - math.pi * R**2)])
    band = 2.0 * math.pi * R * math.sqrt(2.0) * d
    np.testing.assert_allclose(F, [steady - rate[0], -rate[1]], rtol=0,
                               atol=RHO * band * (np.abs(g).max() + 2 * s_ * (yc + R)))
    assert abs(2.0 * s_ * int_y) > 4 * RHO * band  # the drift's part is well above that


def test_latest_rates_follow_the_particles_through_an_exchange():
    # What a measurement reads between steps (Model.latest_acceleration, the latest drift
    # velocity) must belong to the particles now in the set: an exchange deletes and adds
    # particles and renumbers the rest. A density wave makes both vary along the stream,
    # so a row carried to the wrong particle shows. The integrator keeps its own copies of
    # the same rates for its next step (in its checkpoint state), renumbered with the set.
    sim = _uniform_stream()
    p = sim.particles
    p.rho[p.fluid] += 1e-3 * np.sin(2 * np.pi * p.x[p.fluid, 0])
    deleted = 0
    while deleted == 0:
        n_before = sim.particles.n
        sim.run(sim.t + 0.002)
        deleted = sim.ledger.report(sim.particles)["particles_deleted"]
        assert sim.t < 1.0, "no particle was deleted"
    p = sim.particles
    assert p.n != n_before or deleted  # the set changed in the last step
    own = sim.integrator.state_dict()
    a, u = sim.model.latest_acceleration, sim.model.latest_drift_velocity
    assert a.shape == u.shape == p.v.shape
    f = p.fluid
    assert np.abs(a[f, 0]).max() > 1e-4  # the wave pushes
    assert np.array_equal(a[f], own["a"][f]) and np.array_equal(u[f], own["u"][f])
