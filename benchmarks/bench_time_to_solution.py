"""Time to solution: the paper's channel at 41 rows across, run to steady state (t = 1 s).

Runs Poiseuille presets (``morris`` and ``default`` unless told otherwise;
the fast path where numba is installed and the preset supports it) and
reports wall time, steps and the largest L2 / L∞ error at the report times.
If PySPH is importable by ``--pysph-python`` (default: this interpreter),
it also runs PySPH's own Poiseuille example
(``pysph.examples.poiseuille``: transport-velocity formulation, quintic
kernel, h = Δx) at the same resolution, one thread, in the same session.
That example is this channel in scaled units (width 1, ν = 0.01,
Re = 0.0125 on the half width, steady at t = 100); only its spacing is set
to 1/41. Its L2 error is measured against the same exact solution, relative
to its peak velocity, and the ratio of wall times is printed.

    python benchmarks/bench_time_to_solution.py [--pysph-python /path/to/python]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

PYSPH_DRIVER = textwrap.dedent("""
    import glob, json, sys, time
    import numpy as np
    import pysph.examples.poiseuille as ex

    rows, out, tf = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    ex.dx = 1.0 / rows
    ex.ghost_extent = 5 * ex.dx
    ex.h0 = ex.hdx * ex.dx
    app = ex.PoiseuilleFlow(fname="poiseuille")
    t0 = time.perf_counter()
    app.run(["-d", out, "--tf", tf, "--pfreq", "1000000000", "--disable-output"])
    wall = time.perf_counter() - t0
    fluid = app.particles[0]
    steps = app.solver.count
    y, u = fluid.y.copy(), fluid.u.copy()
    print(json.dumps({"wall_time_s": wall, "steps": int(steps), "n_fluid": int(y.size),
                      "t": float(app.solver.t), "y": y.tolist(), "u": u.tolist(),
                      "fx": app.fx, "nu": app.nu, "vmax": app.Vmax}))
""")


def run_pysph_lite(preset: str) -> dict:
    from pysph_lite.cases.poiseuille import PoiseuilleCase
    from pysph_lite.runner import run_case

    case = PoiseuilleCase(preset=preset)
    sim_backend = case.build().backend_in_use
    t0 = time.perf_counter()
    summary = run_case(case, t_end=1.0)
    wall = time.perf_counter() - t0
    return {"wall_time_s": wall, "steps": summary["steps"], "n_fluid": summary["n_fluid"],
            "backend": sim_backend,
            "l2": max(e["l2"] for e in summary["errors"]),
            "linf": max(e["linf"] for e in summary["errors"]),
            "l2_final": summary["errors"][-1]["l2"]}


def run_pysph(python: str, rows: int) -> dict | None:
    probe = subprocess.run([python, "-c", "import pysph"], capture_output=True, check=False)
    if probe.returncode != 0:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        driver = Path(tmp) / "drive_pysph.py"
        driver.write_text(PYSPH_DRIVER)
        env = dict(os.environ, OMP_NUM_THREADS="1")
        # A short run first, so that PySPH's one-off compilation of the equations
        # is not counted; then the run to steady state.
        for tf in ("0.1", "100"):
            proc = subprocess.run([python, str(driver), str(rows), str(Path(tmp) / "out"), tf],
                                  capture_output=True, text=True, check=False, env=env)
            if proc.returncode != 0:
                break
    if proc.returncode != 0:
        print(proc.stderr[-3000:], file=sys.stderr)
        return None
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    import numpy as np

    from pysph_lite.cases.poiseuille import poiseuille_velocity

    y, u = np.array(data["y"]), np.array(data["u"])
    exact = poiseuille_velocity(y, data["t"], l=1.0, nu=data["nu"], F=data["fx"])
    err = (u - exact) / data["vmax"]
    data["l2_final"] = float(np.sqrt(np.mean(err * err)))
    data["linf_final"] = float(np.max(np.abs(err)))
    return data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pysph-python", default=sys.executable)
    parser.add_argument("--rows", type=int, default=41)
    parser.add_argument("--presets", nargs="+", default=["morris", "default"])
    args = parser.parse_args()
    ours = {}
    for preset in args.presets:
        r = ours[preset] = run_pysph_lite(preset)
        print(f"pysph_lite preset {preset} ({r['backend']}): {r['n_fluid']} fluid particles, "
              f"{r['steps']} steps, {r['wall_time_s']:.2f} s; L2 max over report times "
              f"{100 * r['l2']:.4f} %, at t = 1 s {100 * r['l2_final']:.4f} % of v0", flush=True)
    theirs = run_pysph(args.pysph_python, args.rows)
    if theirs is None:
        print("PySPH not available to", args.pysph_python, "(pip install pysph): no comparison")
        return
    print(f"PySPH poiseuille example: {theirs['n_fluid']} fluid particles, {theirs['steps']} "
          f"steps, {theirs['wall_time_s']:.2f} s; L2 at steady state "
          f"{100 * theirs['l2_final']:.3f} % of v0")
    for preset, r in ours.items():
        print(f"time-to-solution ratio PySPH / pysph_lite {preset}: "
              f"{theirs['wall_time_s'] / r['wall_time_s']:.1f}")


if __name__ == "__main__":
    main()
