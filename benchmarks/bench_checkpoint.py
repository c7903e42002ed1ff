"""Cost of checkpoints and snapshots next to the cost of a step (Poiseuille, default preset).

For 861, 3 444 and 13 776 fluid particles: ms per step, and for one
checkpoint, one .npz snapshot and one .vtu snapshot the time to write it
(to a temporary name, synced, renamed) and its size. The last column is the
checkpoint overhead when writing one every 500 steps.

    python benchmarks/bench_checkpoint.py [--steps 20] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pysph_lite.cases.poiseuille import PoiseuilleCase
from pysph_lite.checkpoint import Checkpointer
from pysph_lite.io import SnapshotWriter

SIZES = ((41, 21), (82, 42), (164, 84))


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def measure(ny: int, nx: int, steps: int, repeat: int, folder: Path) -> dict[str, float]:
    sim = PoiseuilleCase(ny=ny, nx=nx).build()
    dt = sim.stability_limits()["dt"]
    for _ in range(5):
        sim.step(dt)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(dt)
    step = (time.perf_counter() - t0) / steps
    ck = Checkpointer(folder / "checkpoint.npz", every_steps=1)
    npz = SnapshotWriter(folder, formats=("npz",), fields=("v", "rho", "p"), subdir="npz")
    vtu = SnapshotWriter(folder, formats=("vtk",), fields=("v", "rho", "p"), subdir="vtu")

    def snap(writer: SnapshotWriter) -> None:
        writer.entries.clear()
        writer.write(sim)

    out = {
        "n": sim.particles.n_fluid, "step_ms": 1e3 * step,
        "ckpt_ms": 1e3 * best(lambda: ck.save(sim), repeat),
        "npz_ms": 1e3 * best(lambda: snap(npz), repeat),
        "vtu_ms": 1e3 * best(lambda: snap(vtu), repeat),
    }
    out["ckpt_mb"] = (folder / "checkpoint.npz").stat().st_size / 1e6
    out["npz_kb"] = next((folder / "npz").glob("*.npz")).stat().st_size / 1e3
    out["vtu_kb"] = next((folder / "vtu").glob("*.vtu")).stat().st_size / 1e3
    out["overhead_500"] = out["ckpt_ms"] / (500 * out["step_ms"])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print("| fluid particles | ms/step | checkpoint ms | checkpoint MB | .npz ms | .npz kB "
          "| .vtu ms | .vtu kB | overhead, every 500 steps |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for ny, nx in SIZES:
        with tempfile.TemporaryDirectory() as tmp:
            r = measure(ny, nx, args.steps, args.repeat, Path(tmp))
        print(f"| {r['n']:,} | {r['step_ms']:.1f} | {r['ckpt_ms']:.1f} | {r['ckpt_mb']:.2f} "
              f"| {r['npz_ms']:.1f} | {r['npz_kb']:.0f} | {r['vtu_ms']:.1f} | {r['vtu_kb']:.0f} "
              f"| {100 * r['overhead_500']:.2f} % |".replace(",", " "))


if __name__ == "__main__":
    main()
