"""Running a :class:`~pysph_lite.cases.base.Case` and writing its results.

Files written to the output directory:

* ``summary.json`` -- case, preset, particle counts, steps, dt, wall time,
  and ``errors``: a list of ``{"t", "l2", "linf"}`` at the report times;
* ``profiles.csv`` -- the case's profile columns, one row per fluid particle
  per report time (``t,x,y,vx`` for the channel flows);
* ``<case>.png`` -- the case's figure (needs matplotlib);
* the case's tables (:meth:`~pysph_lite.cases.base.Case.tables`), one CSV each;
* ``forces.csv`` -- ``t,body,fx,fy[,fz]``: pressure and viscous force (N, or N/m in
  2-D) on each body with a surface quadrature, at every report time
  (:mod:`pysph_lite.forces`).

Results are rewritten after every report time, so a run that stops early
keeps what it had.
"""

from __future__ import annotations

import importlib.metadata as md
import logging
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import registry
from .cases.base import Case
from .output import atomic_path, write_csv, write_json
from .simulation import Simulation

log = logging.getLogger(__name__)


def _version() -> str:
    try:
        return md.version("pysph-lite")
    except md.PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def report_times(case: Case, t_end: float) -> list[float]:
    """The case's report times up to ``t_end``, and ``t_end`` itself."""
    times = [t for t in case.report_times if t <= t_end * (1 + 1e-12)]
    if not times or abs(times[-1] - t_end) > 1e-12 * max(1.0, t_end):
        times.append(t_end)
    return times


def run_case(case: Case, *, t_end: float | None = None, out: str | Path | None = None,
             progress: bool | str = False, times: Sequence[float] | None = None,
             plot: bool = True, overwrite: bool = True) -> dict[str, Any]:
    """Build, run and measure ``case``; write its files to ``out`` (if given).

    The Python API's door to the one run path (:func:`pysph_lite.driver.prepare`):
    the same checks, files and failure handling as ``pysph-lite run``. Returns
    the summary dictionary (also written as ``summary.json``). A run that
    diverges writes what it had, with ``"status": "diverged"`` and the error
    message, then re-raises; Ctrl-C stops it at a step boundary
    (``"interrupted"``, ``KeyboardInterrupt``); a file that cannot be written
    stops it with ``"failed"`` and :class:`~pysph_lite.errors.OutputError`.
    ``overwrite`` (default True here) lets a run replace an earlier run's files
    in ``out``.
    """
    from .config import RunConfig
    from .driver import prepare

    name = registry.name_of(case, "cases") or type(case).__name__
    params = {k: v for k, v in case.parameters().items() if k != "preset"}
    cfg = RunConfig(case=name, preset=case.preset, parameters=params, t_end=t_end,
                    report_times=None if times is None else tuple(times), plot=plot)
    return prepare(cfg, out, overwrite=overwrite, case=case).execute(progress=progress)


def components(sim: Simulation) -> dict[str, Any]:
    """Registry names (or class names) of a simulation's components."""

    def label(obj: Any, group: str) -> str:
        return registry.name_of(obj, group) or type(obj).__name__

    return {
        "kernel": label(sim.kernel, "kernels"), "h": sim.h,
        "eos": label(sim.eos, "eos"), "density": label(sim.density, "density"),
        "viscosity": None if sim.viscosity is None else label(sim.viscosity, "viscosity"),
        "boundaries": [label(b, "boundaries") for b in sim.boundaries],
        "integrator": label(sim.integrator, "integrators"), "xsph": sim.xsph,
        "shifting": None if sim.shifting is None else label(sim.shifting, "shifting"),
    }


def write_results(out_dir: Path, name: str, case: Case, summary: dict[str, Any],
                  records: list[dict[str, Any]], *, plot: bool = True,
                  tables: dict[str, dict[str, Any]] | None = None,
                  forces: Sequence[Sequence[Any]] = ()) -> None:
    """Write ``summary.json``, ``profiles.csv``, the case's ``tables`` (file name ->
    columns), ``forces.csv`` (rows ``t, body, fx, fy[, fz]``, if any) and (if ``plot``)
    ``<name>.png``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "summary.json", summary)
    for fname, cols in (tables or {}).items():
        keys = list(cols)
        write_csv(out_dir / fname, keys,
                  [[float(cols[c][k]) for c in keys] for k in range(len(cols[keys[0]]))])
    if forces:
        dim = len(forces[0]) - 2
        write_csv(out_dir / "forces.csv", ["t", "body", *("fx", "fy", "fz")[:dim]],
                  [list(row) for row in forces])
    if records:
        cols = list(records[0]["profile"].keys())
        rows = []
        for rec in records:
            prof = rec["profile"]
            for k in range(len(prof[cols[0]])):
                rows.append([rec["t"], *(float(prof[c][k]) for c in cols)])
        write_csv(out_dir / "profiles.csv", ["t", *cols], rows)
    if plot and records:
        try:
            with atomic_path(out_dir / f"{name}.png") as tmp:
                case.plot(records, tmp)
        except ImportError as exc:
            if not (exc.name or "").startswith("matplotlib"):
                raise
            warnings.warn("matplotlib is not installed: no plot written "
                          "(pip install 'pysph-lite[plots]')", stacklevel=2)


#: Column titles of known metrics in :func:`error_table` (others print under their key).
METRIC_TITLES = {"l2": "L2", "linf": "Linf", "l1": "L1"}


def error_table(summary: dict[str, Any]) -> str:
    """The summary's errors as a text table, in percent (every metric is a relative error)."""
    rows = summary["errors"]
    if not rows:
        return "(no report times reached)"
    keys = [k for k in rows[0] if k != "t"]
    head = "".join(f"  {METRIC_TITLES.get(k, k) + ' (%)':>12}" for k in keys)
    lines = [f"{'t (s)':>10}{head}"]
    for row in rows:
        lines.append(f"{row['t']:>10.4g}" + "".join(f"  {100 * row[k]:>12.4g}" for k in keys))
    return "\n".join(lines)


__all__ = ["components", "error_table", "report_times", "run_case", "write_results"]
