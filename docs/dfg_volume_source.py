"""Where 2D-2's volume error comes from, region by region.

    python docs/dfg_volume_source.py [--n 10] [--tau 0.05] [--t-first 1.5] [--states 10]

runs 2D-2 with the density relaxed towards summation density over ``τ`` and, at
``--states`` times 0.05 s apart from ``--t-first`` on, compares two rates of each fluid
particle's density (1/s, divided by ρ): the one its particles' motion gives the
summation density ρ* = Σ_b m_b W_ab / S0 (the plain continuity sum with the drift
velocity ẋ = v + δu of every particle, shift included, zero for the walls' virtual
particles), and the fitted continuity rate the run integrates
(:class:`~pysph_lite.density.consistent.ConsistentContinuityDensity`, its diffusion
and relaxation left out). Their difference ``S`` is the rate at which the particles'
volumes m/ρ part from the space they fill; the relaxation holds ``ρ* - ρ`` at about
``τ S``. ``S`` splits into a velocity part (the continuity sum with v against the fit
of v) and a shift part (the sum with δu). Printed: the means over the states in five
regions, fluid particles at least one kernel support from the walls, and the mean
``ρ* - ρ`` there (docs/open_boundaries.md, 2D-2).
"""

from __future__ import annotations

import argparse

import numpy as np

from pysph_lite.cases.dfg import CENTRE, DIAMETER, HEIGHT, DFGCylinderCase
from pysph_lite.density.builtin import ContinuityDensity, SummationDensity
from pysph_lite.density.consistent import ConsistentContinuityDensity
from pysph_lite.testing import build_evaluation


def regions(x: np.ndarray) -> dict[str, np.ndarray]:
    """Masks of the five regions (the caller keeps the fluid away from the walls)."""
    dist = np.linalg.norm(x - np.asarray(CENTRE), axis=1)
    axis = np.abs(x[:, 1] - CENTRE[1]) < DIAMETER
    return {
        "ahead of the cylinder, 0.1 < x < 0.14 m": x[:, 0] < 0.14,
        "around it, r < 0.1 m": dist < 0.1,
        "near wake, 0.25 < x < 0.5 m": (x[:, 0] > 0.25) & (x[:, 0] < 0.5) & axis,
        "far wake, 1 < x < 2 m": (x[:, 0] > 1.0) & axis,
        "next to the plates, 0.3 < x < 1 m": (x[:, 0] > 0.3) & (x[:, 0] < 1.0)
        & ((x[:, 1] < 0.08) | (x[:, 1] > HEIGHT - 0.08)),
    }


def _summation_rate(ctx, velocity: np.ndarray, s0: float) -> np.ndarray:
    saved = ctx.particles.v.copy()
    ctx.particles.v[:] = velocity
    try:
        return ContinuityDensity().evaluate(ctx) / s0
    finally:
        ctx.particles.v[:] = saved


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10, help="D/Δ")
    parser.add_argument("--tau", type=float, default=0.05, help="density_relaxation τ, s")
    parser.add_argument("--t-first", type=float, default=1.5, help="first state's time, s")
    parser.add_argument("--states", type=int, default=10, help="number of states")
    args = parser.parse_args(argv)
    case = DFGCylinderCase(benchmark="2D-2", n=args.n, density_relaxation=args.tau)
    sim = case.build()
    s0 = sim.kernel.lattice_sum(sim.h, case.spacing)
    reach = sim.kernel.radius(sim.h)
    rows: dict[str, list[np.ndarray]] = {}
    for k in range(args.states):
        sim.run(args.t_first + 0.05 * k)
        p = sim.particles.copy()
        xdot = np.array(sim.model.latest_drift_velocity)
        ctx = build_evaluation(p, sim.kernel, sim.h, sim.eos)
        fitted = ConsistentContinuityDensity().evaluate(ctx)
        rho_star = SummationDensity().evaluate(ctx) / s0
        # the rate of ρ* as the particles move with v (the walls' particles stay put) and
        # with v + δu: the continuity sum with those velocities in place of v
        by_v = _summation_rate(ctx, np.where(p.fluid[:, None], p.v, xdot), s0)
        by_all = _summation_rate(ctx, xdot, s0)
        x = p.x
        dist = np.linalg.norm(x - np.asarray(CENTRE), axis=1)
        ok = (p.fluid & (dist > 0.5 * DIAMETER + reach) & (x[:, 1] > reach)
              & (x[:, 1] < HEIGHT - reach) & (x[:, 0] > 0.1) & (x[:, 0] < 2.0))
        for name, mask in regions(x).items():
            q = ok & mask
            rho = p.rho[q]
            rows.setdefault(name, []).append(np.array([
                np.mean((by_all[q] - fitted[q]) / rho), np.mean((by_v[q] - fitted[q]) / rho),
                np.mean((by_all[q] - by_v[q]) / rho), np.mean(rho_star[q] - rho)]))
        print(f"state at t = {sim.t:.3f} s", flush=True)
    print(f"\nD/Δ = {args.n}, τ = {args.tau:g} s, {args.states} states from t = "
          f"{args.t_first:g} s; rates in 1/s (mean over the states, ± their spread)\n")
    print("| region | S | velocity part | shift part | ρ* - ρ |")
    print("|---|---:|---:|---:|---:|")
    for name, values in rows.items():
        m, sd = np.mean(values, axis=0), np.std(values, axis=0)
        print(f"| {name} | {m[0]:+.3f} ± {sd[0]:.3f} | {m[1]:+.3f} | {m[2]:+.3f} | "
              f"{m[3]:+.4f} |")


if __name__ == "__main__":
    main()
