"""The ``pysph-lite`` command line.

Usage::

    pysph-lite run CASE|CONFIG.toml [--preset P] [--t-end T] [--dt DT] [--out DIR] [--ny N]
                        [--nx N] [--re RE] [--solid-fraction PHI] [--set KEY=VALUE ...]
                        [--quiet] [--allow-unstable-dt]
                        [--snapshot-every N] [--snapshot-times T,...] [--fields F,...]
                        [--formats npz,vtk] [--checkpoint-every N] [--checkpoint-interval S]
                        [--overwrite]
    pysph-lite resume DIR [--quiet]
    pysph-lite plot DIR [--field vx] [--time T] [--out FILE.png]
    pysph-lite plugins
    pysph-lite convergence CASE --levels N [--preset P] [--t-end T] [--out DIR] [--resume]
                        [--overwrite] [--workers N | --scheduler ADDRESS]
    pysph-lite validate [--quick] [--workers N | --scheduler ADDRESS]
    pysph-lite sweep FILE.toml [--workers N | --scheduler ADDRESS] [--out DIR] [--overwrite]
                        [--list]

``--workers N`` runs the runs of ``convergence``, ``validate`` and ``sweep`` on a
local Dask cluster of N worker processes, ``--scheduler ADDRESS`` on an existing
Dask cluster (``pip install "pysph-lite[distributed]"``); without either they run
one after the other in this process.

Exit status: 0 done, 1 a check failed (``validate``), some runs of a sweep did not
complete, or a worker died, 2 bad input (nothing was written), 3 the run diverged, 4 a
result could not be written (disk full, permissions), 130 interrupted (Ctrl-C, SIGTERM).
An error in the code itself ends ``run`` and ``resume`` with status 1 and its traceback,
``summary.json`` saying ``failed``.
"""

from __future__ import annotations

import argparse
import ast
import atexit
import logging
import os
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import attrs

from . import config, registry, rundir
from .config import RunConfig
from .driver import CONFIG_NAME
from .errors import ConfigurationError, OutputError, SimulationDiverged
from .runner import error_table


def _parse_value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def _is_config(target: str) -> bool:
    """A configuration file: ends in .toml, or is a file that is not named like a case.

    A registered case name always means the case, even if a file of that name
    happens to be in the working directory (``./couette`` reads the file).
    """
    if target.endswith(".toml"):
        return True
    if target in registry.names("cases"):
        return False
    return Path(target).is_file()


def _time(option: str, value: float | None) -> float | None:
    return None if value is None else config.positive_time(option, value)


def _float_list(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigurationError(f"expected comma-separated times in s, got {text!r}") from None


def _names_list(text: str) -> list[str]:
    return [v.strip() for v in text.split(",") if v.strip()]


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """The run configuration: the TOML file or case named by ``args.target``, with the
    command-line options applied on top."""
    if _is_config(args.target):
        cfg = config.load(args.target)
    else:
        registry.get("cases", args.target)
        cfg = RunConfig(case=args.target)
    params, simulation, components = _settings(args, cfg.case, cfg)
    changes: dict[str, Any] = {"parameters": params, "simulation": simulation,
                               "components": components}
    if args.preset is not None:
        changes["preset"] = args.preset
    if _time("--t-end", args.t_end) is not None:
        changes["t_end"] = args.t_end
    if args.allow_unstable_dt:
        changes["simulation"] = {**simulation, "allow_unstable_dt": True}
    if args.no_plot:
        changes["plot"] = False
    snap: dict[str, Any] = {}
    if args.snapshot_every is not None:
        snap["every"] = args.snapshot_every
    if args.snapshot_times is not None:
        snap["times"] = _float_list(args.snapshot_times)
    if args.fields is not None:
        snap["fields"] = _names_list(args.fields)
    if args.formats is not None:
        snap["formats"] = _names_list(args.formats)
    if snap:
        base = cfg.snapshots.to_dict() if cfg.snapshots is not None else {}
        changes["snapshots"] = config.SnapshotSpec.parse({**base, **snap})
    ck: dict[str, Any] = {}
    if args.checkpoint_every is not None:
        ck["every_steps"] = args.checkpoint_every
    if args.checkpoint_interval is not None:
        ck["every_seconds"] = args.checkpoint_interval
    if ck:
        base = cfg.checkpoint.to_dict() if cfg.checkpoint is not None else {}
        changes["checkpoint"] = config.CheckpointSpec.parse({**base, **ck})
    return attrs.evolve(cfg, **changes)


def _report(summary: dict[str, Any], out: str, plot: bool) -> None:
    dt = "" if summary.get("dt") is None else f" (dt = {summary['dt']:.4g} s)"
    rate = summary.get("fluid_particle_steps_per_s")
    speed = "" if rate is None else f", {rate:.3g} fluid particle-steps/s"
    print(f"{summary['case']} / {summary['preset']}: {summary['n_fluid']} fluid + "
          f"{summary['n_wall']} virtual particles, {summary['steps']} steps{dt}, "
          f"{summary['wall_time_s']:.2f} s wall time{speed}, {_backend(summary)}")
    from .pipeline.compiling import watch

    if watch().seconds > 0.5:
        # The process's total: most of it before the run's clock starts (when the simulation
        # is built), so it can exceed the run's wall time above.
        print(f"(compiling the loops took {watch().seconds:.1f} s of this process, once: later "
              "runs load them from the cache)")
    print(f"errors relative to the velocity scale:\n{error_table(summary)}")
    png = Path(out) / f"{summary['case']}.png"
    figure = f", {png}" if plot and png.exists() else ""
    print(f"wrote {Path(out) / 'summary.json'}, {Path(out) / 'profiles.csv'}{figure}")
    extra = [str(Path(out) / CONFIG_NAME)]
    if (Path(out) / "forces.csv").exists():
        extra.append(str(Path(out) / "forces.csv"))
    if summary.get("snapshots"):
        extra.append(f"{summary['snapshots']} snapshots in {Path(out) / 'snapshots'}/")
    if summary.get("checkpoints") is not None:
        spent = summary.get("checkpoint_time_s") or 0.0
        extra.append(f"{Path(out) / 'checkpoint.npz'} ({summary['checkpoints']} checkpoints, "
                     f"{spent:.2f} s)")
    print("also " + ", ".join(extra))


def _backend(summary: dict[str, Any]) -> str:
    """How the run ran, for the one-line summary."""
    backend = summary.get("backend")
    fallbacks = summary.get("fallbacks") or []
    if backend == "numba":
        return "compiled (numba)"
    if backend == "python":
        return "uncompiled (backend python)"
    return f"compiled, except {len(fallbacks)} uncompiled: " + "; ".join(fallbacks)


def _guarded(run: Any, out: str, plot: bool = True) -> int:
    try:
        summary = run()
    except SimulationDiverged as exc:
        print(f"pysph-lite: the run diverged: {exc}", file=sys.stderr)
        if exc.snapshot:
            print(f"pysph-lite: the state then is in {', '.join(exc.snapshot)}", file=sys.stderr)
        print(f"pysph-lite: results up to then are in {out}/", file=sys.stderr)
        return 3
    except OutputError as exc:
        summary = Path(out) / "summary.json"
        said = (f"{summary} says 'failed'" if exc.summary_written
                else f"{summary} could not be updated either")
        print(f"pysph-lite: error: {exc}; the run stopped ({said}). Files written before are "
              f"kept; continue with 'pysph-lite resume {out}' if the run writes checkpoints",
              file=sys.stderr)
        return 4
    except KeyboardInterrupt:
        print(f"\npysph-lite: interrupted; results up to then are in {out}/ (continue with "
              f"'pysph-lite resume {out}' if the run writes checkpoints)", file=sys.stderr)
        return 130
    except ConfigurationError:
        raise
    except Exception as exc:
        # an error in the code: its traceback follows, for a report
        print(f"pysph-lite: the run stopped on an error ({type(exc).__name__}: {exc}; "
              f"traceback below). {Path(out) / 'summary.json'} says 'failed'; files written "
              f"before are kept, and 'pysph-lite resume {out}' continues from the last "
              "checkpoint if the run writes them", file=sys.stderr)
        raise
    _report(summary, out, plot)
    return 0


def _progress_style(quiet: bool) -> bool | str:
    """A bar on a terminal, a line a minute when standard error goes to a file."""
    if quiet:
        return False
    return "bar" if sys.stderr.isatty() else "lines"


def cmd_run(args: argparse.Namespace) -> int:
    from .driver import prepare

    cfg = config_from_args(args)
    case = cfg.make_case()
    if args.out is not None:
        out, option = args.out, "--out"
    elif cfg.directory is not None:
        out, option = cfg.directory, "[output] directory"
    else:
        out, option = f"{cfg.case}-{case.preset}", "the output directory"
    rundir.check_target(out, option)
    run = prepare(cfg, out, overwrite=args.overwrite, option=option, case=case)
    progress = _progress_style(args.quiet)
    if not args.quiet:
        print(f"pysph-lite: running {cfg.case} (preset {case.preset!r}) -> {out}/", flush=True)
    return _guarded(lambda: run.execute(progress=progress), out, cfg.plot)


def cmd_resume(args: argparse.Namespace) -> int:
    from .driver import prepare_resume

    run = prepare_resume(args.directory, args.t_end)
    progress = _progress_style(args.quiet)
    if not args.quiet:
        what = "already complete" if run.already_complete else "resuming"
        print(f"pysph-lite: {what} {args.directory}/", flush=True)
    return _guarded(lambda: run.execute(progress=progress), args.directory, run.cfg.plot)


def cmd_plot(args: argparse.Namespace) -> int:
    from .plot import plot_snapshot

    try:
        path = plot_snapshot(args.directory, field=args.field, time=args.time, out=args.out)
    except OutputError as exc:
        print(f"pysph-lite: error: {exc}", file=sys.stderr)
        return 4
    print(f"wrote {path}")
    return 0


def plugins_table() -> str:
    """Every registry group with name, class, distribution and how each component runs.

    ``runs:`` says where a component's work happens: ``compiled`` (in the
    generated, compiled loops), ``numpy`` (whole-array numpy, between the
    loops) or ``python hooks`` (a boundary whose hooks are plain Python).
    Entry points that give no component (a plugin that failed to load, or
    loads something else) or that another distribution's entry point of the
    same name shadows get a row too, with the reason.
    """
    import numba

    lines = [f"compiled by numba {numba.__version__}; loops cached in "
             f"{pipeline_cache_dir()}"]
    for group in registry.GROUPS:
        entries = registry.entries(group)
        problems = registry.problems(group)
        rows = [(e.name, e.value, e.distribution) for e in entries]
        rows += [(p.name, p.value, p.distribution) for p in problems]
        lines.append(f"[{registry.PREFIX}{group}]")
        if not rows:
            lines.append("  (none)")
        width = max((len(r[0]) for r in rows), default=0)
        cwidth = max((len(r[1]) for r in rows), default=0)
        dwidth = max((len(r[2]) for r in rows), default=0) + 2
        for e in entries:
            how = getattr(e.cls, "execution", None)
            status = how() if callable(how) else None
            tail = "" if status is None else f"  runs: {status}"
            lines.append(f"  {e.name:<{width}}  {e.value:<{cwidth}}  "
                         f"{'(' + e.distribution + ')':<{dwidth}}{tail}")
        for p in problems:
            lines.append(f"  {p.name:<{width}}  {p.value:<{cwidth}}  "
                         f"{'(' + p.distribution + ')':<{dwidth}}  {p.kind.upper()}: {p.reason}")
    return "\n".join(lines)


def pipeline_cache_dir() -> str:
    """Where the compiled loops are cached."""
    from .pipeline import codegen

    return str(codegen.cache_dir())


def cmd_plugins(args: argparse.Namespace) -> int:
    print(plugins_table())
    return 0


def _settings(args: argparse.Namespace, case: str, base: RunConfig | None = None
              ) -> tuple[dict[str, Any], dict[str, Any], dict[str, dict[str, Any]]]:
    """``(case parameters, [simulation] settings, [components])`` of ``base`` (if given)
    with ``--set KEY=VALUE`` and the parameter options (``--ny``, ``--nx``, ``--nz``,
    ``--dim``, ``--dt``) applied.

    ``--set`` addresses the whole configuration: a case parameter by its name, a
    Simulation setting (``backend``, ``cfl``, ...) or a component by its kind
    (``viscosity=morris``: the component's registered name), case parameters first.
    """
    params = dict(base.parameters) if base is not None else {}
    simulation = dict(base.simulation) if base is not None else {}
    components = {k: dict(v) for k, v in base.components.items()} if base is not None else {}
    fields = attrs.fields_dict(registry.get("cases", case))
    for item in args.set or []:
        if "=" not in item:
            raise ConfigurationError(f"--set expects KEY=VALUE, got {item!r}")
        key, value = (part.strip() for part in item.split("=", 1))
        parsed = _parse_value(value)
        if key in fields or (key not in config.SIMULATION_KEYS and key not in config.COMPONENTS):
            params[key] = parsed  # unknown keys are refused by the case, with a hint
        elif key in config.SIMULATION_KEYS:
            simulation[key] = parsed
        else:
            components[key] = {"name": parsed}
    for key in ("ny", "nx", "nz", "dim", "dt", "re", "solid_fraction", "benchmark"):
        value = getattr(args, key, None)
        if value is not None:
            params[key] = value
    return params, simulation, components


def _case_from_args(args: argparse.Namespace) -> tuple[Any, dict[str, Any],
                                                      dict[str, dict[str, Any]]]:
    """The case named by ``args.case`` with ``--preset`` and the parameter options applied
    (validated like a configuration file's ``[case]`` table), and the Simulation settings
    and components ``--set`` gives."""
    changes: dict[str, Any] = {}
    if args.preset is not None:
        changes["preset"] = args.preset
    params, simulation, components = _settings(args, args.case)
    case = RunConfig(case=args.case, parameters=params, **changes).make_case()
    return case, simulation, components


def _say(quiet: bool) -> Any:
    """The progress printer of a command (None when quiet)."""
    return None if quiet else (lambda msg: print(f"pysph-lite: {msg}", flush=True))


def _runner(args: argparse.Namespace) -> Any:
    """The executor ``--workers``/``--scheduler`` ask for (:func:`pysph_lite.batch.executor`);
    entering it starts or joins the cluster."""
    from . import batch

    return batch.executor(workers=args.workers, scheduler=args.scheduler)


def _announce(runner: Any, say: Any) -> None:
    from .batch import DaskExecutor

    if say is not None and isinstance(runner, DaskExecutor):
        say(f"running on {runner.describe()}")


def cmd_convergence(args: argparse.Namespace) -> int:
    from .convergence import ConvergenceStudy, convergence_table
    from .errors import RunFailed

    case, simulation, components = _case_from_args(args)
    _time("--t-end", args.t_end)
    out = args.out if args.out is not None else f"{args.case}-{case.preset}-convergence"
    rundir.check_target(out, "--out")
    study = ConvergenceStudy(case, args.levels, args.t_end, resume=args.resume,
                             simulation=simulation, components=components)
    study.check(out, overwrite=args.overwrite)
    log = _say(args.quiet)
    runner = _runner(args)
    try:
        with runner:
            if log:
                log(f"convergence of {args.case} (preset {case.preset!r}), {args.levels} "
                    f"levels -> {out}/")
            _announce(runner, log)
            result = study.run(out=out, log=log, overwrite=args.overwrite, checked=True,
                               executor=runner)
    except RunFailed as exc:
        failed = exc.result
        if failed.reason == "diverged":
            print(f"pysph-lite: a run diverged: {failed.id}: {failed.message}", file=sys.stderr)
            return 3
        if failed.reason == "configuration":
            raise ConfigurationError(f"{failed.id}: {failed.message}") from None
        print(f"pysph-lite: error: {failed.id}: {failed.message}; the study stopped (levels "
              "completed before are kept; continue with --resume)", file=sys.stderr)
        return 4 if failed.reason == "output" else 1
    except OutputError as exc:
        print(f"pysph-lite: error: {exc}; the study stopped (levels completed before are kept; "
              "continue with --resume)", file=sys.stderr)
        return 4
    except KeyboardInterrupt:
        print(f"\npysph-lite: interrupted; completed levels are in {out}/ (continue with "
              "--resume)", file=sys.stderr)
        return 130
    print("errors relative to the velocity scale; order = log2(e_coarse / e_fine):")
    print(convergence_table(result))
    print(f"wrote {Path(out) / 'convergence.json'}, {Path(out) / 'convergence.png'}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from .validation import validate, validation_table

    log = (lambda msg: print(f"pysph-lite: {msg}", flush=True)) if args.verbose_runs else None
    runner = _runner(args)
    try:
        with runner:
            _announce(runner, _say(False))
            rows = validate(quick=args.quick, log=log, executor=runner)
    except KeyboardInterrupt:
        print("\npysph-lite: interrupted", file=sys.stderr)
        return 130
    if not rows:
        print("no registered case declares validation runs")
        return 0
    print(validation_table(rows))
    shown = set()
    for r in rows:
        why = (r["case"], r["preset"], r["t_end"], r.get("message"))
        if r.get("status", "completed") != "completed" and why not in shown:
            shown.add(why)
            print(f"{r['case']} / {r['preset']} to t = {r['t_end']:g} s {r['status']}: "
                  f"{r.get('message')}")
    failed = [r for r in rows if not r["passed"]]
    print(f"{len(rows) - len(failed)} of {len(rows)} checks passed")
    return 1 if failed else 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep as sw
    from .batch import SerialExecutor

    spec = sw.load(args.file)
    if args.out is not None:
        out, option = args.out, "--out"
    elif spec.directory is not None:
        out, option = spec.directory, "[output] directory"
    else:
        out, option = Path(args.file).stem, "the output directory"
    runner = _runner(args)  # the options are checked even when nothing is left to run
    planned = sw.plan(spec, out, overwrite=args.overwrite, option=option)
    say = _say(args.quiet)
    how = "zipped" if spec.zip else "product of"
    header = (f"sweep of {len(planned)} runs ({how} {', '.join(spec.keys)}) -> {out}/: "
              f"{sw.describe(planned)}")
    if args.list:
        print(header)
        print(sw.listing(spec, planned))
        return 0
    if not any(p.runs for p in planned):
        runner = SerialExecutor()  # nothing to run: no cluster to start or join
    total = len(planned)

    def progress(result: Any, done: int, count: int) -> None:
        if say is None:
            return
        s = result.summary or {}
        if result.ok:
            what = "completed" + (" (resumed from its checkpoint)"
                                  if result.action == "resumed" else "")
            steps = f", {s['steps']} steps" if isinstance(s.get("steps"), int) else ""
            say(f"[{done}/{count}] {result.id}: {what}{steps}, {result.wall_time_s:.1f} s")
        else:
            say(f"[{done}/{count}] {result.id}: {result.status}: {result.message}")

    try:
        with runner:
            if say:
                say(header)
            _announce(runner, say)
            outcome = sw.execute(spec, out, planned, runner, overwrite=args.overwrite,
                                 on_result=progress)
    except KeyboardInterrupt:
        print(f"\npysph-lite: interrupted; finished runs are in {out}/runs/ and "
              f"{Path(out) / sw.TABLE}; the same command continues the sweep", file=sys.stderr)
        return 130
    counts = {st: outcome.count(st) for st in ("completed", "diverged", "failed",
                                                "interrupted", "pending")}
    shown = ", ".join(f"{n} {st}" for st, n in counts.items() if n)
    print(f"pysph-lite: {shown} of {total} runs; wrote {Path(out) / sw.TABLE}")
    return 0 if counts["completed"] == total else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pysph-lite", description=__doc__.split("\n\n")[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress messages")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a case and write summary.json, profiles.csv, a plot")
    run.add_argument("target", metavar="CASE|CONFIG.toml",
                     help="registered case name (e.g. poiseuille) or a configuration file")
    run.add_argument("--preset", help="named configuration of the case (e.g. seed, default)")
    run.add_argument("--t-end", type=float, default=None,
                     help="end time in s (default: the case's)")
    run.add_argument("--dt", type=float, default=None, help="fixed time step in s")
    run.add_argument("--out", default=None, help="output directory (default: CASE-PRESET)")
    run.add_argument("--ny", type=int, default=None, help="particles across the channel")
    run.add_argument("--nx", type=int, default=None, help="particles along the channel")
    run.add_argument("--nz", type=int, default=None, help="particles along z (3-D channel)")
    run.add_argument("--dim", type=int, default=None, help="2 or 3 (channel cases)")
    run.add_argument("--re", type=int, default=None, help="Reynolds number (cavity: 100 or 1000)")
    run.add_argument("--benchmark", default=None, metavar="2D-1|2D-2",
                     help="dfg: the Schäfer & Turek (1996) benchmark")
    run.add_argument("--solid-fraction", type=float, default=None, dest="solid_fraction",
                     metavar="PHI", help="solid area fraction (cylinder_array)")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="set a case parameter, a Simulation setting (e.g. backend=python) "
                          "or a component by kind (e.g. viscosity=morris); repeatable")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    run.add_argument("--allow-unstable-dt", action="store_true",
                     help="accept a --dt above the stability limits (with a warning)")
    run.add_argument("--no-plot", action="store_true", help="do not draw the case's figure")
    run.add_argument("--overwrite", action="store_true",
                     help="replace the files of another run in the output directory")
    snaps = run.add_argument_group("snapshots (ParaView .vtu/.pvd and numpy .npz)")
    snaps.add_argument("--snapshot-every", type=int, metavar="N",
                       help="write a snapshot every N steps")
    snaps.add_argument("--snapshot-times", metavar="T,...",
                       help="write snapshots at these times (s)")
    snaps.add_argument("--fields", metavar="F,...", help="fields to write (v, rho, p, m)")
    snaps.add_argument("--formats", metavar="npz,vtk", help="snapshot formats")
    ckpts = run.add_argument_group("checkpoints (continue with 'pysph-lite resume DIR')")
    ckpts.add_argument("--checkpoint-every", type=int, metavar="N",
                       help="write a checkpoint every N steps")
    ckpts.add_argument("--checkpoint-interval", type=float, metavar="S",
                       help="write a checkpoint every S seconds of wall time")
    run.set_defaults(func=cmd_run)

    res = sub.add_parser("resume", help="continue a run from the checkpoint in its directory")
    res.add_argument("directory", metavar="DIR", help="output directory of the run")
    res.add_argument("--t-end", type=float, metavar="T",
                     help="continue to T seconds instead of the run's end time (a completed "
                          "run too; the case's report times follow the former end)")
    res.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    res.set_defaults(func=cmd_resume)

    plo = sub.add_parser("plot", help="draw the particles of a snapshot coloured by a field")
    plo.add_argument("directory", metavar="DIR", help="output directory of a run")
    plo.add_argument("--field", default="vx",
                     help="v, vx, vy, vz, speed, rho, p or m (default: vx)")
    plo.add_argument("--time", type=float, default=None,
                     help="time in s (default: the last snapshot; the nearest one is drawn)")
    plo.add_argument("--out", default=None, help="PNG file (default: DIR/plot-FIELD-tT.png)")
    plo.set_defaults(func=cmd_plot)

    plug = sub.add_parser("plugins", help="list registered components by group")
    plug.set_defaults(func=cmd_plugins)

    conv = sub.add_parser("convergence",
                          help="run a case at successively halved spacings (h/Δ fixed)")
    conv.add_argument("case", help="registered case name, e.g. poiseuille")
    conv.add_argument("--levels", type=int, required=True, help="number of spacings (>= 2)")
    conv.add_argument("--preset", help="named configuration of the case")
    conv.add_argument("--t-end", type=float, default=None, help="end time in s")
    conv.add_argument("--out", default=None,
                      help="output directory (default: CASE-PRESET-convergence)")
    conv.add_argument("--ny", type=int, default=None, help="particles across, coarsest level")
    conv.add_argument("--nx", type=int, default=None, help="particles along, coarsest level")
    conv.add_argument("--nz", type=int, default=None, help="particles along z, coarsest level")
    conv.add_argument("--dim", type=int, default=None, help="2 or 3 (channel cases)")
    conv.add_argument("--set", action="append", metavar="KEY=VALUE",
                      help="set a case parameter, a Simulation setting (e.g. backend=python) "
                          "or a component by kind (e.g. viscosity=morris); repeatable")
    conv.add_argument("--resume", action="store_true",
                      help="reuse levels already completed in the output directory")
    conv.add_argument("--overwrite", action="store_true",
                      help="replace the files of another study in the output directory")
    conv.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    _cluster_options(conv, "levels")
    conv.set_defaults(func=cmd_convergence, dt=None)

    val = sub.add_parser("validate", help="run every case with an exact solution against "
                                          "its tolerances; exit 1 if any fails")
    val.add_argument("--quick", action="store_true", help="only the quick runs (seconds)")
    val.add_argument("--verbose-runs", action="store_true", help="print each run as it ends")
    _cluster_options(val, "runs")
    val.set_defaults(func=cmd_validate)

    swe = sub.add_parser("sweep", help="run a configuration at every combination of the "
                                       "values its [sweep] table lists")
    swe.add_argument("file", metavar="FILE.toml",
                     help="a run configuration with a [sweep] table of dotted keys and lists "
                          "of values")
    swe.add_argument("--out", default=None,
                     help="output directory (default: [output] directory, else the file's "
                          "name without .toml); runs go to DIR/runs/<id>/")
    swe.add_argument("--overwrite", action="store_true",
                     help="run the whole sweep afresh, replacing an earlier sweep's files in "
                          "the output directory")
    swe.add_argument("--list", action="store_true",
                     help="list the runs and what this call would do with each; run nothing")
    swe.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    _cluster_options(swe, "runs")
    swe.set_defaults(func=cmd_sweep)
    return parser


def _cluster_options(parser: argparse.ArgumentParser, what: str) -> None:
    group = parser.add_argument_group(
        "Dask (pip install \"pysph-lite[distributed]\"); without these the "
        f"{what} run one after the other in this process").add_mutually_exclusive_group()
    group.add_argument("--workers", type=int, metavar="N", default=None,
                       help=f"run the {what} on a local Dask cluster of N worker processes")
    group.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help=f"run the {what} on the Dask cluster whose scheduler is at ADDRESS "
                            "(tcp://host:8786, or a scheduler file)")


class _StderrHandler(logging.StreamHandler):
    """A handler writing to whatever ``sys.stderr`` is when a record comes (it may have been
    replaced since the handler was made: by a test's capture, or in a process of an MPI job
    other than the first)."""

    @property  # type: ignore[override]
    def stream(self) -> Any:
        return sys.stderr

    @stream.setter
    def stream(self, value: Any) -> None:
        pass


def _quiet_unless_first_process() -> None:
    """Under ``mpiexec`` every process runs the command; only process 0 prints (the others
    report only an error of their own, see :func:`pysph_lite.parallel.report`)."""
    from . import parallel

    if parallel.launched_size() <= 1:
        return
    world = parallel.world()
    if world is not None and not world.root:
        sink = open(os.devnull, "w")  # noqa: SIM115 - for the life of the process
        sys.stdout = sink
        sys.stderr = sink
        logging.getLogger().setLevel(logging.ERROR)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "quiet", False):
        # Say when the loops are compiled (the first run of a set of components).
        notes = logging.getLogger("pysph_lite.compile")
        if not notes.handlers:
            handler = _StderrHandler()
            handler.setFormatter(logging.Formatter("pysph-lite: %(message)s"))
            notes.addHandler(handler)
        notes.setLevel(logging.INFO)
        notes.propagate = False
        from .pipeline.compiling import watch

        watch()
    try:
        _quiet_unless_first_process()
        return int(args.func(args) or 0)
    except ConfigurationError as exc:
        print(f"pysph-lite: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (`pysph-lite plugins | head`): stop quietly, as cat does.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


def console() -> None:
    """The ``pysph-lite`` command: :func:`main`, then the exit without the interpreter's
    teardown.

    When a command has returned, its files are written, synced and renamed into place.
    What Python would still do is run the ``atexit`` handlers, which this does too (and
    flushes what they print), and then take every module apart and free every object,
    which for numba, LLVM and numpy takes a quarter of a second that nothing needs; that
    part is skipped. The exit is the normal one while another non-daemon thread runs,
    while MPI is loaded (it finalises at the very end of the teardown), and under a
    profiler or tracer (which write their results at the teardown).
    """
    code = main()
    others = [t for t in threading.enumerate()
              if t is not threading.main_thread() and not t.daemon and t.is_alive()]
    if (others or "mpi4py" in sys.modules or sys.getprofile() is not None
            or sys.gettrace() is not None):
        sys.exit(code)
    _flush()
    atexit._run_exitfuncs()  # what the normal exit would run (logging's flush among them)
    _flush()
    os._exit(code)


def _flush() -> None:
    """Flush Python's and C's standard streams; a reader that went away gets nothing more."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except BrokenPipeError:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, stream.fileno())
        except (OSError, ValueError):  # a stream closed or replaced by the command
            pass
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)  # what compiled code printed through C's stdio
    except (OSError, AttributeError):  # pragma: no cover - no C library to ask
        pass


if __name__ == "__main__":  # pragma: no cover - python -m pysph_lite.cli: the normal exit
    sys.exit(main())
