"""No lost data: what a run does with its directory, a full disk, Ctrl-C, sizes and old files."""

from __future__ import annotations

import errno
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pysph_lite as sl
from pysph_lite import checkpoint as ckpt
from pysph_lite import driver, resources
from pysph_lite.cli import main
from pysph_lite.config import CheckpointSpec, RunConfig, SnapshotSpec
from pysph_lite.interrupt import StepInterrupt, is_interrupt

SMALL = ["--ny", "11", "--nx", "11", "--no-plot", "-q"]


def files_of(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def same_final_state(a: Path, b: Path) -> None:
    sa, sb = ckpt.read(a / ckpt.CHECKPOINT_NAME), ckpt.read(b / ckpt.CHECKPOINT_NAME)
    assert sa.meta["status"] == sb.meta["status"] == "completed"
    assert sa.simulation.keys() == sb.simulation.keys()
    for key in sa.simulation:
        assert np.array_equal(sa.simulation[key], sb.simulation[key], equal_nan=True), key
    assert (a / "profiles.csv").read_text() == (b / "profiles.csv").read_text()


@pytest.fixture
def earlier_run(tmp_path) -> Path:
    """A finished morris run with checkpoints and snapshots."""
    out = tmp_path / "v"
    assert main(["run", "poiseuille", "--preset", "morris", "--ny", "11", "--nx", "11",
                 "--t-end", "0.02", "--checkpoint-every", "5", "--snapshot-every", "5",
                 "--formats", "npz,vtk", "-q", "--out", str(out)]) == 0
    return out


# ---- a bad --t-end does not touch an earlier run ------------------------------------------------
@pytest.mark.parametrize("t_end", ["nan", "0", "-1", "-inf"])
def test_a_bad_t_end_leaves_an_earlier_run_alone(earlier_run, t_end, capsys):
    before = files_of(earlier_run)
    code = main(["run", "poiseuille", "--preset", "morris", f"--t-end={t_end}", "--out",
                 str(earlier_run)])
    assert code == 2
    assert "--t-end must be a finite time > 0 (s)" in capsys.readouterr().err
    assert files_of(earlier_run) == before


def test_a_run_config_refuses_a_bad_t_end():
    for bad in (float("nan"), 0.0, -1.0, float("inf"), "1"):
        with pytest.raises(sl.ConfigurationError, match="t_end"):
            RunConfig(case="poiseuille", t_end=bad)


def test_overwrite_replaces_exactly_the_earlier_run(earlier_run, capsys):
    (earlier_run / "notes.txt").write_text("mine")
    (earlier_run / "plot-vx-t0.02.png").write_bytes(b"old plot")
    assert main(["run", "poiseuille", *SMALL, "--t-end", "0.005", "--out", str(earlier_run),
                 "--overwrite"]) == 0
    printed = capsys.readouterr().out
    # --no-plot: the old figure is gone and no figure is reported
    assert "png" not in printed
    left = sorted(files_of(earlier_run))
    assert left == ["config.resolved.toml", "forces.csv", "notes.txt", "profiles.csv",
                    "summary.json"]
    assert json.loads((earlier_run / "summary.json").read_text())["preset"] == "default"


def test_a_fresh_run_removes_temporary_files_of_a_kill(tmp_path):
    out = tmp_path / "r"
    (out / "snapshots").mkdir(parents=True)
    junk = [out / ".summary.abc123.tmp.json", out / ".checkpoint.x1.tmp.npz",
            out / "snapshots" / ".snap_0000005.zz.tmp.npz"]
    for j in junk:
        j.write_bytes(b"half a file")
    (out / ".hidden-but-mine").write_text("stays")
    assert main(["run", "poiseuille", *SMALL, "--t-end", "0.005", "--snapshot-every", "2",
                 "--out", str(out)]) == 0
    assert not any(j.exists() for j in junk)
    assert (out / ".hidden-but-mine").read_text() == "stays"


# ---- a configuration's output directory ---------------------------------------------------------
def test_the_output_directory_of_a_configuration_is_relative_to_it(tmp_path, monkeypatch):
    folder = tmp_path / "cfgs"
    folder.mkdir()
    (folder / "run.toml").write_text(
        '[case]\nname = "poiseuille"\n[case.parameters]\nny = 11\nnx = 11\n[run]\n'
        't_end = 0.005\n[output]\nplot = false\ndirectory = "out"\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert main(["run", str(folder / "run.toml"), "-q"]) == 0
    assert (folder / "out" / "summary.json").is_file()
    assert not (elsewhere / "out").exists()


def test_a_configuration_pointing_at_another_run_is_refused(earlier_run, capsys):
    (earlier_run.parent / "cfgs").mkdir()
    cfg = earlier_run.parent / "cfgs" / "run.toml"
    cfg.write_text('[case]\nname = "poiseuille"\n[output]\ndirectory = "../v"\n')
    before = files_of(earlier_run)
    assert main(["run", str(cfg), "-q"]) == 2
    assert "holds the files of another run" in capsys.readouterr().err
    assert files_of(earlier_run) == before


# ---- a full disk --------------------------------------------------------------------------------
def enospc_after(n: int, real):
    """``real``, raising ENOSPC from its (n+1)-th call on."""
    calls = {"n": 0}

    def writer(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > n:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(*args, **kwargs)

    return writer


CK_ARGS = ["run", "poiseuille", "--ny", "11", "--nx", "11", "--t-end", "0.05",
           "--checkpoint-every", "4", "--snapshot-every", "3", "--formats", "npz", "-q",
           "--no-plot"]


@pytest.mark.parametrize(("module", "name", "n"), [
    ("pysph_lite.checkpoint", "atomic_write_bytes", 2),   # the third checkpoint
    ("pysph_lite.io", "write_npz", 3),                    # the fourth snapshot
    ("pysph_lite.runner", "write_json", 1),               # summary.json at a report time
    ("pysph_lite.output", "atomic_write_bytes", 9),       # whatever is written tenth
])
def test_a_full_disk_stops_the_run_cleanly(tmp_path, monkeypatch, capsys, module, name, n):
    ref, out = tmp_path / "ref", tmp_path / "run"
    assert main([*CK_ARGS, "--out", str(ref)]) == 0
    import importlib

    mod = importlib.import_module(module)
    monkeypatch.setattr(mod, name, enospc_after(n, getattr(mod, name)))
    capsys.readouterr()
    code = main([*CK_ARGS, "--out", str(out)])
    err = capsys.readouterr().err
    monkeypatch.undo()
    assert code == 4 and "Traceback" not in err
    assert "No space left on device" in err and "cannot write" in err
    summary = json.loads((out / "summary.json").read_text())
    if module == "pysph_lite.output":
        # every later write fails too: summary.json keeps its last whole version, and says so
        assert summary["status"] == "failed" or "summary.json could not be updated" in err
    elif name != "write_json":
        assert summary["status"] == "failed"
        assert "No space left on device" in summary["message"]
    # the last good checkpoint is whole, and continues to the uninterrupted run's state
    if (out / ckpt.CHECKPOINT_NAME).exists():
        assert ckpt.read(out / ckpt.CHECKPOINT_NAME).meta["status"] == "running"
        assert not [p for p in out.rglob(".*") if p.is_file()], "temporary files left"
        assert main(["resume", str(out), "-q"]) == 0
        same_final_state(ref, out)


def test_a_full_disk_before_anything_is_written(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("pysph_lite.output.os.fsync",
                        enospc_after(0, os.fsync))
    code = main(["run", "poiseuille", *SMALL, "--t-end", "0.005", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 4 and "Traceback" not in err and "config.resolved.toml" in err
    assert not [p for p in (tmp_path / "r").rglob("*") if p.is_file()]


def test_a_failed_write_in_a_convergence_study_is_clean(tmp_path, monkeypatch, capsys):
    import pysph_lite.runner as runner

    monkeypatch.setattr(runner, "write_csv", enospc_after(0, runner.write_csv))
    code = main(["convergence", "poiseuille", "--levels", "2", "--ny", "11", "--nx", "8",
                 "--t-end", "0.0225", "--out", str(tmp_path / "c"), "-q"])
    err = capsys.readouterr().err
    assert code == 4 and "No space left on device" in err and "Traceback" not in err
    summary = json.loads((tmp_path / "c" / "level0" / "summary.json").read_text())
    assert summary["status"] == "failed"


# ---- an error in the code -----------------------------------------------------------------------
def test_an_error_in_a_measurement_stops_the_run_as_failed(tmp_path, monkeypatch, capsys):
    # A case's results raising from the third report time on (a bug, as a division by zero in
    # a measurement once was): the error goes on with its traceback, summary.json says
    # 'failed' with the error, and the last checkpoint continues the run once it is fixed.
    from pysph_lite.cases.poiseuille import PoiseuilleCase

    ref, out = tmp_path / "ref", tmp_path / "run"
    assert main([*CK_ARGS, "--out", str(ref)]) == 0
    real, calls = PoiseuilleCase.results, {"n": 0}

    def results(self, records, forces):
        calls["n"] += 1
        if calls["n"] >= 3:
            raise ZeroDivisionError("float division by zero")
        return real(self, records, forces)

    monkeypatch.setattr(PoiseuilleCase, "results", results)
    capsys.readouterr()
    with pytest.raises(ZeroDivisionError):
        main([*CK_ARGS, "--out", str(out)])
    err = capsys.readouterr().err
    monkeypatch.undo()
    assert "the run stopped on an error (ZeroDivisionError" in err
    assert "says 'failed'" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert summary["message"] == "ZeroDivisionError: float division by zero"
    assert ckpt.read(out / ckpt.CHECKPOINT_NAME).meta["status"] == "running"
    assert main(["resume", str(out), "-q"]) == 0
    same_final_state(ref, out)


# ---- Ctrl-C -------------------------------------------------------------------------------------
@pytest.fixture
def ctrl_c_enabled():
    """Python's own Ctrl-C handler, also when the tests were started with SIGINT ignored
    (a job sent to the background of a non-interactive shell inherits that)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _sigint_default() -> None:  # in the child, before Python starts
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_step_interrupt_defers_the_first_ctrl_c_and_restores_the_handler(ctrl_c_enabled):
    before = signal.getsignal(signal.SIGINT)
    with StepInterrupt(notify=False) as stop:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)
        assert stop.requested
        with pytest.raises(KeyboardInterrupt):
            stop(None)
        # a second Ctrl-C interrupts at once
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)
    assert signal.getsignal(signal.SIGINT) is before


def test_sigterm_is_deferred_like_ctrl_c_and_its_default_restored():
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        pytest.skip("SIGTERM has a handler in this process")
    with StepInterrupt(notify=False) as stop:
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)
        assert stop.requested
        with pytest.raises(KeyboardInterrupt):
            stop(None)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_an_application_handler_is_left_alone():
    calls = []
    previous = signal.signal(signal.SIGINT, lambda s, f: calls.append(s))
    try:
        with StepInterrupt(notify=False) as stop:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
        assert calls and not stop.requested
    finally:
        signal.signal(signal.SIGINT, previous)


def test_the_compiled_paths_system_error_counts_as_an_interrupt():
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as inner:
            raise SystemError("CPUDispatcher(mls_fit) returned a result with an exception "
                              "set") from inner
    except SystemError as exc:
        assert is_interrupt(exc)
    assert not is_interrupt(SystemError("something else"))


def test_ctrl_c_in_process_stops_at_a_step_boundary(tmp_path, ctrl_c_enabled):
    cfg = RunConfig(case="poiseuille", preset="morris", parameters={"ny": 11, "nx": 11},
                    t_end=0.2, plot=False, checkpoint=CheckpointSpec(every_steps=7),
                    snapshots=SnapshotSpec(every=5, formats=("npz",)))
    run, ref = tmp_path / "run", tmp_path / "ref"

    def ctrl_c(sim):
        if sim.step_count == 12:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        driver.execute(cfg, run, step_observers=[ctrl_c])
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 12
    # the stop wrote a checkpoint of step 12 (the periodic ones are at steps 7 and 14):
    # nothing done before the stop is lost, and the run continues exactly from it
    assert ckpt.read(run / ckpt.CHECKPOINT_NAME).meta["step"] == 12
    assert summary["checkpoints"] == 2
    assert main(["resume", str(run), "-q"]) == 0
    driver.execute(cfg, ref)
    same_final_state(ref, run)


def _ctrl_c_run(out: Path, args: list[str], signum: int = signal.SIGINT) -> tuple[int, str]:
    proc = subprocess.Popen([sys.executable, "-m", "pysph_lite.cli", *args, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=_sigint_default)
    try:
        deadline = time.monotonic() + 120
        while not (out / ckpt.CHECKPOINT_NAME).exists():
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.005)
        time.sleep(0.1)
        assert proc.poll() is None, "the run ended before Ctrl-C"
        proc.send_signal(signum)
        proc.wait(timeout=60)
        return proc.returncode, proc.stderr.read().decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()


@pytest.mark.parametrize(("backend", "size", "signum"), [
    ("auto", ["--ny", "41", "--nx", "21"], signal.SIGINT),
    ("python", ["--ny", "12", "--nx", "11"], signal.SIGINT),
    # SIGTERM (kill, batch schedulers) is taken as Ctrl-C is; without the handler the
    # process ends at once and summary.json is left "running"
    ("auto", ["--ny", "41", "--nx", "21"], signal.SIGTERM)])
def test_ctrl_c_on_both_paths(tmp_path, backend, size, signum):
    # the compiled path (auto: morris runs compiled) used to end in a SystemError, rc 1 and
    # status "running" about every other time; both paths now stop at a step boundary
    args = ["run", "poiseuille", "--preset", "morris", *size, "--t-end", "1.0",
            "--set", f"backend={backend}", "--checkpoint-every", "50", "-q", "--no-plot"]
    code, err = _ctrl_c_run(tmp_path / "run", args, signum)
    assert code == 130, err
    assert "Traceback" not in err and "SystemError" not in err
    assert "interrupted" in err
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert main(["resume", str(tmp_path / "run"), "-q"]) == 0
    assert main([*args, "--out", str(tmp_path / "ref")]) == 0
    same_final_state(tmp_path / "ref", tmp_path / "run")


# ---- sizes --------------------------------------------------------------------------------------
def test_memory_above_half_of_what_is_available_warns(tmp_path, monkeypatch, caplog):
    cfg = RunConfig(case="poiseuille", parameters={"ny": 11, "nx": 11}, t_end=0.005, plot=False)
    _, sim = cfg.build()
    need = resources.estimate_memory(sim).nbytes
    monkeypatch.setattr(resources, "available_memory", lambda: int(1.5 * need))
    with caplog.at_level(logging.WARNING, logger="pysph_lite"):
        driver.execute(cfg, tmp_path / "r")
    assert any("more than half of the" in r.getMessage() for r in caplog.records)
    monkeypatch.setattr(resources, "available_memory", lambda: int(0.9 * need))
    with pytest.raises(sl.ConfigurationError, match=r"needs about .* of memory \(.*particles "
                                                     r"with about .* neighbours.*available"):
        driver.execute(cfg, tmp_path / "r2")
    assert not (tmp_path / "r2").exists()


def test_many_steps_warn_and_absurd_step_counts_are_refused(tmp_path, monkeypatch, caplog):
    monkeypatch.setattr(resources, "WARN_STEPS", 5)
    cfg = RunConfig(case="poiseuille", parameters={"ny": 11, "nx": 11}, t_end=0.02, plot=False)
    with caplog.at_level(logging.WARNING, logger="pysph_lite"):
        driver.execute(cfg, tmp_path / "r")
    assert any("will take about" in r.getMessage() and "steps" in r.getMessage()
               for r in caplog.records)
    with pytest.raises(sl.ConfigurationError, match=r"about 1e\+30 steps \(dt = 1e-30 s"):
        driver.execute(RunConfig(case="poiseuille", parameters={"dt": 1e-30}), tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_available_memory_is_known_here():
    assert resources.available_memory() > 10**6


# ---- old files, finished runs, names ------------------------------------------------------------
def test_resuming_a_finished_run_changes_nothing(earlier_run, capsys):
    before = files_of(earlier_run)
    for _ in range(2):
        assert main(["resume", str(earlier_run)]) == 0
    assert files_of(earlier_run) == before
    out = capsys.readouterr().out
    assert "already complete" in out and "(2 checkpoints" in out


def test_a_file_named_like_a_case_is_not_a_configuration(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    Path("couette").write_text("not a configuration\n")
    assert main(["run", "couette", *SMALL, "--t-end", "0.005", "--out", "c"]) == 0
    assert json.loads(Path("c/summary.json").read_text())["case"] == "couette"
    assert main(["run", "./couette", "--out", "d"]) == 2
    assert "couette is not valid TOML" in capsys.readouterr().err


def test_snapshot_and_report_times_beyond_t_end_are_refused(tmp_path):
    cfg = RunConfig(case="poiseuille", parameters={"ny": 11, "nx": 11}, t_end=0.01,
                    snapshots=SnapshotSpec(times=(0.005, 0.5), formats=("npz",)))
    with pytest.raises(sl.ConfigurationError, match=r"snapshot times lie beyond t_end = "
                                                     r"0\.01 s and would never be written: "
                                                     r"0\.5 s;"):
        driver.execute(cfg, tmp_path / "r")
    cfg = RunConfig(case="poiseuille", parameters={"ny": 11, "nx": 11}, t_end=0.01,
                    report_times=(0.005, 0.02))
    with pytest.raises(sl.ConfigurationError, match=r"report times lie beyond t_end = 0\.01 s: "
                                                     r"0\.02 s;"):
        driver.execute(cfg, tmp_path / "r")
    # many of them: counted, with the first and the last, not all listed
    cfg = RunConfig(case="poiseuille", parameters={"ny": 11, "nx": 11}, t_end=0.01,
                    report_times=tuple(0.001 * k for k in range(1, 501)))
    with pytest.raises(sl.ConfigurationError, match=r"t_end = 0\.01 s: 490 of the 500, "
                                                     r"0\.011 to 0\.5 s;") as err:
        driver.execute(cfg, tmp_path / "r")
    assert len(str(err.value)) < 200
    assert not (tmp_path / "r").exists()


def test_convergence_refuses_another_study_and_overwrites_on_request(tmp_path, capsys):
    out = tmp_path / "c"
    args = ["convergence", "poiseuille", "--levels", "2", "--ny", "11", "--nx", "8",
            "--t-end", "0.0225", "--out", str(out), "-q"]
    assert main(args) == 0
    before = files_of(out)
    assert main(args) == 2
    assert "holds the files of another run" in capsys.readouterr().err
    assert files_of(out) == before
    assert main([*args, "--resume"]) == 0
    (out / "mine.txt").write_text("x")
    assert main([*args, "--overwrite"]) == 0
    assert (out / "mine.txt").exists() and (out / "convergence.json").exists()


def test_the_old_figure_and_paraview_index_do_not_survive_an_overwrite(earlier_run):
    assert (earlier_run / "poiseuille.png").exists()
    shutil.rmtree(earlier_run / "snapshots")  # even without an index, the .pvd is the run's
    assert main(["run", "couette", *SMALL, "--t-end", "0.005", "--out", str(earlier_run),
                 "--overwrite"]) == 0
    assert not (earlier_run / "poiseuille.png").exists()
    assert not (earlier_run / "particles.pvd").exists()
