"""Figures of the DFG section of docs/open_boundaries.md, from the directories of one or more
runs of ``pysph-lite run dfg`` of one benchmark (coarse first), the finest one with a snapshot
at its end time (``--snapshot-times T --fields v,p,rho --formats npz``):

    python docs/generate_dfg.py RUN_COARSE RUN_FINE     # writes docs/img/dfg-*.png
    python docs/generate_dfg.py --name dfg-eulerian RUN_COARSE RUN_FINE
    python docs/generate_dfg.py --name dfg-2d2 RUN      # a 2D-2 run
    python docs/generate_dfg.py --until 8 RUN ...       # the runs' files up to t = 8 s

``NAME-forces.png``: c_D(t) and c_L(t) of the runs, from the momentum balance around the
cylinder and from the surface traction, with the benchmark's bounds (for 2D-2 through the
case's low-pass filter); ``NAME-velocity.png``: the speed around the cylinder at the finest
run's end (for 2D-1 with the recirculation's end marked); ``NAME-flux.png``: the volume flux
through sections of the channel against the inflow's, at the runs' snapshot times (also
printed, with the fluid's particle count). It prints the table of the section,
the benchmark's quantities computed again by the case from the runs' files. With
``--until T`` only the files' times up to T are used: what a run that ended at T would have
written (a longer run's first T seconds are that run, step for step).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pysph_lite.cases.dfg import (
    CENTRE,
    DIAMETER,
    FLUX_SECTIONS,
    DFGCylinderCase,
    _low_pass,
    _read_forces,
    reference,
    target,
)

IMG = Path(__file__).parent / "img"


def _forces(run: Path, until: float) -> list[tuple]:
    """The run's forces.csv rows up to ``until`` (s)."""
    return [r for r in _read_forces(run / "forces.csv") if r[0] <= until]


def _case(run: Path) -> DFGCylinderCase:
    """The run's case, with the parameters it was run with (its ``config.resolved.toml``)."""
    from pysph_lite.config import tomllib

    case = tomllib.loads((run / "config.resolved.toml").read_text())["case"]
    return DFGCylinderCase(preset=case.get("preset", "default"), **case.get("parameters", {}))


def _running_mean(t: np.ndarray, f: np.ndarray, width: float) -> np.ndarray:
    """Mean of ``f`` over the last ``width`` seconds before each sample."""
    c = np.concatenate([[0.0], np.cumsum(f)])
    k = np.searchsorted(t, t - width, side="right")
    idx = np.arange(t.size) + 1
    return (c[idx] - c[k]) / (idx - k)


def forces_figure(runs: list[Path], path: Path, until: float) -> None:
    fig = Figure(figsize=(9.0, 3.4), dpi=80)
    a1, a2 = fig.subplots(1, 2)
    benchmark = _case(runs[0]).benchmark
    for k, run in enumerate(runs):
        case = _case(run)
        rows = _forces(run, until)
        bal = case.series([], rows, body="cylinder_balance")
        sur = case.series([], rows, body="cylinder")
        if benchmark == "2D-2":  # the series the benchmark's quantities are taken from
            cut = case.low_pass_cutoff
            for s_ in (bal, sur):
                s_["cd"], s_["cl"] = (_low_pass(s_["t"], s_[q], cut) for q in ("cd", "cl"))
            curves = ((a1, "cd", bal, "-", None), (a1, "cd", sur, ":", None),
                      (a2, "cl", bal, "-", None), (a2, "cl", sur, ":", None))
        else:
            curves = ((a1, "cd", bal, "-", None), (a1, "cd", sur, ":", 0.25),
                      (a2, "cl", bal, "-", 0.5), (a2, "cl", sur, ":", 0.5))
        for ax, q, s_, ls, width in curves:
            y = s_[q] if width is None else _running_mean(s_["t"], s_[q], width)
            what = "momentum balance" if s_ is bal else "surface traction"
            if width is not None and ax is a1:
                what += f" ({width:g} s mean)"
            ax.plot(s_["t"], y, ls, color=f"C{k}", lw=0.7 if ls == "-" else 1.0,
                    label=f"D/Δ = {case.n}, {what}")
    ref = reference()[benchmark]
    if benchmark == "2D-2":
        cut = _case(runs[0]).low_pass_cutoff
        axes = ((a1, "cd", f"$c_D$, low-passed at {cut:.1f} Hz", (0, 8)),
                (a2, "cl", f"$c_L$, low-passed at {cut:.1f} Hz", (-3, 3)))
        title = "DFG 2D-2 (Re = 100): benchmark bounds of the maxima dashed"
    else:
        axes = ((a1, "cd", "$c_D$", (0, 16)), (a2, "cl", "$c_L$, 0.5 s running mean", (-0.3, 0.3)))
        title = "DFG 2D-1 (Re = 20): benchmark bounds dashed"
    for ax, q, name, lim in axes:
        for key in ("lower", "upper"):
            ax.axhline(float(ref[q][key]), color="k", lw=0.6, ls="--")
        ax.set_ylim(*lim)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    a1.legend(fontsize=7, loc="upper right")
    a2.legend(fontsize=7, loc="lower right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)


def velocity_figure(run: Path, path: Path, until: float) -> None:
    snap = _snapshots(run, until)[-1]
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


def _snapshots(run: Path, until: float) -> list[dict]:
    """The run's npz snapshots after t = 0 and up to ``until`` (s), as arrays."""
    index = json.loads((run / "snapshots" / "index.json").read_text())
    out = []
    for snap in index["snapshots"]:
        if 0.0 < snap["t"] <= until:
            name = next(f for f in snap["files"] if f.endswith(".npz"))
            with np.load(run / name) as data:
                out.append({k: data[k] for k in ("t", "x", "v", "fluid")})
    return out


def flux_figure(runs: list[Path], path: Path, until: float) -> None:
    """The volume flux through the sections against the inflow's, Q(x)/(U H), at each
    snapshot time of the runs; prints it at four sections with the fluid's particle count
    and the mean velocity away from the plates of the fluid next to them."""
    fig = Figure(figsize=(7.0, 3.6), dpi=80)
    ax = fig.subplots()
    at = (0.1, 0.3, 1.2, 2.1)
    print("| D/Δ | t (s) | fluid particles | " + " | ".join(f"x = {a} m" for a in at)
          + " | v_n, rows 1-3 (mm/s) |")
    print("|---:|---:|---:|" + "---:|" * (len(at) + 1))
    styles = ("-", "--", ":", "-.")
    for r, run in enumerate(runs):
        case = _case(run)
        for k, snap in enumerate(_snapshots(run, until)):
            q = case.section_flux(snap["x"], snap["v"][:, 0], snap["fluid"])
            q /= case.inflow_flux(float(snap["t"]))
            xs = FLUX_SECTIONS
            ax.plot(xs, q, styles[r % len(styles)], color=f"C{k}",
                    label=f"D/Δ = {case.n}, t = {float(snap['t']):g} s")
            near = [int(np.argmin(abs(xs - a))) for a in at]
            print(f"| {case.n} | {float(snap['t']):g} | {int(snap['fluid'].sum())} | "
                  + " | ".join(f"{q[j]:.3f}" for j in near)
                  + f" | {1e3 * case.plate_velocity(snap['x'], snap['v'], snap['fluid']):+.1f} |")
    ax.axvspan(CENTRE[0] - 0.5 * DIAMETER, CENTRE[0] + 0.5 * DIAMETER, color="0.85")
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("∫u dy / (U H)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path)


def _records(run: Path, until: float) -> list[dict]:
    """The report times' profiles of a run up to ``until`` (s), from its profiles.csv."""
    import csv

    by_t: dict[float, dict[str, list[float]]] = {}
    with (run / "profiles.csv").open() as fh:
        for row in csv.DictReader(fh):
            prof = by_t.setdefault(float(row.pop("t")), {})
            for key, val in row.items():
                prof.setdefault(key, []).append(float(val))
    return [{"t": t, "profile": {k: np.array(v) for k, v in prof.items()}}
            for t, prof in sorted(by_t.items()) if t <= until]


def table(runs: list[Path], until: float) -> None:
    """The benchmark's quantities of each run, computed again by the case from the run's
    files (so with this version's averaging window)."""
    rows = []
    for run in runs:
        summary = json.loads((run / "summary.json").read_text())
        s = _case(run).results(_records(run, until), _forces(run, until))
        s.update({k: summary[k] for k in ("n_fluid", "n_wall", "wall_time_s", "steps")})
        rows.append(s)
    if rows[0]["benchmark"] == "2D-2":
        print("| D/Δ | particles | steps | wall time (s) | St | err | c_D max | err | c_D mean "
              "| c_L max | err | Δp (t₀ + 1/2f) | err | Δp mean (range) | c_D max, surface |")
        print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for s in rows:
            e = {q: 100 * (s[q] / target("2D-2", q) - 1) for q in ("st", "cd", "cl", "dp")}
            print(f"| {s['resolution']} | {s['n_fluid'] + s['n_wall']} | {s['steps']} | "
                  f"{s['wall_time_s']:.0f} | {s['st']:.4f} | {e['st']:+.1f} % | "
                  f"{s['cd']:.3f} | {e['cd']:+.1f} % | {s['cd_mean']:.3f} | "
                  f"{s['cl']:.3f} | {e['cl']:+.1f} % | {s['dp']:.3f} | {e['dp']:+.0f} % | "
                  f"{s['dp_mean']:.2f} ({s['dp_range'][0]:.2f}–{s['dp_range'][1]:.2f}) | "
                  f"{s['cd_surface']:.2f} |")
        print("\nperiodic parts (harmonics of f up to the cut-off; rms: what each fit leaves)\n")
        print("| D/Δ | c_D max | err | c_L max | err | Δp (t₀ + 1/2f) | err "
              "| rms c_D | rms c_L | rms Δp |")
        print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for s in rows:
            e = {q: 100 * (s[f"{q}_periodic"] / target("2D-2", q) - 1) for q in ("cd", "cl", "dp")}
            rms = s["periodic_rms"]
            print(f"| {s['resolution']} | {s['cd_periodic']:.3f} | {e['cd']:+.1f} % | "
                  f"{s['cl_periodic']:.3f} | {e['cl']:+.1f} % | {s['dp_periodic']:.3f} | "
                  f"{e['dp']:+.0f} % | {rms['cd']:.3f} | {rms['cl']:.3f} | {rms['dp']:.2f} |")
        return
    print("| D/Δ | particles | steps | wall time (s) | c_D | err | c_D surface | c_L | err "
          "| Δp | err | L_a | err |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for s in rows:
        e = s["run_errors"]
        n = s["n_fluid"] + s["n_wall"]
        print(f"| {s['resolution']} | {n} | {s['steps']} | {s['wall_time_s']:.0f} | "
              f"{s['cd']:.3f} | "
              f"{100 * e['cd']:.1f} % | {s.get('cd_surface', float('nan')):.2f} | "
              f"{s['cl']:.4f} | {100 * e['cl']:.0f} % | {s['dp']:.4f} | {100 * e['dp']:.0f} % "
              f"| {s['la']:.4f} | {100 * e.get('la', float('nan')):.1f} % |")


def main(argv: list[str]) -> None:
    import argparse

    parser = argparse.ArgumentParser(description="Figures and tables of the DFG section of "
                                     "docs/open_boundaries.md from runs of one benchmark.")
    parser.add_argument("--name", default="dfg", help="prefix of the figures' files")
    parser.add_argument("--until", type=float, default=float("inf"), metavar="T",
                        help="use the runs' files up to t = T s only")
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN",
                        help="run directories, coarse first")
    args = parser.parse_args(argv)
    runs, until = args.runs, args.until
    IMG.mkdir(exist_ok=True)
    forces_figure(runs, IMG / f"{args.name}-forces.png", until)
    velocity_figure(runs[-1], IMG / f"{args.name}-velocity.png", until)
    table(runs, until)
    flux_figure(runs, IMG / f"{args.name}-flux.png", until)


if __name__ == "__main__":
    main(sys.argv[1:])
