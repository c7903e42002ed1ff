"""Speed of the Poiseuille case: fluid particle-steps per second.

Runs each preset at 861, 3 444 and 13 776 fluid particles (41 × 21 rows
doubled twice at fixed h/Δ) for a fixed number of steps after a warm-up,
single-threaded, and prints ms per step and fluid particle-steps per second.
Timings on a shared machine are noisy: compare rows of one run as ratios.

    python benchmarks/bench_poiseuille.py [--presets seed morris default] [--steps 200]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pysph_lite.cases.poiseuille import PoiseuilleCase

SIZES = ((41, 21), (82, 42), (164, 84))


def measure(preset: str, ny: int, nx: int, steps: int) -> dict[str, float]:
    sim = PoiseuilleCase(preset=preset, ny=ny, nx=nx).build()
    dt = sim.stability_limits()["dt"]
    for _ in range(5):  # warm-up: first evaluation, neighbour list, caches
        sim.step(dt)
    builds = sim.neighbour_builds
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(dt)
    wall = time.perf_counter() - t0
    n = sim.particles.n_fluid
    return {"n_fluid": n, "n_total": sim.particles.n, "ms_per_step": 1e3 * wall / steps,
            "pps": n * steps / wall, "rebuilds": sim.neighbour_builds - builds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--presets", nargs="+", default=["seed", "morris", "default"])
    parser.add_argument("--steps", type=int, default=200,
                        help="steps at 861 particles (fewer at larger sizes, same work)")
    args = parser.parse_args()
    print(f"{'preset':<10}{'fluid':>8}{'total':>8}{'ms/step':>10}{'particle-steps/s':>18}"
          f"{'rebuilds':>10}")
    for preset in args.presets:
        for k, (ny, nx) in enumerate(SIZES):
            steps = max(20, args.steps // 4**k)
            r = measure(preset, ny, nx, steps)
            print(f"{preset:<10}{r['n_fluid']:>8}{r['n_total']:>8}{r['ms_per_step']:>10.3f}"
                  f"{r['pps']:>18.3e}{r['rebuilds']:>10}", flush=True)


if __name__ == "__main__":
    main()
