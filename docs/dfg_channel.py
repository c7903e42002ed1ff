"""The DFG channel without its cylinder: does it pass the inflow's volume flux?

    python docs/dfg_channel.py [--n 10] [--t-end 4] [--set KEY=VALUE ...]

builds the benchmark's channel, inflow and outflow (2D-2 unless ``--set benchmark=2D-1``)
with :meth:`~pysph_lite.cases.dfg.DFGCylinderCase.setup` ``(cylinder=False)`` and
prints, every 0.5 s, the fluid's particle count against the start, the volume its
particles stand for (``Σ m/ρ``) over the channel's area, the volume flux
``∫u dy`` over the inflow's ``U H`` at six sections, and the mean wall-normal velocity
of the fluid's first three rows next to the plates (x > 0.6 m; positive away from the
plate); at the end, row by row next to the plates (0.4 < x < 2 m), the fluid's
velocity away from the plate, the shift velocity of its particles, and the velocity of
the wall's virtual layers. The exact solution fills the channel, passes ``U H`` through
every section at every time and moves no fluid towards or away from a plate on average
(docs/open_boundaries.md, 2D-2).
"""

from __future__ import annotations

import argparse
import ast

import numpy as np

from pysph_lite.cases.dfg import HEIGHT, DFGCylinderCase
from pysph_lite.config import RunConfig
from pysph_lite.errors import ConfigurationError
from pysph_lite.simulation import Simulation

SECTIONS = np.array([0.1, 0.3, 0.6, 1.2, 1.8, 2.1])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10, help="D/Δ")
    parser.add_argument("--t-end", type=float, default=4.0, help="end time, s")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a field of DFGCylinderCase (as in pysph-lite run dfg --set)")
    args = parser.parse_args(argv)
    params: dict[str, object] = {"benchmark": "2D-2", "n": args.n}
    for item in args.set:
        key, _, text = item.partition("=")
        try:
            params[key.strip()] = ast.literal_eval(text.strip())
        except (ValueError, SyntaxError):
            params[key.strip()] = text.strip()
    try:
        case = RunConfig(case="dfg", parameters=params).make_case()
    except ConfigurationError as exc:
        parser.error(str(exc))
    sim = Simulation(**case.setup(cylinder=False))
    n0 = int(sim.particles.fluid.sum())
    print(f"| t (s) | fluid particles | Σ m/ρ over the area | "
          f"{' | '.join(f'x = {s:g} m' for s in SECTIONS)} | v_n, rows 1-3 (mm/s) |")
    print("|---:|---:|---:|" + "---:|" * len(SECTIONS) + "---:|")
    for t in np.arange(0.5, args.t_end + 1e-9, 0.5):
        sim.run(float(t))
        p = sim.particles
        q = case.section_flux(p.x, p.v[:, 0], p.fluid, sections=SECTIONS)
        q /= case.inflow_flux(sim.t)
        vn = case.plate_velocity(p.x, p.v, p.fluid)
        nf = int(p.fluid.sum())
        volume = case.volume_ratio(p.m, p.rho, p.fluid, cylinder=False)
        print(f"| {sim.t:g} | {nf} ({nf / n0 - 1:+.1%}) | {volume:.4f} | "
              + " | ".join(f"{v:.3f}" for v in q) + f" | {vn * 1e3:+.1f} |",
              flush=True)

    rows(sim, case)


def rows(sim: Simulation, case: DFGCylinderCase, count: int = 5) -> None:
    """Print, for the first ``count`` fluid rows and the first two virtual layers next to
    the plates (0.4 < x < 2 m, both plates), the mean velocity away from the plate and,
    for the fluid, the shift velocity (mm/s). It evaluates the forces once more at the
    state (which the open boundaries take as their latest), so it ends a run."""
    sim.accelerations()
    p = sim.last_evaluation.particles
    shift = sim.drift_velocity() - p.v
    x, dy = p.x, case.spacing
    along = (x[:, 0] > 0.4) & (x[:, 0] < 2.0)
    print("| row | fluid v_n (mm/s) | shift (mm/s) | particles |")
    print("|---:|---:|---:|---:|")
    for k in range(-2, count):
        lower = along & (x[:, 1] >= k * dy) & (x[:, 1] < (k + 1) * dy)
        upper = along & (x[:, 1] < HEIGHT - k * dy) & (x[:, 1] >= HEIGHT - (k + 1) * dy)
        vn = np.concatenate([p.v[lower, 1], -p.v[upper, 1]])
        sn = np.concatenate([shift[lower, 1], -shift[upper, 1]])
        kind = "virtual" if k < 0 else "fluid"
        label = f"{kind} layer {-k}" if k < 0 else f"{k + 1}"
        print(f"| {label} | {1e3 * vn.mean():+.1f} | "
              + (f"{1e3 * sn.mean():+.1f}" if k >= 0 else "") + f" | {vn.size} |")


if __name__ == "__main__":
    main()
