"""Checkpoint and restart: a resumed run reaches the uninterrupted run's final state bit for bit."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pysph_lite as sl
from pysph_lite import checkpoint as ckpt
from pysph_lite import config as cfgmod
from pysph_lite import driver
from pysph_lite.boundaries import PeriodicBoundary
from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.cli import main
from pysph_lite.config import CheckpointSpec, RunConfig, SnapshotSpec
from pysph_lite.particles import lattice


def assert_same_state(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert np.asarray(a[key]).dtype == np.asarray(b[key]).dtype, key
        assert np.array_equal(a[key], b[key], equal_nan=True), key


def every_step_states(sim: sl.Simulation, t_end: float, outputs) -> dict[int, dict]:
    saved: dict[int, dict] = {}
    sim.run(t_end, output_times=outputs,
            step_observers=[lambda s: saved.__setitem__(s.step_count, s.state_dict())])
    return saved


@pytest.mark.parametrize(
    ("preset", "integrator", "density"),
    [("default", "leapfrog", "summation"), ("seed", "verlet", "summation"),
     ("default", "verlet", "continuity"), ("seed", "euler", "continuity")],
)
def test_restore_from_every_step_is_exact(preset, integrator, density):
    # Output times force shortened steps, periodic wraps and neighbour-list resets: the
    # state a step observer sees must continue exactly from any of them.
    case = PoiseuilleCase(preset=preset, ny=11, nx=11, integrator=integrator, density=density,
                          h_factor=1.5)
    outputs = [0.011, 0.02, 0.0301]
    ref = case.build()
    ref.run(0.05, output_times=outputs)
    final = ref.state_dict()
    saved = every_step_states(case.build(), 0.05, outputs)
    assert len(saved) == ref.step_count
    for state in saved.values():
        sim = case.build()
        sim.load_state_dict(state)
        if sim.t < 0.05:
            sim.run(0.05, output_times=outputs)
        assert_same_state(final, sim.state_dict())


def shear_wave(U: float = 2e-2) -> sl.Simulation:
    """A doubly periodic shear wave fast enough to rebuild the Verlet list by motion."""
    L, n, nu, rho0 = 1e-3, 16, 1e-6, 1e3
    dx = L / n
    x = lattice(dx, (n, n))
    v = np.zeros_like(x)
    v[:, 0] = U * np.sin(2 * np.pi * x[:, 1] / L)
    v[:, 1] = 0.3 * U * np.cos(2 * np.pi * x[:, 0] / L)
    p = sl.Particles(x=x, v=v, m=np.full(n * n, rho0 * dx**2), rho=np.full(n * n, rho0),
                     fluid=np.ones(n * n, bool))
    return sl.Simulation(
        particles=p, kernel=sl.create("kernels", "cubic_spline", dim=2), h=1.3 * dx,
        eos=sl.create("eos", "tait", c=0.5, rho0=rho0), density=sl.create("density", "summation"),
        viscosity=sl.create("viscosity", "morris", mu=nu * rho0),
        boundaries=[PeriodicBoundary(0, 0.0, L), PeriodicBoundary(1, 0.0, L)],
        integrator=sl.create("integrators", "verlet"), xsph=0.1)


def test_restore_across_neighbour_rebuilds_is_exact():
    ref = shear_wave()
    ref.run(0.01)
    # the trajectory must rebuild the list by motion (not only at t = 0), or this tests less
    assert ref.neighbour_builds >= 3
    final = ref.state_dict()
    saved = every_step_states(shear_wave(), 0.01, ())
    for step in sorted(saved)[:: max(1, len(saved) // 6)]:
        sim = shear_wave()
        sim.load_state_dict(saved[step])
        sim.run(0.01)
        assert_same_state(final, sim.state_dict())


def test_state_of_another_configuration_is_refused():
    state = PoiseuilleCase(ny=11, nx=11).build().state_dict()
    with pytest.raises(sl.ConfigurationError, match="another configuration"):
        PoiseuilleCase(ny=13, nx=11).build().load_state_dict(state)


class Crash(Exception):
    """Stands in for a process dying between two steps."""


def crash_at(step: int):
    def observer(sim):
        if sim.step_count == step:
            raise Crash

    return observer


def small_config(**kw) -> RunConfig:
    base = dict(case="poiseuille", parameters={"ny": 11, "nx": 11}, t_end=0.2, plot=False,
                checkpoint=CheckpointSpec(every_steps=7),
                snapshots=SnapshotSpec(every=5, times=(0.033,), formats=("npz", "vtk")))
    base.update(kw)
    return RunConfig(**base)


def final_checkpoint(out: Path) -> ckpt.Checkpoint:
    state = ckpt.read(out / ckpt.CHECKPOINT_NAME)
    assert state.meta["status"] == "completed"
    return state


def assert_same_run(a: Path, b: Path) -> None:
    sa, sb = final_checkpoint(a), final_checkpoint(b)
    assert_same_state(sa.simulation, sb.simulation)
    assert (a / "profiles.csv").read_text() == (b / "profiles.csv").read_text()
    ja, jb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    assert ja["errors"] == jb["errors"] and ja["steps"] == jb["steps"]
    ia, ib = ((d / "snapshots" / "index.json").read_text() for d in (a, b))
    assert ia == ib
    for entry in json.loads(ia)["snapshots"]:
        for f in entry["files"]:
            if f.endswith(".npz"):
                x, y = sl.io.load(a / f), sl.io.load(b / f)
                assert np.array_equal(x.x, y.x) and x.t == y.t
                for k in x.fields:
                    assert np.array_equal(x.fields[k], y.fields[k])
            else:
                assert (a / f).read_bytes() == (b / f).read_bytes()
    if (a / "particles.pvd").exists():
        assert (a / "particles.pvd").read_text() == (b / "particles.pvd").read_text()


def test_crash_before_the_first_checkpoint_has_nothing_to_resume(tmp_path):
    with pytest.raises(Crash):
        driver.execute(small_config(), tmp_path, step_observers=[crash_at(3)])
    with pytest.raises(sl.ConfigurationError, match="no checkpoint at"):
        driver.resume(tmp_path)


@pytest.mark.parametrize("crash_step", [7, 16, 38])
def test_resume_after_a_crash_between_steps(tmp_path, crash_step):
    ref, run = tmp_path / "ref", tmp_path / "run"
    driver.execute(small_config(), ref)
    with pytest.raises(Crash):
        driver.execute(small_config(), run, step_observers=[crash_at(crash_step)])
    before = ckpt.read(run / ckpt.CHECKPOINT_NAME)
    assert before.meta["status"] == "running" and before.meta["step"] <= crash_step
    summary = driver.resume(run)
    assert summary["status"] == "completed" and summary["restarts"] == 1
    assert_same_run(ref, run)


def test_resume_twice_and_resume_a_finished_run(tmp_path):
    ref, run = tmp_path / "ref", tmp_path / "run"
    driver.execute(small_config(), ref)
    with pytest.raises(Crash):
        driver.execute(small_config(), run, step_observers=[crash_at(10)])
    with pytest.raises(Crash):
        driver.resume(run, step_observers=[crash_at(30)])
    assert driver.resume(run)["restarts"] == 2
    assert_same_run(ref, run)
    # a finished run resumes to itself
    again = driver.resume(run)
    assert again["status"] == "completed" and again["steps"] == final_checkpoint(run).meta["step"]
    assert_same_run(ref, run)


def files_of(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_fresh_run_discards_an_old_checkpoint(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(Crash):
        driver.execute(small_config(), out, step_observers=[crash_at(20)])
    assert (out / ckpt.CHECKPOINT_NAME).exists()
    old_snapshots = sorted((out / "snapshots").glob("*.npz"))
    (out / "notes.txt").write_text("not pysph-lite's")
    before = files_of(out)
    # a new run into the used directory is refused, and nothing of the old one changes ...
    with pytest.raises(sl.ConfigurationError, match=r"holds the files of another run .*"
                                                     r"checkpoint\.npz.*--overwrite.*resume"):
        driver.execute(small_config(checkpoint=None, snapshots=None), out)
    assert files_of(out) == before
    # ... unless asked: then nothing of the old one resumes or stays, but other files do
    driver.execute(small_config(checkpoint=None, snapshots=None), out, overwrite=True)
    assert not (out / ckpt.CHECKPOINT_NAME).exists()
    assert not (out / "particles.pvd").exists() and not (out / "snapshots").exists()
    assert (out / "notes.txt").read_text() == "not pysph-lite's"
    assert not any(p.exists() for p in old_snapshots)
    with pytest.raises(sl.ConfigurationError, match="no checkpoint"):
        driver.resume(out)


def test_checkpoint_holds_no_python_objects(tmp_path):
    out = tmp_path / "run"
    driver.execute(small_config(), out)
    with np.load(out / ckpt.CHECKPOINT_NAME, allow_pickle=False) as z:
        assert not any(z[k].dtype.hasobject for k in z.files)
    with pytest.raises(TypeError, match="Python objects"):
        ckpt.encode({"bad": np.array([{"a": 1}], dtype=object)})
    # a file that is not a checkpoint is named as such
    (out / "checkpoint.npz").write_bytes(b"not a zip file")
    with pytest.raises(sl.ConfigurationError, match="is not a pysph_lite checkpoint"):
        driver.resume(out)


def test_wall_time_checkpoints(tmp_path):
    # every_seconds: a tiny interval writes at nearly every step, the run stays exact
    ref, run = tmp_path / "ref", tmp_path / "run"
    driver.execute(small_config(checkpoint=CheckpointSpec(every_seconds=1e-9)), ref)
    assert final_checkpoint(ref).meta["checkpoints"] >= 10
    with pytest.raises(Crash):
        driver.execute(small_config(checkpoint=CheckpointSpec(every_seconds=1e-9)), run,
                       step_observers=[crash_at(25)])
    driver.resume(run)
    assert_same_run(ref, run)


KILL_ARGS = ["run", "poiseuille", "--ny", "21", "--nx", "11", "--t-end", "1.0",
             "--checkpoint-every", "25", "--snapshot-every", "50", "--quiet", "--no-plot"]


def test_sigkill_at_a_random_moment_then_resume(tmp_path):
    """A real CLI process killed with SIGKILL after its first checkpoint, then resumed."""
    ref, run = tmp_path / "ref", tmp_path / "run"
    assert main([*KILL_ARGS, "--out", str(ref)]) == 0
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    proc = subprocess.Popen([sys.executable, "-m", "pysph_lite.cli", *KILL_ARGS, "--out",
                             str(run)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env=env)
    try:
        deadline = time.monotonic() + 120
        while not (run / ckpt.CHECKPOINT_NAME).exists():
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.005)
        delay = random.Random(os.urandom(8)).uniform(0.0, 0.5)
        time.sleep(delay)
        alive = proc.poll() is None
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    # the run of ~750 steps takes seconds after its first checkpoint (step 25)
    assert alive, f"the run finished before the kill ({delay:.3f} s after the first checkpoint)"
    killed_at = ckpt.read(run / ckpt.CHECKPOINT_NAME)
    assert killed_at.meta["status"] == "running", delay
    # the kill left only whole files (temporary ones may remain and are cleaned on resume)
    for path in run.rglob("*.npz"):
        if not path.name.startswith("."):
            with np.load(path, allow_pickle=False) as z:
                z.files  # noqa: B018 - opening the zip directory proves the file is whole
    assert main(["resume", str(run), "--quiet"]) == 0
    assert not [p for p in run.rglob(".*") if p.is_file()], "temporary files left"
    assert_same_run(ref, run)
    state = final_checkpoint(run)
    assert state.meta["restarts"] == 1, delay


def test_interrupted_run_says_so(tmp_path):
    def interrupt(sim):
        if sim.step_count == 12:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        driver.execute(small_config(), tmp_path, step_observers=[interrupt])
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 12
    assert driver.resume(tmp_path)["status"] == "completed"


def test_a_completed_run_continues_to_a_later_end_time(tmp_path, capsys):
    # resume(t_end=...) carries a finished run on: its state, files and summary are those of
    # a run configured to the later end with the same report times (the run's own, then the
    # case's beyond its former end), and config.resolved.toml says so.
    from pysph_lite.runner import report_times

    case = PoiseuilleCase(ny=11, nx=11)
    times = report_times(case, 0.2) + [t for t in report_times(case, 0.35) if t > 0.2]
    ref, run = tmp_path / "ref", tmp_path / "run"
    driver.execute(small_config(t_end=0.35, report_times=tuple(times)), ref)
    driver.execute(small_config(), run)
    assert final_checkpoint(run).meta["step"] < final_checkpoint(ref).meta["step"]
    summary = driver.resume(run, t_end=0.35)
    assert summary["status"] == "completed" and summary["restarts"] == 1
    assert_same_run(ref, run)
    resolved = cfgmod.tomllib.loads((run / "config.resolved.toml").read_text())["run"]
    assert resolved["t_end"] == 0.35 and resolved["report_times"] == times
    # and now it is complete at 0.35 s: an end time not after its checkpoint is refused
    with pytest.raises(sl.ConfigurationError, match=r"to t = 0.3 s: its checkpoint is at "
                                                     r"t = 0.35 s already"):
        driver.resume(run, t_end=0.3)
    for bad in (float("nan"), -1.0, 0.0):
        with pytest.raises(sl.ConfigurationError, match=r"finite time > 0 \(s\), got"):
            driver.resume(run, t_end=bad)
    assert driver.resume(run)["steps"] == final_checkpoint(ref).meta["step"]
    capsys.readouterr()
    assert main(["resume", str(run), "--t-end", "0.2", "-q"]) == 2
    assert "its checkpoint is at t = 0.35 s already" in capsys.readouterr().err
