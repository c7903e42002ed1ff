"""One thread or two on the fast path, on a quiet machine and with the other core busy.

Each measurement runs in a fresh process (NUMBA_NUM_THREADS set) and
reports the mean time per step; "busy" means another process spins on a
core for the whole measurement, as on a shared machine. Prints ms per
step and the ratio two threads / one thread:
a ratio above 1 means the second thread made the run slower.

    python benchmarks/bench_threads.py [--levels 2 3] [--preset seed]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SPIN = "import time\nt = time.time()\nwhile time.time() - t < 600:\n    pass\n"


def measure(preset: str, threads: int, level: int, seconds: float) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads), OMP_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, str(HERE / "bench_fast.py"), "--seconds", str(seconds), "--worker",
         preset, "numba", str(threads), str(level)],
        capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default="seed")
    parser.add_argument("--levels", nargs="+", type=int, default=[2, 3])
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    print(f"{'load':<7}{'fluid':>8}{'1 thread ms':>13}{'2 threads ms':>14}{'ratio':>8}", flush=True)
    for busy in (False, True):
        spinner = subprocess.Popen([sys.executable, "-c", SPIN]) if busy else None
        try:
            for level in args.levels:
                one = measure(args.preset, 1, level, args.seconds)
                two = measure(args.preset, 2, level, args.seconds)
                t1, t2 = one["mean_ms_per_step"], two["mean_ms_per_step"]
                print(f"{'busy' if busy else 'quiet':<7}{one['n_fluid']:>8}"
                      f"{t1:>13.2f}{t2:>14.2f}{t2 / t1:>8.2f}", flush=True)
        finally:
            if spinner is not None:
                spinner.kill()
                spinner.wait()


if __name__ == "__main__":
    main()
