"""Δp of a DFG run read with fits of other orders and radii (docs/open_boundaries.md).

    python docs/dfg_dp_fits.py RUN N [--benchmark 2D-1|2D-2] [--after T]

RUN is a run of ``pysph-lite run dfg --benchmark B --set n=N`` with npz
snapshots holding ``p`` (``--snapshot-times ... --fields v,p,rho``). For
each fit (order 1 or 2; radius 1, 1.5, 2 or 3 kernel supports) prints the
mean over the snapshots after t = T (default 0) of p(front) - p(back) and its
deviation from the benchmark's Δp (2D-1: 0.11752 Pa; 2D-2: its value half a
period after a lift maximum, 2.46-2.50 Pa, which its Δp oscillates about by
about 2 %, so a mean over whole periods compares with it too). Last, the
same difference of the mean pressure of the fluid particles within one
spacing of the surface, within 15° and 25° of the front and back points:
what the first row carries, without a fit (the wider arc lower, as the
pressure falls along the surface away from the stagnation point).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pysph_lite import registry
from pysph_lite.cases.dfg import BACK, CENTRE, DIAMETER, FRONT, target
from pysph_lite.sampling import fit_at

ROW_ARCS = (15.0, 25.0)  # degrees either side of the front and back points


def first_row(x: np.ndarray, p: np.ndarray, spacing: float, arc: float) -> float:
    """Mean p of the particles within one spacing of the surface and ``arc`` degrees of
    the front point, less that of those about the back point, Pa."""
    d = x - np.asarray(CENTRE)
    gap = np.linalg.norm(d, axis=1) - 0.5 * DIAMETER
    angle = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    row = gap < spacing
    front = row & (np.abs(angle) > 180.0 - arc)
    back = row & (np.abs(angle) < arc)
    return float(p[front].mean() - p[back].mean())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("n", type=int, help="the run's D/Δ")
    ap.add_argument("--benchmark", choices=("2D-1", "2D-2"), default="2D-1")
    ap.add_argument("--after", type=float, default=0.0, help="use snapshots after t = T s")
    args = ap.parse_args()
    run = args.run
    reference = target(args.benchmark, "dp")
    index = json.loads((run / "snapshots" / "index.json").read_text())
    case = registry.get("cases", "dfg")(benchmark=args.benchmark, n=args.n)
    sim = case.build()
    points = np.array([FRONT, BACK], dtype=float)
    found: dict[tuple[int, float], list[float]] = {}
    rows: dict[float, list[float]] = {arc: [] for arc in ROW_ARCS}
    used = 0
    for entry in index["snapshots"]:
        name = next(f for f in entry["files"] if f.endswith(".npz"))
        with np.load(run / name) as data:
            if float(data["t"]) <= args.after:
                continue  # the fluid at rest, which every run also writes, or the start-up
            x, p, fluid = data["x"], data["p"], data["fluid"]
        used += 1
        for arc, values in rows.items():
            values.append(first_row(x[fluid], p[fluid], case.spacing, arc))
        near = np.flatnonzero(fluid & (np.linalg.norm(x - np.asarray(CENTRE), axis=1) < 0.5))
        for order in (1, 2):
            for supports in (1.0, 1.5, 2.0, 3.0):
                fit = fit_at(points, x[near], p[near], kernel=sim.kernel, h=sim.h,
                             radius=supports * sim.kernel.radius(sim.h), order=order)
                found.setdefault((order, supports), []).append(
                    float(fit.value[0, 0] - fit.value[1, 0]))
    print(f"{used} snapshots of {run} (t > {args.after:g} s), {args.benchmark}")
    found_rows = {**{f"order {o}, {k:g} supports": v for (o, k), v in found.items()},
                  **{f"first row, ±{arc:g}°, no fit": v for arc, v in rows.items()}}
    for label, values in found_rows.items():
        mean = float(np.mean(values))
        print(f"{label}: Δp {mean:.4f} Pa ({100 * (mean / reference - 1):+.1f} %), "
              f"spread {np.std(values):.4f} Pa")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
