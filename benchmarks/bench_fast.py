"""Speed and memory of the Poiseuille case on the numpy and compiled (numba) paths.

For each preset, backend and thread count, at 861, 3 444, 13 776, 55 104 and
881 664 fluid particles (41 x 21 doubled at fixed h/Δ), prints ms per step,
fluid particle-steps per second and peak memory per particle. Every
configuration runs in a fresh process; memory is the peak resident set
growth over the process's state after import and compilation, divided by
the number of particles (fluid and virtual). The time per step is the best
batch of ten steps. Timings on a shared machine are noisy: compare rows of
one run as ratios.

    python benchmarks/bench_fast.py                       # everything (about 10 minutes)
    python benchmarks/bench_fast.py --levels 0 1 2 --backends numba --threads 1
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

LEVELS = {0: (41, 21), 1: (82, 42), 2: (164, 84), 3: (328, 168), 5: (1312, 672)}


def rss_bytes() -> int:
    """Peak resident set size of this process so far, bytes (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def worker(preset: str, backend: str, threads: int, level: int, seconds: float) -> dict:
    """Measure one configuration (runs inside the child process)."""
    from pysph_lite import fast
    from pysph_lite.cases.poiseuille import PoiseuilleCase

    if backend == "numba":
        reason = fast.unsupported(PoiseuilleCase(preset=preset, ny=21, nx=11,
                                                 backend="numpy").build())
        if reason is not None:
            return {"skipped": reason}
        # compile everything on a tiny case first
        warm = PoiseuilleCase(preset=preset, ny=21, nx=11, backend="numba").build()
        for _ in range(3):
            warm.step(1e-5)
        del warm
    base = rss_bytes()
    ny, nx = LEVELS[level]
    case = PoiseuilleCase(preset=preset, ny=ny, nx=nx, backend=backend)
    sim = case.build()
    if threads > 1:
        import attrs

        from pysph_lite.simulation import Simulation

        kw = {f.name: getattr(sim, f.name) for f in attrs.fields(Simulation) if f.init}
        kw["threads"] = threads
        sim = Simulation(**kw)
    dt = sim.stability_limits()["dt"]
    t0 = time.perf_counter()
    sim.step(dt)  # first evaluation: neighbour list, wall fits
    first = time.perf_counter() - t0
    n_fluid = sim.particles.n_fluid
    steps = max(3, int(seconds / max(first, 1e-4)))
    best = float("inf")
    done = 0
    total = 0.0
    while done < steps:
        batch = min(10, steps - done)
        t0 = time.perf_counter()
        for _ in range(batch):
            sim.step(dt)
        el = time.perf_counter() - t0
        total += el
        best = min(best, el / batch)
        done += batch
    return {
        "preset": preset, "backend": sim.backend_in_use, "threads": threads,
        "n_fluid": n_fluid, "n_total": sim.particles.n, "steps": done,
        "ms_per_step": 1e3 * best, "pps": n_fluid / best, "mean_ms_per_step": 1e3 * total / done,
        "bytes_per_particle": (rss_bytes() - base) / sim.particles.n,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--presets", nargs="+", default=["seed", "morris", "default"])
    parser.add_argument("--backends", nargs="+", default=["numpy", "numba"])
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--levels", nargs="+", type=int, default=sorted(LEVELS))
    parser.add_argument("--seconds", type=float, default=1.5,
                        help="approximate stepping time per configuration")
    parser.add_argument("--worker", nargs=4, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        preset, backend, threads, level = args.worker
        print(json.dumps(worker(preset, backend, int(threads), int(level), args.seconds)))
        return
    print(f"{'preset':<8}{'backend':<8}{'thr':>4}{'fluid':>9}{'ms/step':>11}"
          f"{'particle-steps/s':>18}{'bytes/particle':>16}", flush=True)
    for preset in args.presets:
        for backend in args.backends:
            for threads in args.threads:
                if backend == "numpy" and threads > 1:
                    continue  # the numpy path is single-threaded
                for level in args.levels:
                    # numpy at 10⁶ particles: a few steps only (about 10 s each)
                    seconds = 0.0 if backend == "numpy" and level >= 5 else args.seconds
                    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
                               NUMBA_NUM_THREADS=str(max(threads, 1)))
                    out = subprocess.run(
                        [sys.executable, __file__, "--seconds", str(seconds), "--worker", preset,
                         backend, str(threads), str(level)],
                        capture_output=True, text=True, env=env, check=False)
                    if out.returncode != 0:
                        print(f"{preset:<8}{backend:<8}{threads:>4} level {level}: failed\n"
                              f"{out.stderr[-2000:]}", flush=True)
                        continue
                    r = json.loads(out.stdout.strip().splitlines()[-1])
                    if "skipped" in r:
                        print(f"{preset:<8}{backend:<8}{threads:>4}  no fast path: {r['skipped']}",
                              flush=True)
                        break
                    print(f"{r['preset']:<8}{r['backend']:<8}{r['threads']:>4}{r['n_fluid']:>9}"
                          f"{r['ms_per_step']:>11.3f}{r['pps']:>18.3e}"
                          f"{r['bytes_per_particle']:>16.0f}", flush=True)


if __name__ == "__main__":
    main()
