"""Running a configuration: results, snapshots, checkpoints, restart and failure handling.

:func:`execute` builds the case and Simulation of a
:class:`~pysph_lite.config.RunConfig`, runs it and writes into the output
directory:

* ``config.resolved.toml`` -- the fully resolved configuration with the
  versions in use (``pysph-lite run DIR/config.resolved.toml`` reproduces the run);
* ``summary.json``, ``profiles.csv``, ``<case>.png`` -- as
  :mod:`pysph_lite.runner` writes them, rewritten at every report time;
* ``snapshots/`` and ``particles.pvd`` -- if snapshots are asked for
  (:class:`~pysph_lite.io.SnapshotWriter`);
* ``checkpoint.npz`` -- if checkpoints are asked for
  (:class:`~pysph_lite.checkpoint.Checkpointer`); :func:`resume` continues
  from it to the same final state, bit for bit, as the run left alone.

A run that diverges writes a last snapshot of the offending state (all
fields, in every available format), marks ``summary.json`` as diverged with
the error message, keeps every file written before, and re-raises
:class:`~pysph_lite.errors.SimulationDiverged`.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from . import checkpoint as ckpt
from . import config as cfgmod
from . import registry
from .cases.base import Case
from .config import RunConfig
from .errors import ConfigurationError, SimulationDiverged
from .io import FIELDS, INDEX_NAME, SnapshotWriter, inside
from .output import atomic_write_text
from .runner import components, report_times, write_results
from .simulation import Simulation

log = logging.getLogger(__name__)

CONFIG_NAME = "config.resolved.toml"
_TEMP_FILE = re.compile(r"^\..+\.tmp(\.[A-Za-z0-9]+)?$")


@attrs.define(eq=False)
class CaseRecorder:
    """Observer that measures the case at its report times and keeps the run's summary.

    At each of ``times`` it records the case's errors and profile and rewrites
    ``summary.json`` and ``profiles.csv`` in ``directory`` (if given).
    """

    case: Case
    name: str
    times: frozenset[float] = attrs.field(converter=lambda ts: frozenset(float(t) for t in ts))
    directory: Path | None = None
    summary: dict[str, Any] = attrs.field(factory=dict)
    records: list[dict[str, Any]] = attrs.field(factory=list)
    #: Wall time (s) of earlier processes of this run (before a restart).
    wall_before: float = 0.0
    _start: float = attrs.field(factory=time.perf_counter, init=False, repr=False)

    def __call__(self, sim: Simulation) -> None:
        if sim.t not in self.times:
            return
        err = self.case.errors(sim)
        self.records.append({"t": sim.t, "errors": err, "profile": self.case.profile(sim)})
        self.summary["errors"].append({"t": sim.t, **err})
        log.info("t = %.6g s: %s", sim.t, ", ".join(f"{k} = {v:.4g}" for k, v in err.items()))
        self.update(sim)
        self.write(plot=False)

    @property
    def wall_time(self) -> float:
        """Wall time of the whole run so far (all processes), s."""
        return self.wall_before + time.perf_counter() - self._start

    def update(self, sim: Simulation) -> None:
        """Refresh the summary's step, time and speed entries."""
        s = self.summary
        s["steps"] = sim.step_count
        s["t"] = sim.t
        s["dt"] = None if math.isnan(sim.last_dt) else sim.last_dt
        s["wall_time_s"] = self.wall_time
        s["neighbour_builds"] = sim.neighbour_builds
        wall = s["wall_time_s"]
        s["fluid_particle_steps_per_s"] = (sim.particles.n_fluid * sim.step_count / wall
                                           if wall > 0 else None)

    def write(self, plot: bool) -> None:
        """Write summary.json, profiles.csv and (if ``plot``) the figure."""
        if self.directory is not None:
            write_results(self.directory, self.name, self.case, self.summary, self.records,
                          plot=plot)

    def state_dict(self) -> dict[str, np.ndarray]:
        """Records and summary so far, for a checkpoint."""
        out: dict[str, np.ndarray] = {
            "records": np.array(json.dumps([{"t": r["t"], "errors": r["errors"]}
                                            for r in self.records])),
            "summary": np.array(json.dumps(self.summary)),
        }
        for k, rec in enumerate(self.records):
            for col, arr in rec["profile"].items():
                out[f"profile/{k}/{col}"] = np.asarray(arr)
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        heads = json.loads(str(data["records"]))
        self.summary = json.loads(str(data["summary"]))
        self.records = []
        for k, head in enumerate(heads):
            prefix = f"profile/{k}/"
            profile = {key[len(prefix):]: np.asarray(v) for key, v in data.items()
                       if key.startswith(prefix)}
            self.records.append({"t": head["t"], "errors": head["errors"], "profile": profile})


def _meshio_available() -> bool:
    try:
        import meshio  # noqa: F401
    except ImportError:
        return False
    return True


def _remove_temporaries(*folders: Path) -> None:
    """Remove temporary files a killed process left behind (never finished files)."""
    for folder in folders:
        if folder.is_dir():
            for entry in folder.iterdir():
                if entry.is_file() and _TEMP_FILE.match(entry.name):
                    entry.unlink()


def _forget_previous_run(out: Path, cfg: RunConfig) -> None:
    """A fresh run in a used directory: drop the old checkpoint and the old snapshots."""
    old = out / ckpt.CHECKPOINT_NAME
    if old.exists():
        log.info("removing the checkpoint of an earlier run in %s", out)
        old.unlink()
    subdir = cfg.snapshots.directory if cfg.snapshots is not None else "snapshots"
    index = inside(out, subdir) / INDEX_NAME
    if index.is_file():
        try:
            entries = json.loads(index.read_text()).get("snapshots", [])
        except (OSError, ValueError):
            entries = []
        for e in entries:
            for f in e.get("files", []):
                try:
                    inside(out, f).unlink(missing_ok=True)
                except ConfigurationError:
                    continue
        index.unlink()


def execute(cfg: RunConfig, out: str | os.PathLike[str], *, progress: bool = False,
            step_observers: Sequence[Callable[[Simulation], Any]] = ()) -> dict[str, Any]:
    """Run ``cfg`` with its results in ``out``; returns the summary (also ``summary.json``).

    ``step_observers`` are extra step observers, called after the snapshot
    writer's and the checkpointer's.
    """
    return _run(cfg, Path(out), None, progress, step_observers)


def resume(out: str | os.PathLike[str], *, progress: bool = False,
           step_observers: Sequence[Callable[[Simulation], Any]] = ()) -> dict[str, Any]:
    """Continue the run in ``out`` from its checkpoint, with the configuration stored there.

    The final state is bit for bit the one the run would have reached
    uninterrupted; summary, profiles, snapshots and the ParaView index are
    carried on from the checkpoint.
    """
    out = Path(out)
    if not out.is_dir():
        raise ConfigurationError(f"no run directory {str(out)!r}")
    state = ckpt.read(out / ckpt.CHECKPOINT_NAME)
    cfg = cfgmod.loads(state.meta["config"],
                       source=f"the configuration in {out}/{ckpt.CHECKPOINT_NAME}")
    return _run(cfg, out, state, progress, step_observers)


def _run(cfg: RunConfig, out: Path, state: ckpt.Checkpoint | None, progress: bool,
         step_observers: Sequence[Callable[[Simulation], Any]]) -> dict[str, Any]:
    restarts = 0 if state is None else int(state.meta.get("restarts", 0)) + 1
    out.mkdir(parents=True, exist_ok=True)
    case, sim = cfg.build()
    name = registry.name_of(case, "cases") or type(case).__name__.lower()
    t_end = cfg.t_end if cfg.t_end is not None else case.default_t_end
    times = list(cfg.report_times) if cfg.report_times is not None else report_times(case, t_end)
    if state is None:
        text = cfgmod.dumps(cfgmod.resolve(cfg, case, sim, t_end=t_end, report_times=times))
        recorded = cfg.versions.get("pysph-lite")
        if recorded is not None and recorded != cfgmod.versions()["pysph-lite"]:
            log.warning("the configuration was resolved by pysph_lite %s, this is %s: the run "
                        "need not reproduce the original bit for bit", recorded,
                        cfgmod.versions()["pysph-lite"])
        _forget_previous_run(out, cfg)
        atomic_write_text(out / CONFIG_NAME, text)
    else:
        text = state.meta["config"]

    recorder = CaseRecorder(case, name, times, out)
    recorder.summary = {
        "case": name, "preset": case.preset, **case.counts(sim),
        "steps": 0, "dt": None, "wall_time_s": 0.0, "errors": [],
        "status": "running", "parameters": case.parameters(),
        "components": components(sim), "pysph_lite_version": cfgmod.versions()["pysph-lite"],
        "config": CONFIG_NAME,
    }
    writer = None
    if cfg.snapshots is not None:
        s = cfg.snapshots
        writer = SnapshotWriter(out, fields=s.fields, formats=s.formats, every=s.every,
                                times=s.times, subdir=s.directory, prefix=s.prefix,
                                initial=s.initial)
    ckpt_before = 0.0 if state is None else float(state.meta.get("checkpoint_time_s", 0.0))
    ckpt_count = 0 if state is None else int(state.meta.get("checkpoints", 0))
    checkpointer = None
    if cfg.checkpoint is not None:
        def meta() -> dict[str, Any]:
            spent = checkpointer.seconds if checkpointer is not None else 0.0
            return {"config": text, "wall_time_s": recorder.wall_time, "restarts": restarts,
                    "checkpoint_time_s": ckpt_before + spent,
                    "checkpoints": ckpt_count + (checkpointer.count + 1 if checkpointer else 0),
                    "pysph_lite_version": recorder.summary["pysph_lite_version"]}

        checkpointer = ckpt.Checkpointer(out / ckpt.CHECKPOINT_NAME,
                                         every_steps=cfg.checkpoint.every_steps,
                                         every_seconds=cfg.checkpoint.every_seconds,
                                         sources={"recorder": recorder, "snapshots": writer},
                                         meta=meta)
    if state is not None:
        _remove_temporaries(out, *([writer.folder] if writer is not None else []))
        sim.load_state_dict(state.simulation)
        recorder.load_state_dict(state.observers["recorder"])
        recorder.wall_before = float(state.meta.get("wall_time_s", 0.0))
        if writer is not None and "snapshots" in state.observers:
            writer.load_state_dict(state.observers["snapshots"])
        recorder.summary["restarts"] = restarts
        written_by = state.meta.get("pysph_lite_version")
        if written_by != recorder.summary["pysph_lite_version"]:
            log.warning("the checkpoint was written by pysph_lite %s, this is %s: the run "
                        "continues, but need not match an uninterrupted run bit for bit",
                        written_by, recorder.summary["pysph_lite_version"])
        log.info("resuming %s at step %d, t = %.6g s (restart %d)", out, sim.step_count, sim.t,
                 restarts)
    elif writer is not None:
        writer.start(sim)

    outputs = sorted(set(times) | set(writer.times if writer is not None else ()))
    observers: list[Callable[[Simulation], Any]] = [recorder]
    steppers: list[Callable[[Simulation], Any]] = []
    if writer is not None:
        observers.append(writer)
        steppers.append(writer.on_step)
    if checkpointer is not None:
        steppers.append(checkpointer.on_step)
    steppers.extend(step_observers)

    def finish(status: str) -> None:
        recorder.summary["status"] = status
        recorder.update(sim)
        if checkpointer is not None:
            recorder.summary["checkpoints"] = ckpt_count + checkpointer.count
            recorder.summary["checkpoint_time_s"] = ckpt_before + checkpointer.seconds
        if writer is not None:
            recorder.summary["snapshots"] = len(writer.entries)

    try:
        if sim.t < t_end:
            sim.run(t_end, output_times=outputs, observers=observers, progress=progress,
                    step_observers=steppers)
    except SimulationDiverged as exc:
        last = _last_snapshot(out, sim, writer)
        finish("diverged")
        recorder.summary["message"] = str(exc)
        recorder.summary["last_snapshot"] = list(last)
        exc.snapshot = tuple(str(out / f) for f in last)
        recorder.write(plot=cfg.plot)
        raise
    except KeyboardInterrupt:
        finish("interrupted")
        recorder.write(plot=False)
        raise
    finish("completed")
    if checkpointer is not None:
        checkpointer.save(sim, status="completed")
        recorder.summary["checkpoints"] = ckpt_count + checkpointer.count
        recorder.summary["checkpoint_time_s"] = ckpt_before + checkpointer.seconds
    recorder.write(plot=cfg.plot)
    return recorder.summary


def _last_snapshot(out: Path, sim: Simulation, writer: SnapshotWriter | None
                   ) -> tuple[str, ...]:
    """Write the offending state with every field (into the snapshot series if there is one)."""
    formats = ("npz", "vtk") if _meshio_available() else ("npz",)
    if writer is None:
        writer = SnapshotWriter(out, fields=tuple(FIELDS), formats=formats, initial=False)
    p = sim.particles
    data = {name: getattr(p, name) for name in FIELDS}
    saved = writer.fields
    try:
        writer.fields = tuple(FIELDS)
        entry = writer.write_state(sim.step_count, sim.t, p.x, p.fluid, data)
    finally:
        writer.fields = saved
    log.warning("the state at step %d was written to %s", sim.step_count,
                ", ".join(entry.files))
    return entry.files


__all__ = ["CONFIG_NAME", "CaseRecorder", "execute", "resume"]
