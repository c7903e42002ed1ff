"""Running a configuration: results, snapshots, checkpoints, restart and failure handling.

:func:`execute` builds the case and Simulation of a
:class:`~pysph_lite.config.RunConfig`, runs it and writes into the output
directory:

* ``config.resolved.toml`` -- the fully resolved configuration with the
  versions in use (``pysph-lite run DIR/config.resolved.toml`` reproduces the run);
* ``summary.json``, ``profiles.csv``, ``<case>.png`` -- as
  :mod:`pysph_lite.runner` writes them, rewritten at every report time;
  with them the case's own tables (:meth:`~pysph_lite.cases.base.Case.tables`,
  e.g. ``u_centreline.csv``) and, if any wall has a surface quadrature,
  ``forces.csv`` (:mod:`pysph_lite.forces`);
* ``snapshots/`` and ``particles.pvd`` -- if snapshots are asked for
  (:class:`~pysph_lite.io.SnapshotWriter`);
* ``checkpoint.npz`` -- if checkpoints are asked for
  (:class:`~pysph_lite.checkpoint.Checkpointer`); :func:`resume` continues
  from it to the same final state, bit for bit, as the run left alone.

Everything is checked before the directory is touched (:func:`prepare`): the
configuration, the memory and step count (:mod:`pysph_lite.resources`),
report and snapshot times against ``t_end``, the checkpoint of a resumed
run, and the directory itself (:mod:`pysph_lite.rundir`): a fresh run into a
directory that holds another run's files is refused unless ``overwrite``.

A run that diverges writes a last snapshot of the offending state (all
fields, in every available format), marks ``summary.json`` as diverged with
the error message, keeps every file written before, and re-raises
:class:`~pysph_lite.errors.SimulationDiverged`. Ctrl-C or SIGTERM stops it at the next
step boundary (``interrupted``, on the numpy and the compiled path alike;
:mod:`pysph_lite.interrupt`), and a run that writes checkpoints writes one of that
step. A file that cannot be written stops it with ``failed`` and the reason in
``summary.json`` (if that can still be written) and raises
:class:`~pysph_lite.errors.OutputError`; the checkpoint on disk is then the last whole
one.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from . import checkpoint as ckpt
from . import config as cfgmod
from . import registry, resources, rundir
from .cases.base import Case
from .config import RunConfig
from .errors import ConfigurationError, OutputError, SimulationDiverged
from .interrupt import StepInterrupt, StepStop, is_interrupt
from .io import FIELDS, SnapshotWriter
from .output import atomic_write_text, write_json
from .pipeline.compiling import watch
from .runner import components, report_times, write_results
from .simulation import Simulation

log = logging.getLogger(__name__)

CONFIG_NAME = "config.resolved.toml"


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
    #: The case's tables at the latest report time (file name -> columns).
    tables: dict[str, dict[str, np.ndarray]] = attrs.field(factory=dict)
    #: Rows ``(t, body, f_x, f_y[, f_z])`` of the forces on the bodies at the report times.
    forces: list[tuple[Any, ...]] = attrs.field(factory=list)
    #: Wall time (s) of earlier processes of this run (before a restart).
    wall_before: float = 0.0
    _start: float = attrs.field(factory=time.perf_counter, init=False, repr=False)
    #: The process's compile time when the recorder was made (numba's compile events).
    _compiled0: float = attrs.field(factory=lambda: watch().seconds, init=False, repr=False)

    def __call__(self, sim: Simulation) -> None:
        if sim.t not in self.times:
            return
        err = self.case.errors(sim)
        self.records.append({"t": sim.t, "errors": err, "profile": self.case.profile(sim)})
        self.tables = {name: table.columns for name, table in self.case.tables(sim).items()}
        self.forces.extend((sim.t, body, *(float(c) for c in f))
                           for body, f in self.case.forces(sim).items())
        self.summary["errors"].append({"t": sim.t, **err})
        self.summary.update(self.case.results(self.records, self.forces))
        self.summary.update(self.case.summary_entries(sim))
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
        # The speed of stepping: the time spent compiling the loops (once) is left out.
        stepping = s["wall_time_s"] - (watch().seconds - self._compiled0)
        s["fluid_particle_steps_per_s"] = (sim.particles.n_fluid * sim.step_count / stepping
                                           if stepping > 0 else None)
        if sim.ledger is not None:
            # Open boundaries change the particle set: the counts now, and the mass account.
            s.update(self.case.counts(sim))
            s["mass"] = sim.ledger.report(sim.particles)

    def write(self, plot: bool) -> None:
        """Write summary.json, profiles.csv and (if ``plot``) the figure."""
        if self.directory is not None:
            write_results(self.directory, self.name, self.case, self.summary, self.records,
                          plot=plot, tables=self.tables, forces=self.forces)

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
        out["tables"] = np.array(json.dumps({name: list(cols) for name, cols
                                             in self.tables.items()}))
        for name, cols in self.tables.items():
            for col, arr in cols.items():
                out[f"table/{name}/{col}"] = np.asarray(arr)
        out["forces"] = np.array(json.dumps(self.forces))
        return out

    def load_state_dict(self, data: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict` (checked: the data come from a file)."""
        heads, summary = _json_entry(data, "records"), _json_entry(data, "summary")
        if not isinstance(summary, dict) or not isinstance(summary.get("errors"), list) \
                or not all(_numbers(row) and "t" in row for row in summary["errors"]):
            raise ConfigurationError("the recorded summary must be a JSON object with a list "
                                     "of errors, each {\"t\": ..., metric: number}")
        if not isinstance(heads, list) or not all(
                isinstance(h, dict) and _numbers({"t": h.get("t")})
                and _numbers(h.get("errors")) for h in heads):
            raise ConfigurationError("the recorded report times must be a list of {\"t\", "
                                     "\"errors\"} objects with numbers")
        records = []
        columns: set[str] | None = None
        for k, head in enumerate(heads):
            prefix = f"profile/{k}/"
            profile = {key[len(prefix):]: np.asarray(v) for key, v in data.items()
                       if key.startswith(prefix)}
            lengths = {np.shape(v) for v in profile.values()}
            if not profile or len(lengths) != 1 or len(next(iter(lengths))) != 1 \
                    or (columns is not None and set(profile) != columns):
                raise ConfigurationError(f"the recorded profile {k} must hold the same 1-D "
                                         "columns of one length as the others")
            columns = set(profile)
            records.append({"t": head["t"], "errors": head["errors"], "profile": profile})
        tables: dict[str, dict[str, np.ndarray]] = {}
        if "tables" in data:
            heads = _json_entry(data, "tables")
            if not isinstance(heads, dict) or not all(
                    isinstance(v, list) and all(isinstance(c, str) for c in v)
                    for v in heads.values()):
                raise ConfigurationError("the recorded tables must map file names to columns")
            for name, cols in heads.items():
                try:
                    tables[name] = {c: np.asarray(data[f"table/{name}/{c}"]) for c in cols}
                except KeyError as exc:
                    raise ConfigurationError(f"the recorded table {name!r} lacks the column "
                                             f"{exc.args[0]!r}") from None
        forces: list[tuple[Any, ...]] = []
        if "forces" in data:
            rows = _json_entry(data, "forces")
            if not isinstance(rows, list) or not all(
                    isinstance(r, list) and len(r) >= 3 and isinstance(r[1], str)
                    and _numbers({"t": r[0], **{str(i): v for i, v in enumerate(r[2:])}})
                    for r in rows):
                raise ConfigurationError("the recorded forces must be rows [t, body, fx, ...]")
            forces = [tuple(r) for r in rows]
        self.summary = summary
        self.records = records
        self.tables = tables
        self.forces = forces


def _numbers(row: Any) -> bool:
    """A dict of str -> real number (JSON's int or float, not bool)."""
    return isinstance(row, dict) and all(
        isinstance(k, str) and isinstance(v, (int, float)) and not isinstance(v, bool)
        for k, v in row.items())


def _json_entry(data: dict[str, np.ndarray], key: str) -> Any:
    arr = data.get(key)
    if arr is None or np.shape(arr) != () or np.asarray(arr).dtype.kind != "U":
        raise ConfigurationError(f"the recorder state has no {key!r} text")
    try:
        return json.loads(str(arr))
    except ValueError:
        raise ConfigurationError(f"the recorder state's {key!r} is not valid JSON") from None


def _meshio_available() -> bool:
    try:
        import meshio  # noqa: F401
    except ImportError:
        return False
    return True


def _meta_number(meta: dict[str, Any], key: str, integer: bool, source: str) -> float:
    """A count or a duration from a checkpoint's metadata, checked (it is read from a file)."""
    value = meta.get(key, 0)
    ok = isinstance(value, int if integer else (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value) and value >= 0
    if not ok:
        what = "an integer >= 0" if integer else "a number >= 0"
        raise ConfigurationError(f"{source}: its metadata {key!r} must be {what}, got {value!r}")
    return int(value) if integer else float(value)


def _check_times(cfg: RunConfig, times: Sequence[float], t_end: float) -> None:
    """Report and snapshot times beyond ``t_end`` would be silently skipped: refuse them."""
    late = cfgmod.late_times(times, t_end)
    if late:
        raise ConfigurationError(f"report times lie beyond t_end = {t_end:g} s: {late}; lower "
                                 "them or raise t_end")
    late = cfgmod.late_times(cfg.snapshots.times if cfg.snapshots is not None else (), t_end)
    if late:
        raise ConfigurationError(
            f"snapshot times lie beyond t_end = {t_end:g} s and would never be written: "
            f"{late}; lower them (--snapshot-times, [output.snapshots] times) or raise t_end")


def _output_error(exc: OSError, fallback: Path) -> OutputError:
    path = exc.filename if exc.filename is not None else fallback
    return OutputError(str(path), exc.strerror or str(exc), exc.errno)


@attrs.define(eq=False)
class PreparedRun:
    """A run whose configuration, memory, step count and output directory have been checked,
    and which has not written anything yet (:func:`prepare`); :meth:`execute` runs it."""

    cfg: RunConfig
    #: The output directory (None: a run that writes no files, e.g. from the Python API).
    out: Path | None
    case: Case
    sim: Simulation
    name: str
    t_end: float
    times: list[float]
    writer: SnapshotWriter | None
    recorder: CaseRecorder
    state: ckpt.Checkpoint | None
    config_text: str
    #: Files of an earlier run that a fresh run removes first (only with ``overwrite``).
    replaces: list[str]
    restarts: int = 0
    ckpt_before: float = 0.0
    ckpt_count: int = 0

    @property
    def writes(self) -> bool:
        """Whether this process writes the run's files: always, except in the processes
        other than 0 of a distributed run (they write only their checkpoint parts)."""
        return getattr(self.sim, "is_root", True)

    @property
    def already_complete(self) -> bool:
        """A resumed run whose checkpoint was written at its end: nothing is left to do."""
        return (self.state is not None and self.state.meta.get("status") == "completed"
                and self.sim.t >= self.t_end)

    def execute(self, *, progress: bool | str = False,
                step_observers: Sequence[Callable[[Simulation], Any]] = ()) -> dict[str, Any]:
        """Run to ``t_end`` writing the results; returns the summary (also ``summary.json``).

        Raises :class:`~pysph_lite.errors.SimulationDiverged`, ``KeyboardInterrupt``
        (Ctrl-C, at a step boundary) or :class:`~pysph_lite.errors.OutputError` (a
        file could not be written; ``summary.json`` then says ``failed`` if it can be
        written, and the last checkpoint is the last whole one). Any other error is
        raised as it is, after ``summary.json`` has been made to say ``failed`` with
        the error as its ``message``.
        """
        out, sim, recorder, writer = self.out, self.sim, self.recorder, self.writer
        if self.already_complete:
            log.info("the run in %s is already complete: nothing to do", out)
            self.recorder.summary["checkpoints"] = self.ckpt_count
            return self.recorder.summary
        checkpointer = self._checkpointer()
        outputs = sorted(set(self.times) | set(writer.times if writer is not None else ()))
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
            if hasattr(sim, "counts"):  # a distributed run: particles per process
                recorder.summary["parallel"] = sim.counts()
            if checkpointer is not None:
                recorder.summary["checkpoints"] = self.ckpt_count + checkpointer.count
                recorder.summary["checkpoint_time_s"] = self.ckpt_before + checkpointer.seconds
            if writer is not None:
                recorder.summary["snapshots"] = len(writer.entries)

        def note(status: str, message: str) -> bool:
            """Record how the run ended in summary.json (if it can be written)."""
            finish(status)
            recorder.summary["message"] = message
            try:
                if out is not None and self.writes and out.is_dir():
                    write_json(out / "summary.json", recorder.summary)
                    return True
            except OSError as again:
                log.error("summary.json could not be updated: %s", again.strerror)
            return False

        # Ctrl-C is deferred to a step boundary from the first write to the last, so that
        # the files always say how the run ended.
        stop = StepInterrupt(notify=progress or sys.stderr.isatty())
        with stop:
            try:
                self._start()
                if sim.t < self.t_end:
                    sim.run(self.t_end, output_times=outputs, observers=observers,
                            progress=progress, step_observers=[*steppers, stop])
                finish("completed")
                if checkpointer is not None:
                    checkpointer.save(sim, status="completed")
                    recorder.summary["checkpoints"] = self.ckpt_count + checkpointer.count
                    recorder.summary["checkpoint_time_s"] = (self.ckpt_before
                                                             + checkpointer.seconds)
                recorder.write(plot=self.cfg.plot)
            except SimulationDiverged as exc:
                self._diverged(exc, finish)
                raise
            except (KeyboardInterrupt, SystemError) as exc:
                if not is_interrupt(exc):
                    note("failed", f"{type(exc).__name__}: {exc}")
                    raise
                if checkpointer is not None and isinstance(exc, StepStop):
                    # stopped after a whole step: a checkpoint of it loses nothing (a
                    # scheduler's time limit, say); a second Ctrl-C mid-step keeps the last
                    try:
                        checkpointer.save(sim)
                    except OSError as again:
                        log.error("the checkpoint at the stop could not be written: %s",
                                  again.strerror)
                finish("interrupted")
                try:
                    if out is not None and self.writes and out.is_dir():
                        recorder.write(plot=False)
                except OSError as again:
                    log.error("summary.json could not be updated: %s", again.strerror)
                raise KeyboardInterrupt from None
            except OSError as exc:
                if out is None:
                    raise
                error = _output_error(exc, out)
                error.summary_written = note("failed", str(error))
                raise error from None
            except Exception as exc:
                # A component refusing what it meets at the first evaluation (e.g. a wall
                # with too few fluid neighbours), or an error in the code (a component, a
                # case's measurement): the run stops as failed, not as running, with what
                # it wrote and its last checkpoint, and the error goes on (a code error's
                # message names its type; its traceback follows).
                note("failed", str(exc) if isinstance(exc, ConfigurationError)
                     else f"{type(exc).__name__}: {exc}")
                raise
        return recorder.summary

    # ---- pieces of execute ------------------------------------------------------------
    def _start(self) -> None:
        """The first writes: a fresh run clears what it replaces and writes its configuration;
        a resumed one drops a killed process's temporary files and rewrites the indexes."""
        if self.out is None:
            return
        if not self.writes:  # another process of a distributed run: process 0 writes these
            self.sim.barrier()
            return
        folders = [self.writer.folder] if self.writer is not None else []
        if self.state is None:
            if self.replaces:
                log.info("replacing the earlier run in %s (%s)", self.out,
                         ", ".join(self.replaces))
                rundir.clear_run(self.out, [self.cfg.snapshots.directory]
                                 if self.cfg.snapshots is not None else [])
            rundir.make_directory(self.out)
            rundir.remove_temporaries(self.out, *folders)
            atomic_write_text(self.out / CONFIG_NAME, self.config_text)
            if self.writer is not None:
                self.writer.start(self.sim)
        else:
            rundir.remove_temporaries(self.out, *folders)
            # the same configuration, or the one continued to a new end time
            atomic_write_text(self.out / CONFIG_NAME, self.config_text)
            if self.writer is not None and self.writer.entries:
                self.writer.rewrite_indexes()
        if hasattr(self.sim, "barrier"):
            self.sim.barrier()

    def _checkpointer(self) -> ckpt.Checkpointer | None:
        cfg, recorder = self.cfg, self.recorder
        if cfg.checkpoint is None or self.out is None:
            return None
        checkpointer: ckpt.Checkpointer | None = None

        def meta() -> dict[str, Any]:
            spent = checkpointer.seconds if checkpointer is not None else 0.0
            count = checkpointer.count + 1 if checkpointer is not None else 0
            return {"config": self.config_text, "wall_time_s": recorder.wall_time,
                    "restarts": self.restarts, "checkpoint_time_s": self.ckpt_before + spent,
                    "checkpoints": self.ckpt_count + count,
                    "pysph_lite_version": recorder.summary["pysph_lite_version"]}

        kind: Any = ckpt.Checkpointer
        extra: dict[str, Any] = {}
        world = getattr(self.sim, "world", None)
        if world is not None:  # a distributed run: one part per process
            from .parallel.checkpoint import RankCheckpointer

            kind, extra = RankCheckpointer, {"world": world}
        checkpointer = kind(self.out / ckpt.CHECKPOINT_NAME,
                            every_steps=cfg.checkpoint.every_steps,
                            every_seconds=cfg.checkpoint.every_seconds,
                            sources={"recorder": recorder, "snapshots": self.writer},
                            meta=meta, **extra)
        return checkpointer

    def _diverged(self, exc: SimulationDiverged, finish: Callable[[str], None]) -> None:
        recorder = self.recorder
        if self.out is None or not self.writes:
            finish("diverged")
            recorder.summary["message"] = str(exc)
            return
        try:
            last = _last_snapshot(self.out, self.sim, self.writer)
        except OSError as err:
            log.error("the state of the diverged run could not be written: %s", err.strerror)
            last = ()
        finish("diverged")
        recorder.summary["message"] = str(exc)
        recorder.summary["last_snapshot"] = list(last)
        exc.snapshot = tuple(str(self.out / f) for f in last)
        try:
            recorder.write(plot=self.cfg.plot)
        except OSError as err:
            log.error("the results of the diverged run could not be written: %s", err.strerror)


def prepare(cfg: RunConfig, out: str | os.PathLike[str] | None, *, overwrite: bool = False,
            state: ckpt.Checkpoint | None = None, option: str = "the output directory",
            case: Case | None = None, config_text: str | None = None) -> PreparedRun:
    """Check everything about a run before it touches its output directory.

    The configuration and the case's parameters, the memory the run needs and
    its step count (:mod:`pysph_lite.resources`), report and snapshot times
    against ``t_end``, and the output directory: it must be one this process
    can write, and a fresh run (``state`` None) into a directory that holds
    another run's files is refused unless ``overwrite`` (then those files, and
    only those, are replaced). ``state`` is the checkpoint of a resumed run,
    checked against the rebuilt Simulation here. ``option`` names the output
    directory's source in messages (e.g. ``--out``). ``case`` is the case object
    if the caller has one (the Python API); ``out`` None runs without writing
    anything. ``config_text`` replaces a resumed run's stored configuration (that
    of ``cfg``, continued to another end time by :func:`prepare_resume`).

    This is the one path every run takes: ``pysph-lite run``, ``resume``,
    ``convergence`` and ``validate``, and :func:`pysph_lite.runner.run_case`.
    """
    if out is None:
        return _prepare_in_memory(cfg, case)
    if state is None:
        rundir.check_target(out, option)
    out = Path(out)
    source = f"the checkpoint {str(out / ckpt.CHECKPOINT_NAME)!r}"
    case = cfg.make_case() if case is None else case
    resources.check_case(case)
    case, sim = cfg.build(case)
    sim = _distribute(sim)
    name = registry.name_of(case, "cases") or type(case).__name__.lower()
    t_end = cfg.t_end if cfg.t_end is not None else case.default_t_end
    times = list(cfg.report_times) if cfg.report_times is not None else report_times(case, t_end)
    _check_times(cfg, times, t_end)
    writer = None
    if cfg.snapshots is not None:
        s = cfg.snapshots
        writer = SnapshotWriter(out, fields=s.fields, formats=s.formats, every=s.every,
                                times=s.times, subdir=s.directory, prefix=s.prefix,
                                initial=s.initial)
    recorder = CaseRecorder(case, name, times, out if getattr(sim, "is_root", True) else None)
    recorder.summary = _summary(case, sim, name)
    run = PreparedRun(cfg, out, case, sim, name, t_end, times, writer, recorder, state, "", [])
    if state is None:
        recorded = cfg.versions.get("pysph-lite")
        if recorded is not None and recorded != cfgmod.versions()["pysph-lite"]:
            log.warning("the configuration was resolved by pysph_lite %s, this is %s: the run "
                        "need not reproduce the original bit for bit", recorded,
                        cfgmod.versions()["pysph-lite"])
        run.config_text = cfgmod.dumps(cfgmod.resolve(cfg, case, sim, t_end=t_end,
                                                      report_times=times))
        if sim.t < t_end:
            resources.check_simulation(sim, t_end)
        subdirs = [cfg.snapshots.directory] if cfg.snapshots is not None else []
        run.replaces = rundir.run_files(out, subdirs)
        rundir.refuse_if_used(out, run.replaces, overwrite=overwrite,
                              resumable=(out / ckpt.CHECKPOINT_NAME).is_file(), option=option)
        _all_checked(sim)
        return run
    from .parallel.checkpoint import for_this_process

    state = run.state = for_this_process(state, out, getattr(sim, "world", None))
    run.config_text = state.meta["config"] if config_text is None else config_text
    run.restarts = _meta_number(state.meta, "restarts", True, source) + 1
    run.ckpt_before = _meta_number(state.meta, "checkpoint_time_s", False, source)
    run.ckpt_count = _meta_number(state.meta, "checkpoints", True, source)
    wall_before = _meta_number(state.meta, "wall_time_s", False, source)
    fresh = recorder.summary
    _restore(state, sim, recorder, writer, source)
    # What the rebuilt run is comes from its configuration, not from the saved copy.
    for key, value in fresh.items():
        if key not in ("steps", "dt", "wall_time_s", "errors", "status", "pysph_lite_version"):
            recorder.summary[key] = value
    recorder.summary.setdefault("pysph_lite_version", fresh["pysph_lite_version"])
    recorder.wall_before = wall_before
    recorder.summary["restarts"] = run.restarts
    written_by = state.meta.get("pysph_lite_version")
    if written_by != fresh["pysph_lite_version"]:
        log.warning("the checkpoint was written by pysph_lite %s, this is %s: the run "
                    "continues, but need not match an uninterrupted run bit for bit",
                    written_by, fresh["pysph_lite_version"])
    if not run.already_complete:
        if sim.t < t_end:
            resources.check_simulation(sim, t_end)
        log.info("resuming %s at step %d, t = %.6g s (restart %d)", out, sim.step_count, sim.t,
                 run.restarts)
    _all_checked(sim)
    return run


def _distribute(sim: Simulation) -> Any:
    """``sim`` itself in a serial run; in a process of an MPI job of several, this process's
    part of it (:class:`~pysph_lite.parallel.simulation.DistributedSimulation`)."""
    from . import parallel

    world = parallel.world()
    if world is None:
        return sim
    from .parallel.simulation import DistributedSimulation

    return DistributedSimulation.distribute(world, sim)


def _all_checked(sim: Any) -> None:
    """In a distributed run, wait until every process has checked the run (before process 0
    writes anything that another's checks would see)."""
    if hasattr(sim, "barrier"):
        sim.barrier()


def _summary(case: Case, sim: Simulation, name: str) -> dict[str, Any]:
    """The summary a run starts with."""
    return {
        "case": name, "preset": case.preset, **case.counts(sim),
        "steps": 0, "dt": None, "wall_time_s": 0.0, "errors": [],
        "status": "running", "parameters": case.parameters(),
        "components": components(sim), "backend": sim.backend_in_use,
        "fallbacks": sim.fallbacks, "pysph_lite_version": cfgmod.versions()["pysph-lite"],
        "config": CONFIG_NAME,
        **({"parallel": sim.counts()} if hasattr(sim, "counts") else {}),
    }


def _prepare_in_memory(cfg: RunConfig, case: Case | None) -> PreparedRun:
    """A run that writes nothing (no output directory): the Python API's."""
    case = cfg.make_case() if case is None else case
    resources.check_case(case)
    case, sim = cfg.build(case)
    sim = _distribute(sim)
    name = registry.name_of(case, "cases") or type(case).__name__.lower()
    t_end = cfg.t_end if cfg.t_end is not None else case.default_t_end
    times = list(cfg.report_times) if cfg.report_times is not None else report_times(case, t_end)
    _check_times(cfg, times, t_end)
    if sim.t < t_end:
        resources.check_simulation(sim, t_end)
    recorder = CaseRecorder(case, name, times, None)
    recorder.summary = _summary(case, sim, name)
    recorder.summary.pop("config")
    return PreparedRun(cfg, None, case, sim, name, t_end, times, None, recorder, None, "", [])


def _restore(state: ckpt.Checkpoint, sim: Simulation, recorder: CaseRecorder,
             writer: SnapshotWriter | None, source: str) -> None:
    """Load a checkpoint into a rebuilt run; anything that does not fit is a clear error."""
    if "recorder" not in state.observers:
        raise ConfigurationError(f"{source} is not a checkpoint of a pysph-lite run: it holds "
                                 "no recorder state (records and summary)")
    try:
        sim.load_state_dict(state.simulation)
        recorder.load_state_dict(state.observers["recorder"])
        if writer is not None and "snapshots" in state.observers:
            writer.restore(state.observers["snapshots"])
    except ConfigurationError as exc:
        raise ConfigurationError(f"{source}: {exc}") from None
    except (ValueError, TypeError, KeyError, IndexError, AttributeError) as exc:
        raise ConfigurationError(f"{source} does not hold a state this configuration can "
                                 f"continue ({type(exc).__name__}: {exc})") from None


def execute(cfg: RunConfig, out: str | os.PathLike[str], *, progress: bool | str = False,
            step_observers: Sequence[Callable[[Simulation], Any]] = (),
            overwrite: bool = False) -> dict[str, Any]:
    """Run ``cfg`` with its results in ``out``; returns the summary (also ``summary.json``).

    Everything is checked first (:func:`prepare`): a directory holding another
    run's files is refused unless ``overwrite``. ``step_observers`` are extra
    step observers, called after the snapshot writer's and the checkpointer's.
    """
    return prepare(cfg, out, overwrite=overwrite).execute(progress=progress,
                                                          step_observers=step_observers)


def read_checkpoint(out: str | os.PathLike[str]) -> tuple[RunConfig, ckpt.Checkpoint]:
    """The configuration and checkpoint of the run in ``out``, both checked."""
    out = Path(out)
    if not out.is_dir():
        raise ConfigurationError(f"no run directory {str(out)!r}")
    path = out / ckpt.CHECKPOINT_NAME
    state = ckpt.read(path)
    text = state.meta.get("config")
    if not isinstance(text, str):
        raise ConfigurationError(f"{str(path)!r} is not a checkpoint of a pysph-lite run: its "
                                 "metadata hold no configuration")
    return cfgmod.loads(text, source=f"the configuration in {path}"), state


def prepare_resume(out: str | os.PathLike[str], t_end: float | None = None) -> PreparedRun:
    """:func:`prepare` for continuing the run in ``out`` from its checkpoint; with ``t_end``
    (s), to that time instead of the configuration's end time (:func:`resume`)."""
    cfg, state = read_checkpoint(out)
    if t_end is None:
        return prepare(cfg, out, state=state)
    t_end = cfgmod.positive_time("the end time to continue to", t_end)
    case = cfg.make_case()
    before = cfg.t_end if cfg.t_end is not None else case.default_t_end
    data = cfgmod.tomllib.loads(state.meta["config"])
    data["run"]["t_end"] = float(t_end)
    if cfg.report_times is not None:
        # the run's report times, then the case's own beyond its former end
        data["run"]["report_times"] = [
            *(t for t in cfg.report_times if t <= t_end),
            *(t for t in report_times(case, t_end) if t > before)]
    text = cfgmod.dumps(data)
    run = prepare(cfgmod.loads(text, source=f"the configuration of {str(out)!r} continued "
                                            f"to t = {t_end:g} s"),
                  out, state=state, case=case, config_text=text)
    if run.sim.t >= t_end:
        raise ConfigurationError(
            f"cannot continue the run in {str(out)!r} to t = {t_end:g} s: its checkpoint is "
            f"at t = {run.sim.t:g} s already; give a later end time")
    return run


def resume(out: str | os.PathLike[str], *, t_end: float | None = None, progress: bool | str = False,
           step_observers: Sequence[Callable[[Simulation], Any]] = ()) -> dict[str, Any]:
    """Continue the run in ``out`` from its checkpoint, with the configuration stored there.

    The final state is bit for bit the one the run would have reached
    uninterrupted; summary, profiles, snapshots and the ParaView index are
    carried on from the checkpoint. A run whose checkpoint was written at its
    end is left as it is (nothing is rewritten), unless ``t_end`` (s) continues it:
    to that time instead of the configuration's end, which ``config.resolved.toml``
    and later checkpoints then record, with the case's report times beyond the former
    end (a shedding that has not settled by the end of a long run, say). The state
    at ``t_end`` is bit for bit that of a run configured to end there.
    """
    return prepare_resume(out, t_end).execute(progress=progress,
                                              step_observers=step_observers)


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


__all__ = ["CONFIG_NAME", "CaseRecorder", "PreparedRun", "execute", "prepare", "prepare_resume",
           "read_checkpoint", "resume"]
