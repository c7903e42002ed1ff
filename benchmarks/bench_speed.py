"""Speed and memory of the channel presets in 2-D and 3-D: ms per step, particle-steps per second.

For each preset and level (the paper's 41 x 21 channel doubled at fixed h/Δ
in 2-D; 41 x 8 x 8 and finer in 3-D), prints ms per step, fluid
particle-steps per second and peak memory per particle. Every configuration
runs in a fresh process, one thread; memory is the growth of the peak
resident set over the process's state after import and compilation, divided
by the number of particles (fluid and virtual). The time per step is the best
batch of ten steps (CPU time of the process, which a busy machine disturbs
less than wall time). Timings on a shared machine are noisy: compare rows of
one run as ratios.

    python benchmarks/bench_speed.py                           # 2-D, every preset
    python benchmarks/bench_speed.py --dim 3 --presets default --levels 0 1 2
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

LEVELS = {2: {0: (41, 21, None), 1: (82, 42, None), 2: (164, 84, None), 3: (328, 168, None),
              5: (1312, 672, None)},
          3: {0: (41, 8, 8), 1: (41, 16, 16), 2: (62, 24, 24), 3: (82, 32, 32),
              4: (82, 40, 40)}}


def rss_bytes() -> int:
    """Peak resident set size of this process so far, bytes (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def worker(preset: str, dim: int, level: int, seconds: float) -> dict:
    """Measure one configuration (runs inside the child process)."""
    from pysph_lite.cases.poiseuille import PoiseuilleCase

    warm = PoiseuilleCase(preset=preset, ny=12, nx=11, nz=None if dim == 2 else 11, dim=dim)
    sim = warm.build()  # compiles (or loads) the loops on a tiny case first
    for _ in range(3):
        sim.step(1e-5)
    del sim
    base = rss_bytes()
    ny, nx, nz = LEVELS[dim][level]
    sim = PoiseuilleCase(preset=preset, ny=ny, nx=nx, nz=nz, dim=dim).build()
    dt = sim.stability_limits()["dt"]
    t0 = time.process_time()
    sim.step(dt)  # first evaluation: neighbour list, wall fits
    first = time.process_time() - t0
    steps = max(3, int(seconds / max(first, 1e-4)))
    best = float("inf")
    done = 0
    while done < steps:
        batch = min(10, steps - done)
        t0 = time.process_time()
        for _ in range(batch):
            sim.step(dt)
        best = min(best, (time.process_time() - t0) / batch)
        done += batch
    n_fluid = sim.particles.n_fluid
    return {"preset": preset, "dim": dim, "backend": sim.backend_in_use, "n_fluid": n_fluid,
            "n_total": sim.particles.n, "steps": done, "ms_per_step": 1e3 * best,
            "pps": n_fluid / best, "bytes_per_particle": (rss_bytes() - base) / sim.particles.n}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--presets", nargs="+", default=["seed", "morris", "default"])
    parser.add_argument("--dim", type=int, choices=(2, 3), default=2)
    parser.add_argument("--levels", nargs="+", type=int, default=None)
    parser.add_argument("--seconds", type=float, default=1.5,
                        help="approximate stepping time per configuration")
    parser.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        preset, dim, level = args.worker
        print(json.dumps(worker(preset, int(dim), int(level), args.seconds)))
        return
    levels = args.levels if args.levels is not None else sorted(LEVELS[args.dim])
    print(f"{'preset':<18}{'dim':>4}{'fluid':>10}{'ms/step':>11}{'particle-steps/s':>18}"
          f"{'bytes/particle':>16}", flush=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    for preset in args.presets:
        for level in levels:
            out = subprocess.run(
                [sys.executable, __file__, "--seconds", str(args.seconds), "--worker", preset,
                 str(args.dim), str(level)], capture_output=True, text=True, env=env,
                check=False)
            if out.returncode != 0:
                print(f"{preset:<18} level {level}: failed\n{out.stderr[-2000:]}", flush=True)
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{r['preset']:<18}{r['dim']:>4}{r['n_fluid']:>10}{r['ms_per_step']:>11.3f}"
                  f"{r['pps']:>18.3e}{r['bytes_per_particle']:>16.0f}", flush=True)


if __name__ == "__main__":
    main()
