"""The command line: run writes summary.json, profiles.csv and the plot; bad input is named."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.cli import main


def test_run_poiseuille_writes_the_files(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "poiseuille", "--t-end", "0.045", "--ny", "21", "--nx", "11",
                 "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "L2 (%)" in printed and "0.0225" in printed
    summary = json.loads((out / "summary.json").read_text())
    for key in ("case", "preset", "n_fluid", "n_wall", "steps", "dt", "wall_time_s", "errors"):
        assert key in summary
    assert summary["case"] == "poiseuille" and summary["preset"] == "default"
    assert summary["n_fluid"] == 21 * 11
    assert [e["t"] for e in summary["errors"]] == pytest.approx([0.0225, 0.045])
    assert all({"t", "l2", "linf"} <= set(e) for e in summary["errors"])
    with open(out / "profiles.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["t", "x", "y", "vx"]
    assert len(rows) == 2 * 21 * 11
    # y from the lower plate, inside the channel; profiles agree with the summary's errors
    ys = np.array([float(r["y"]) for r in rows])
    assert ys.min() > 0 and ys.max() < 1e-3
    case = PoiseuilleCase(ny=21, nx=11)
    last = [r for r in rows if float(r["t"]) == pytest.approx(0.045)]
    y = np.array([float(r["y"]) for r in last])
    vx = np.array([float(r["vx"]) for r in last])
    l2 = np.sqrt(np.mean(((vx - case.exact(y, 0.045)) / case.v0) ** 2))
    assert l2 == pytest.approx(summary["errors"][-1]["l2"], rel=1e-9)
    png = (out / "poiseuille.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "poiseuille", "--preset", "fast"],
         "unknown preset 'fast'; available: default, morris, seed-walls-fixed, seed"),
        (["run", "poiseuille", "--ny", "1"], "ny must be an integer >= 3, got 1"),
        (["run", "poiseuille", "--dt", "-1"], "dt must be a finite number > 0, got -1.0"),
        (["run", "poiseuille", "--set", "kernel=nope"], "no kernels component named 'nope'"),
        (["run", "poiseuille", "--set", "colour=3"], "has no parameter(s) colour"),
        (["run", "poiseuille", "--dt", "0.01"], "exceeds the stability limit"),
        (["run", "nocase"],
         "no cases component named 'nocase'; available: cavity, couette, "),
    ],
)
def test_bad_input_is_named(argv, message, capsys, tmp_path):
    code = main([*argv, "--out", str(tmp_path / "x")])
    assert code == 2
    assert message in capsys.readouterr().err


def _console(code: str) -> subprocess.CompletedProcess[str]:
    # Buffered streams, as a terminal-less run has them: what is printed must be flushed.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False, env=env)


def test_the_command_runs_the_exit_handlers_and_keeps_its_exit_code():
    # console() skips the interpreter's teardown, not what the normal exit runs.
    out = _console("import atexit, sys\n"
                   "atexit.register(lambda: print('atexit ran'))\n"
                   "sys.argv = ['pysph-lite', 'run', 'poiseuille', '--ny', '-3']\n"
                   "from pysph_lite.cli import console\n"
                   "console()\n")
    assert out.returncode == 2, out.stderr
    assert "must be an integer >= 3" in out.stderr
    assert out.stdout.strip().endswith("atexit ran")


def test_the_command_exits_normally_while_another_thread_runs():
    # A non-daemon thread still running when the command returns is waited for.
    out = _console("import sys, threading, time\n"
                   "import pysph_lite.cli as cli\n"
                   "returned = threading.Event()\n"
                   "def late():\n"
                   "    returned.wait(60)\n"
                   "    time.sleep(0.3)\n"
                   "    print('thread done', flush=True)\n"
                   "threading.Thread(target=late).start()\n"
                   "main = cli.main\n"
                   "def command(*args):\n"
                   "    code = main(*args)\n"
                   "    returned.set()\n"
                   "    return code\n"
                   "cli.main = command\n"
                   "sys.argv = ['pysph-lite', 'plugins']\n"
                   "cli.console()\n")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("thread done")


def test_the_command_exits_normally_under_a_profiler(tmp_path):
    # A profiler writes its results at the interpreter's teardown.
    prof = tmp_path / "plugins.prof"
    out = _console("import cProfile, sys\n"
                   "sys.argv = ['pysph-lite', 'plugins']\n"
                   "from pysph_lite.cli import console\n"
                   f"cProfile.run('console()', {str(prof)!r})\n")
    assert out.returncode == 0, out.stderr
    assert prof.stat().st_size > 0
