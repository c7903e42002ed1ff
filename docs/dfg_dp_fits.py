"""Δp of a DFG 2D-1 run read with fits of other orders and radii (docs/open_boundaries.md).

    python docs/dfg_dp_fits.py RUN N

RUN is a run of ``pysph-lite run dfg --benchmark 2D-1 --set n=N`` with npz
snapshots holding ``p`` (``--snapshot-times ... --fields v,p,rho``). For
each fit (order 1 or 2; radius 1, 1.5, 2 or 3 kernel supports) prints the
mean over the snapshots after t = 0 of p(front) - p(back) and its deviation from the
benchmark's 0.11752 Pa.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from pysph_lite import registry
from pysph_lite.cases.dfg import BACK, CENTRE, FRONT
from pysph_lite.sampling import fit_at

REFERENCE = 0.11752  # Pa, Schäfer & Turek (1996), 2D-1


def main() -> int:
    run, n = Path(sys.argv[1]), int(sys.argv[2])
    index = json.loads((run / "snapshots" / "index.json").read_text())
    sim = registry.get("cases", "dfg")(benchmark="2D-1", n=n).build()
    points = np.array([FRONT, BACK], dtype=float)
    found: dict[tuple[int, float], list[float]] = {}
    used = 0
    for entry in index["snapshots"]:
        name = next(f for f in entry["files"] if f.endswith(".npz"))
        with np.load(run / name) as data:
            if float(data["t"]) == 0.0:
                continue  # the fluid at rest, which every run also writes
            x, p, fluid = data["x"], data["p"], data["fluid"]
        used += 1
        near = np.flatnonzero(fluid & (np.linalg.norm(x - np.asarray(CENTRE), axis=1) < 0.5))
        for order in (1, 2):
            for supports in (1.0, 1.5, 2.0, 3.0):
                fit = fit_at(points, x[near], p[near], kernel=sim.kernel, h=sim.h,
                             radius=supports * sim.kernel.radius(sim.h), order=order)
                found.setdefault((order, supports), []).append(
                    float(fit.value[0, 0] - fit.value[1, 0]))
    print(f"{used} snapshots of {run} (t > 0)")
    for (order, supports), values in found.items():
        mean = float(np.mean(values))
        print(f"order {order}, {supports:g} supports: Δp {mean:.4f} Pa "
              f"({100 * (mean / REFERENCE - 1):+.1f} %), spread {np.std(values):.4f} Pa")
    return 0


if __name__ == "__main__":
    sys.exit(main())
