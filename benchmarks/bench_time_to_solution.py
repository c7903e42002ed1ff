"""Time to solution: the paper's channel at 41 rows across, run to steady state (t = 1 s).

Whole process against whole process, measured back to back on one machine:

* pysph_lite: the README's main command, ``pysph-lite run poiseuille`` (default
  preset: consistent operators, the most accurate), in a subprocess, with its
  figure and files. It runs twice: once with an empty cache of compiled loops
  (the first run after an install: this time includes compiling, reported
  separately), then again (every later run); the second is the one compared.
* PySPH (if ``--pysph-python`` can import it): its own Poiseuille example
  (``pysph.examples.poiseuille``: transport-velocity formulation, quintic
  kernel, h = Δx) at the same resolution, one thread, in a subprocess after a
  short warm-up run that compiles its equations. That example is this channel
  in scaled units (width 1, ν = 0.01, steady at t = 100); only its spacing is
  set to 1/41. Its error is measured against the same exact solution.

Each process is timed by the clock (wall time: what a user waits) and by the
CPU time it used (user + system, from the operating system's accounting of
the child). On a quiet machine the two agree; on a busy one the wall time
mostly measures the wait for a core, and the CPU time is the fairer ratio.

With ``--repeat N`` it runs N such pairs back to back and gives the ratio of the
medians, of the fastest runs and the range over the pairs: on a shared machine
a short process is slowed by others more, in proportion, than a long one, so one pair
can land far from the typical ratio.

    python benchmarks/bench_time_to_solution.py [--pysph-python /path/to/python] [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

PYSPH_DRIVER = textwrap.dedent("""
    import json, sys
    import pysph.examples.poiseuille as ex

    rows, out, tf = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    ex.dx = 1.0 / rows
    ex.ghost_extent = 5 * ex.dx
    ex.h0 = ex.hdx * ex.dx
    app = ex.PoiseuilleFlow(fname="poiseuille")
    app.run(["-d", out, "--tf", tf, "--pfreq", "1000000000", "--disable-output"])
    fluid = app.particles[0]
    print(json.dumps({"steps": int(app.solver.count), "n_fluid": int(fluid.y.size),
                      "t": float(app.solver.t), "y": fluid.y.tolist(), "u": fluid.u.tolist(),
                      "fx": app.fx, "nu": app.nu, "vmax": app.Vmax}))
""")


def pysph_lite_command() -> list[str]:
    """The installed ``pysph-lite`` next to this interpreter (as the README installs it)."""
    exe = Path(sys.executable).with_name("pysph-lite")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "pysph_lite.cli"]


def _children_cpu() -> float:
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def run_pysph_lite(tmp: Path, env: dict[str, str], extra: list[str]) -> dict:
    out = tmp / "poiseuille-default"
    shutil.rmtree(out, ignore_errors=True)
    t0, c0 = time.perf_counter(), _children_cpu()
    proc = subprocess.run([*pysph_lite_command(), "run", "poiseuille", "--out", str(out), *extra],
                          capture_output=True, text=True, env=env, check=False)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if proc.returncode != 0:
        raise SystemExit(f"pysph-lite failed:\n{proc.stderr[-3000:]}")
    summary = json.loads((out / "summary.json").read_text())
    compiled = re.search(r"compiling the loops took ([0-9.]+) s", proc.stdout)
    return {"process_s": wall, "cpu_s": cpu, "steps": summary["steps"],
            "n_fluid": summary["n_fluid"],
            "backend": summary.get("backend"), "run_s": summary["wall_time_s"],
            "compile_s": float(compiled.group(1)) if compiled else 0.0,
            "l2": max(e["l2"] for e in summary["errors"]),
            "l2_final": summary["errors"][-1]["l2"]}


def run_pysph(python: str, rows: int, warm_up: bool = True) -> dict | None:
    probe = subprocess.run([python, "-c", "import pysph"], capture_output=True, check=False)
    if probe.returncode != 0:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        driver = Path(tmp) / "drive_pysph.py"
        driver.write_text(PYSPH_DRIVER)
        env = dict(os.environ, OMP_NUM_THREADS="1")
        if warm_up:
            warm = subprocess.run([python, str(driver), str(rows), str(Path(tmp) / "w"), "0.1"],
                                  capture_output=True, text=True, env=env, check=False)
            if warm.returncode != 0:
                print(warm.stderr[-3000:], file=sys.stderr)
                return None
        t0, c0 = time.perf_counter(), _children_cpu()
        proc = subprocess.run([python, str(driver), str(rows), str(Path(tmp) / "o"), "100"],
                              capture_output=True, text=True, env=env, check=False)
        wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if proc.returncode != 0:
        print(proc.stderr[-3000:], file=sys.stderr)
        return None
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    import numpy as np

    from pysph_lite.cases.poiseuille import poiseuille_velocity

    y, u = np.array(data["y"]), np.array(data["u"])
    exact = poiseuille_velocity(y, data["t"], l=1.0, nu=data["nu"], F=data["fx"])
    err = (u - exact) / data["vmax"]
    data["process_s"] = wall
    data["cpu_s"] = cpu
    data["l2_final"] = float(np.sqrt(np.mean(err * err)))
    return data


def _ratios(theirs: list[float], ours: list[float]) -> str:
    med = statistics.median(theirs) / statistics.median(ours)
    if len(ours) == 1:
        return f"{med:.1f}"
    pairs = [a / b for a, b in zip(theirs, ours, strict=True)]
    return (f"{med:.1f} (medians), {min(theirs) / min(ours):.1f} (fastest runs), "
            f"{min(pairs):.1f}-{max(pairs):.1f} (each pair)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pysph-python", default=sys.executable)
    parser.add_argument("--rows", type=int, default=41)
    parser.add_argument("--repeat", type=int, default=1,
                        help="pairs of runs (pysph_lite, then PySPH), back to back")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error(f"--repeat must be an integer >= 1, got {args.repeat}")
    ours_runs: list[dict] = []
    theirs_runs: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        cold = dict(os.environ, PYSPH_LITE_CACHE=str(tmp / "cache"),
                    NUMBA_CACHE_DIR=str(tmp / "numba-cache"))
        first = run_pysph_lite(tmp, cold, [])
        print(f"pysph_lite, first run (empty cache of compiled loops): {first['process_s']:.2f} "
              f"s for the whole process ({first['cpu_s']:.2f} s CPU), of which compiling "
              f"{first['compile_s']:.1f} s", flush=True)
        for k in range(args.repeat):
            ours = run_pysph_lite(tmp, cold, [])
            ours_runs.append(ours)
            print(f"pysph_lite `pysph-lite run poiseuille` ({ours['backend']}): "
                  f"{ours['n_fluid']} fluid particles, {ours['steps']} steps, "
                  f"{ours['process_s']:.2f} s for the whole process ({ours['cpu_s']:.2f} s CPU) "
                  f"({ours['run_s']:.2f} s stepping and measuring); L2 max over report times "
                  f"{100 * ours['l2']:.4f} %, at t = 1 s {100 * ours['l2_final']:.5f} % of v0",
                  flush=True)
            theirs = run_pysph(args.pysph_python, args.rows, warm_up=k == 0)
            if theirs is None:
                if k == 0:
                    print("PySPH not available to", args.pysph_python,
                          "(pip install pysph): no comparison")
                    return
                print(f"PySPH failed in pair {k + 1}; the ratios are of the pairs before it")
                ours_runs.pop()
                break
            theirs_runs.append(theirs)
            print(f"PySPH poiseuille example: {theirs['n_fluid']} fluid particles, "
                  f"{theirs['steps']} steps, {theirs['process_s']:.2f} s for the whole process "
                  f"({theirs['cpu_s']:.2f} s CPU); L2 at steady state "
                  f"{100 * theirs['l2_final']:.3f} % of v0", flush=True)
    for key, what in (("process_s", "wall"), ("cpu_s", "CPU")):
        print(f"time to solution, PySPH / pysph_lite ({what}): "
              + _ratios([r[key] for r in theirs_runs], [r[key] for r in ours_runs]))


if __name__ == "__main__":
    main()
