"""A run that goes wrong stops with the step, time, particles and quantity, and leaves a trace."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pysph_lite as sl
from pysph_lite.boundaries import PeriodicBoundary
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.cli import main
from pysph_lite.io import load


def box(bounds=None, v=None, periodic=True, **kw) -> sl.Simulation:
    """A 10 × 10 block of fluid at rest, periodic in x and (if ``periodic``) in y."""
    n, dx = 10, 0.1
    x = (np.stack(np.meshgrid(np.arange(n), np.arange(n)), -1).reshape(-1, 2) + 0.5) * dx
    p = sl.Particles(x=x, v=np.zeros_like(x) if v is None else v, m=np.full(n * n, 1e3 * dx**2),
                     rho=np.full(n * n, 1e3), fluid=np.ones(n * n, bool))
    faces = [PeriodicBoundary(0, 0.0, n * dx)]
    if periodic:
        faces.append(PeriodicBoundary(1, 0.0, n * dx))
    return sl.Simulation(particles=p, kernel=sl.create("kernels", "cubic_spline", dim=2),
                         h=1.3 * dx, eos=sl.create("eos", "linear", c=1.0),
                         density=sl.create("density", "summation"), boundaries=faces,
                         integrator=sl.create("integrators", "leapfrog"), bounds=bounds, **kw)


def test_nan_names_step_time_particles_and_field():
    sim = box()
    sim.run(0.01)
    sim.particles.v[[4, 9], 1] = np.nan
    with pytest.raises(sl.SimulationDiverged) as err:
        sim.step(1e-3)
    e = err.value
    # the NaN velocity moved exactly those two particles to NaN positions; x is checked first
    assert e.quantity == "x" and set(e.indices) == {4, 9}
    assert e.step == sim.step_count and e.time == sim.t
    assert str(e).startswith(f"step {e.step}, t = {sim.t:.6g} s: x is not finite for 2 "
                             "particle(s): 4, 9")


def test_particle_leaving_the_domain():
    # particle 0 flies off in -y at 1 m/s; the domain ends 5 cm below the block
    # the block falls at 1 m/s; its bottom row (particles 0-9, at y = 0.05 m) leaves the
    # domain, which ends at y = -0.05 m, after 0.1 s
    v = np.zeros((100, 2))
    v[:, 1] = -1.0
    sim = box(bounds=([-np.inf, -0.05], [np.inf, 1.1]), v=v, periodic=False, dt=2e-3)
    with pytest.raises(sl.SimulationDiverged) as err:
        sim.run(1.0)
    e = err.value
    assert e.quantity == "x" and list(e.indices) == list(range(10))
    assert str(e).startswith(f"step {e.step}, t = {e.time:.6g} s: x left the domain "
                             "-0.05 <= x[1] <= 1.1 m for 10 particle(s): 0, 1, 2")
    # it stopped at the first step past the bound (speed <= 1 m/s, steps of 2 ms)
    y = sim.particles.x[:, 1]
    assert np.all((y[:10] < -0.05) & (y[:10] > -0.05 - 2e-3))
    assert np.all(y[10:] >= -0.05) and e.time > 0.1


def test_bounds_are_checked():
    with pytest.raises(sl.ConfigurationError, match=r"start outside Simulation\.bounds"):
        box(bounds=([0.0, 0.06], [1.0, 1.0]), periodic=False)
    box(bounds=([0.06, 0.0], [1.0, 1.0]))  # x is periodic: its bounds are not used
    with pytest.raises(sl.ConfigurationError, match=r"Simulation\.bounds must be"):
        box(bounds=([0.0], [1.0]))
    with pytest.raises(sl.ConfigurationError, match="lo < hi"):
        box(bounds=([1.0, 1.0], [0.0, 2.0]))


def test_density_outside_the_band():
    sim = box(density_band=(0.9, 1.1))
    sim.run(0.001)
    sim.particles.m[7] *= 3.0  # the summation density of particle 7 and its neighbours rise
    with pytest.raises(sl.SimulationDiverged,
                       match=r"rho left the band \[900, 1100\] kg/m³") as err:
        sim.step(1e-4)
    assert 7 in err.value.indices and err.value.quantity == "rho"
    assert np.all(sim.particles.rho[err.value.indices] > 1100)


def test_diverged_cli_run_keeps_its_files_and_writes_the_state(tmp_path, capsys):
    out = tmp_path / "run"
    # ten times the viscous limit: the explicit viscous term is unstable
    code = main(["run", "poiseuille", "--ny", "11", "--nx", "11", "--t-end", "20",
                 "--dt", "0.05", "--allow-unstable-dt", "--snapshot-every", "1",
                 "--formats", "npz,vtk", "--fields", "v", "--out", str(out), "-q"])
    assert code == 3
    err = capsys.readouterr().err
    assert "the run diverged: step" in err and "for" in err and "particle(s)" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["message"] in err
    steps = summary["steps"]
    # every earlier snapshot is still there, and the last one holds every field at the
    # offending step, in both formats
    last = summary["last_snapshot"]
    assert sorted(last) == [f"snapshots/snap_{steps:07d}.npz", f"snapshots/snap_{steps:07d}.vtu"]
    for f in last:
        snap = load(out / f)
        assert snap.step == steps and set(snap.fields) == {"v", "rho", "p", "m"}
    for k in range(steps):
        assert (out / "snapshots" / f"snap_{k:07d}.npz").is_file()
    assert (out / "config.resolved.toml").is_file() and (out / "poiseuille.png").is_file()
    snap = load(out / last[0])
    message = summary["message"]
    quantity = message.split(": ")[1].split()[0]
    assert quantity in ("x", "v", "rho", "p")
    shown = [int(i) for i in message.split("particle(s): ")[1].split(" (")[0].split(", ")]
    fl = snap.fluid
    if quantity == "x":
        y = snap.x[:, 1]
        assert all(fl[i] and not (0.0 <= y[i] <= 1e-3) for i in shown)
    elif quantity in ("v",):
        assert all(not np.all(np.isfinite(snap.fields["v"][i])) for i in shown)


def test_diverged_run_without_snapshots_still_writes_the_state(tmp_path):
    out = tmp_path / "run"
    code = main(["run", "poiseuille", "--ny", "11", "--nx", "11", "--t-end", "20", "--dt",
                 "0.05", "--allow-unstable-dt", "--out", str(out), "-q", "--no-plot"])
    assert code == 3
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["last_snapshot"]) == 2
    assert [e["step"] for e in json.loads((out / "snapshots/index.json").read_text())
            ["snapshots"]] == [summary["steps"]]


def test_poiseuille_bounds_are_the_plates():
    sim = PoiseuilleCase(ny=11, nx=11).build()
    assert sim.bounds[0, 1] == 0.0 and sim.bounds[1, 1] == pytest.approx(1e-3)
    assert math.isinf(sim.bounds[0, 0])
