"""The run-facing commands: resume, plot, progress output and logging."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.cli import main
from pysph_lite.errors import ConfigurationError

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


def test_progress_lines_give_time_step_rate_and_time_left():
    import io
    import re
    import time

    from pysph_lite.monitors import Progress

    sim = PoiseuilleCase(ny=11, nx=11).build()
    out = io.StringIO()
    bar = Progress(sim.t, 0.05, style="lines", interval=0.05, stream=out)
    bar.open(sim)
    while sim.t < 0.05 - 1e-12:
        sim.step(min(sim.stability_limits()["dt"], 0.05 - sim.t))
        time.sleep(0.02)
        bar.after_step(sim, False)
    bar.close()
    lines = out.getvalue().splitlines()
    # one line per interval of wall time, not one per step
    assert 2 <= len(lines) < sim.step_count, lines
    pattern = re.compile(r"pysph-lite: t = ([0-9.e-]+) of 0.05 s \(([0-9.]+) %\), step (\d+), "
                         r"[0-9.e+]+ steps/s, \d+ s so far, \d+ s left$")
    seen = [pattern.match(line) for line in lines]
    assert all(seen), lines
    t = [float(m.group(1)) for m in seen]
    steps = [int(m.group(3)) for m in seen]
    assert t == sorted(t) and steps == sorted(steps) and 0 < t[0] < 0.05
    assert float(seen[0].group(2)) == pytest.approx(100 * t[0] / 0.05, abs=0.06)


def test_progress_style_is_checked():
    sim = PoiseuilleCase(ny=11, nx=11).build()
    with pytest.raises(ConfigurationError, match="progress must be False, True, 'bar' or 'lines', "
                                                 "got 'dots'"):
        sim.run(0.01, progress="dots")


def test_a_short_run_to_a_file_writes_neither_bar_nor_lines(tmp_path):
    import subprocess
    import sys

    # stderr to a file: no bar, and a run shorter than the minute between lines writes none
    log = tmp_path / "err.log"
    with log.open("w") as err:
        code = subprocess.call([sys.executable, "-m", "pysph_lite.cli", "run", "poiseuille",
                                *SMALL[:-1], "--out", str(tmp_path / "r")], stderr=err,
                               stdout=subprocess.DEVNULL)
    assert code == 0
    text = log.read_text()
    assert "\r" not in text and "steps/s" not in text, text


def test_run_and_resume_to_a_file_write_progress_lines(tmp_path, capsys, monkeypatch):
    from pysph_lite import monitors

    # capsys's stderr is not a terminal: the commands take lines, here one per step
    monkeypatch.setattr(monitors, "LINE_INTERVAL", 0.0)
    out = tmp_path / "r"
    assert main(["run", "poiseuille", *SMALL[:-1], "--checkpoint-every", "2",
                 "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "pysph-lite: t = " in err and " of 0.04 s (" in err and "\r" not in err
    assert main(["resume", str(out), "--t-end", "0.06"]) == 0
    err = capsys.readouterr().err
    assert " of 0.06 s (" in err and "steps/s" in err
    assert main(["run", "poiseuille", *SMALL, "--out", str(tmp_path / "q")]) == 0
    assert "pysph-lite: t = " not in capsys.readouterr().err  # --quiet: none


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
