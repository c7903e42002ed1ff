"""The run-facing commands: resume, plot, progress output and logging."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.cli import main

SMALL = ["--ny", "11", "--nx", "11", "--t-end", "0.04", "--no-plot", "-q"]


def test_plot_draws_a_snapshot(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "poiseuille", *SMALL, "--snapshot-every", "2", "--formats", "vtk",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["plot", str(out), "--field", "vx", "--time", "0.02"]) == 0
    printed = capsys.readouterr().out
    path = printed.split("wrote ")[1].strip()
    png = Path(path).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5_000
    # the nearest snapshot to 0.02 s is named in the file name
    index = json.loads((out / "snapshots" / "index.json").read_text())["snapshots"]
    nearest = min(index, key=lambda e: abs(e["t"] - 0.02))
    assert path.endswith(f"plot-vx-t{nearest['t']:.6g}.png")
    target = tmp_path / "rho.png"
    assert main(["plot", str(out), "--field", "rho", "--out", str(target)]) == 0
    assert target.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["plot", "{out}", "--field", "temperature"], "unknown field 'temperature'"),
        (["plot", "{out}"], "has no snapshots"),
        (["resume", "{out}/nothing"], "no run directory"),
        (["resume", "{out}"], "no checkpoint at"),
        (["run", "{out}/missing.toml"], "cannot read the configuration"),
        (["run", "poiseuille", "--checkpoint-every", "0"], "every_steps must be an integer >= 1"),
        (["run", "poiseuille", "--fields", "v,vorticity"], "unknown name 'vorticity'"),
        (["run", "poiseuille", "--snapshot-times", "0.1,x"], "comma-separated times"),
    ],
)
def test_bad_requests_are_named(tmp_path, capsys, argv, message):
    out = tmp_path / "run"
    assert main(["run", "poiseuille", *SMALL, "--out", str(out)]) == 0
    capsys.readouterr()
    code = main([a.format(out=out) for a in argv])
    assert code == 2
    assert message in capsys.readouterr().err


def test_progress_bar_shows_time_rate_and_eta(capsys):
    import time

    sim = PoiseuilleCase(ny=11, nx=11).build()
    # slow steps, so that the bar (refreshed at most every 0.1 s) draws mid-run
    sim.run(0.05, progress=True, step_observers=[lambda s: time.sleep(0.04)])
    err = capsys.readouterr().err
    assert "t=" in err and "/0.05 s" in err and "steps/s" in err
    assert "<" in err  # elapsed<remaining


def test_quiet_run_prints_no_progress(tmp_path, capsys):
    assert main(["run", "poiseuille", *SMALL, "--out", str(tmp_path / "r")]) == 0
    captured = capsys.readouterr()
    assert "steps/s]" not in captured.err and "pysph-lite: running" not in captured.out


def test_checkpoints_are_logged(tmp_path, caplog):
    with caplog.at_level(logging.INFO, logger="pysph_lite"):
        assert main(["run", "poiseuille", *SMALL, "--checkpoint-every", "3",
                     "--out", str(tmp_path / "r")]) == 0
    assert any(r.name == "pysph_lite.checkpoint" and "checkpoint at step 3" in r.getMessage()
               for r in caplog.records)


def test_resume_command_finishes_a_run(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", "poiseuille", *SMALL, "--checkpoint-every", "2", "--out", str(out)]) == 0
    assert main(["resume", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "L2 (%)" in printed and "checkpoints" in printed
