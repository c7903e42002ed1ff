"""Figures of the DFG section of docs/open_boundaries.md, from the directories of two or more
runs of ``pysph-lite run dfg --benchmark 2D-1`` (coarse first), the finest one with a snapshot
at its end time (``--snapshot-times T --fields v,p,rho --formats npz``):

    python docs/generate_dfg.py RUN_COARSE RUN_FINE     # writes docs/img/dfg-*.png
    python docs/generate_dfg.py --name dfg-eulerian RUN_COARSE RUN_FINE

``dfg-forces.png``: c_D(t) and c_L(t) of the runs, from the momentum balance around the
cylinder and from the surface traction, with the benchmark's bounds; ``dfg-velocity.png``:
the speed around the cylinder at the finest run's end, with the recirculation's end marked.
It prints the table of the section (the summaries' means over the averaging window).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pysph_lite.cases.dfg import CENTRE, DIAMETER, DFGCylinderCase, _read_forces, reference

IMG = Path(__file__).parent / "img"


def _case(run: Path) -> DFGCylinderCase:
    s = json.loads((run / "summary.json").read_text())
    return DFGCylinderCase(benchmark=s["benchmark"], n=int(s["resolution"]),
                           preset=s.get("preset", "default"))


def _running_mean(t: np.ndarray, f: np.ndarray, width: float) -> np.ndarray:
    """Mean of ``f`` over the last ``width`` seconds before each sample."""
    c = np.concatenate([[0.0], np.cumsum(f)])
    k = np.searchsorted(t, t - width, side="right")
    idx = np.arange(t.size) + 1
    return (c[idx] - c[k]) / (idx - k)


def forces_figure(runs: list[Path], path: Path) -> None:
    fig = Figure(figsize=(9.0, 3.4), dpi=80)
    a1, a2 = fig.subplots(1, 2)
    for k, run in enumerate(runs):
        case = _case(run)
        rows = _read_forces(run / "forces.csv")
        bal = case.series([], rows, body="cylinder_balance")
        sur = case.series([], rows, body="cylinder")
        a1.plot(bal["t"], bal["cd"], "-", color=f"C{k}", lw=0.7,
                label=f"D/Δ = {case.n}, momentum balance")
        a1.plot(sur["t"], _running_mean(sur["t"], sur["cd"], 0.25), ":", color=f"C{k}",
                lw=1.0, label=f"D/Δ = {case.n}, surface traction (0.25 s mean)")
        a2.plot(bal["t"], _running_mean(bal["t"], bal["cl"], 0.5), "-", color=f"C{k}", lw=0.9,
                label=f"D/Δ = {case.n}, momentum balance")
        a2.plot(sur["t"], _running_mean(sur["t"], sur["cl"], 0.5), ":", color=f"C{k}", lw=1.0,
                label=f"D/Δ = {case.n}, surface traction")
    ref = reference()["2D-1"]
    for ax, q, name, lim in ((a1, "cd", "$c_D$", (0, 16)),
                             (a2, "cl", "$c_L$, 0.5 s running mean", (-0.3, 0.3))):
        for key in ("lower", "upper"):
            ax.axhline(float(ref[q][key]), color="k", lw=0.6, ls="--")
        ax.set_ylim(*lim)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    a1.legend(fontsize=7, loc="upper right")
    a2.legend(fontsize=7, loc="lower right")
    fig.suptitle("DFG 2D-1 (Re = 20): benchmark bounds dashed", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)


def velocity_figure(run: Path, path: Path) -> None:
    index = json.loads((run / "snapshots" / "index.json").read_text())
    last = index["snapshots"][-1]
    snap = np.load(run / last["files"][0])
    x, v, fluid = snap["x"], snap["v"], snap["fluid"].astype(bool)
    keep = fluid & (x[:, 0] < 0.95)
    from scipy.interpolate import griddata

    # the particles' speed on a grid of Δ/2 (linear interpolation; blank inside the cylinder)
    gx, gy = np.meshgrid(np.linspace(0.0, 0.9, 361), np.linspace(0.0, 0.41, 165))
    speed = griddata(x[keep], np.linalg.norm(v[keep], axis=1), (gx, gy), method="linear")
    speed[np.hypot(gx - CENTRE[0], gy - CENTRE[1]) < 0.5 * DIAMETER] = np.nan
    fig = Figure(figsize=(9.0, 3.3), dpi=80)
    ax = fig.subplots()
    sc = ax.imshow(speed, origin="lower", extent=(0.0, 0.9, 0.0, 0.41), cmap="viridis",
                   vmin=0.0, vmax=float(np.nanpercentile(speed, 99.5)))
    th = np.linspace(0.0, 2 * np.pi, 200)
    ax.plot(CENTRE[0] + 0.5 * DIAMETER * np.cos(th), CENTRE[1] + 0.5 * DIAMETER * np.sin(th),
            "w-", lw=0.8)
    s = json.loads((run / "summary.json").read_text())
    if s.get("la") is not None and np.isfinite(s["la"]):
        ax.plot([0.25 + s["la"]], [CENTRE[1]], "r+", ms=8,
                label=f"end of the recirculation, L_a = {s['la']:.4f} m")
        ax.legend(fontsize=8, loc="upper right")
    ax.set_aspect("equal")
    ax.set_xlim(0.0, 0.9)
    ax.set_ylim(0.0, 0.41)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"|u| (m/s) at t = {float(snap['t']):g} s, D/Δ = {s['resolution']}",
                 fontsize=10)
    fig.colorbar(sc, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(path)


def _records(run: Path) -> list[dict]:
    """The report times' profiles of a run, from its profiles.csv."""
    import csv

    by_t: dict[float, dict[str, list[float]]] = {}
    with (run / "profiles.csv").open() as fh:
        for row in csv.DictReader(fh):
            prof = by_t.setdefault(float(row.pop("t")), {})
            for key, val in row.items():
                prof.setdefault(key, []).append(float(val))
    return [{"t": t, "profile": {k: np.array(v) for k, v in prof.items()}}
            for t, prof in sorted(by_t.items())]


def table(runs: list[Path]) -> None:
    """The benchmark's quantities of each run, computed again by the case from the run's
    files (so with this version's averaging window)."""
    print("| D/Δ | particles | steps | wall time (s) | c_D | err | c_D surface | c_L | err "
          "| Δp | err | L_a | err |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for run in runs:
        summary = json.loads((run / "summary.json").read_text())
        case = _case(run)
        s = case.results(_records(run), _read_forces(run / "forces.csv"))
        s.update({k: summary[k] for k in ("n_fluid", "n_wall", "wall_time_s", "steps")})
        e = s["run_errors"]
        n = s["n_fluid"] + s["n_wall"]
        print(f"| {s['resolution']} | {n} | {s['steps']} | {s['wall_time_s']:.0f} | "
              f"{s['cd']:.3f} | "
              f"{100 * e['cd']:.1f} % | {s.get('cd_surface', float('nan')):.2f} | "
              f"{s['cl']:.4f} | {100 * e['cl']:.0f} % | {s['dp']:.4f} | {100 * e['dp']:.0f} % "
              f"| {s['la']:.4f} | {100 * e.get('la', float('nan')):.1f} % |")


def main(argv: list[str]) -> None:
    name = "dfg"
    if argv[:1] == ["--name"] and len(argv) > 1:
        name, argv = argv[1], argv[2:]
    if len(argv) < 2:
        raise SystemExit("usage: python docs/generate_dfg.py [--name NAME] RUN_COARSE ... RUN_FINE")
    runs = [Path(a) for a in argv]
    IMG.mkdir(exist_ok=True)
    forces_figure(runs, IMG / f"{name}-forces.png")
    velocity_figure(runs[-1], IMG / f"{name}-velocity.png")
    table(runs)


if __name__ == "__main__":
    main(sys.argv[1:])
