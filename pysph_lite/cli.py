"""The ``pysph-lite`` command line.

    pysph-lite run CASE [--preset P] [--t-end T] [--dt DT] [--out DIR] [--ny N] [--nx N]
                        [--set KEY=VALUE ...] [--quiet]
    pysph-lite plugins
    pysph-lite convergence CASE --levels N [--preset P] [--t-end T] [--out DIR] [--resume]
    pysph-lite validate [--quick]
"""

from __future__ import annotations

import argparse
import ast
import logging
import sys
from collections.abc import Sequence
from typing import Any

import attrs

from . import registry
from .errors import ConfigurationError, SimulationDiverged


def _parse_value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def _case_from_args(args: argparse.Namespace):
    cls = registry.get("cases", args.case)
    fields = attrs.fields_dict(cls)
    params: dict[str, Any] = {}
    for item in args.set or []:
        if "=" not in item:
            raise ConfigurationError(f"--set expects KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        params[key.strip()] = _parse_value(value.strip())
    for key in ("preset", "ny", "nx", "dt"):
        value = getattr(args, key)
        if value is not None:
            params[key] = value
    unknown = sorted(set(params) - set(fields))
    if unknown:
        raise ConfigurationError(
            f"case {args.case!r} has no parameter(s) {', '.join(unknown)}; "
            f"its parameters are: {', '.join(fields)}"
        )
    return cls(**params)


def cmd_run(args: argparse.Namespace) -> int:
    from .runner import error_table, run_case

    case = _case_from_args(args)
    out = args.out or f"{args.case}-{case.preset}"
    progress = not args.quiet and sys.stderr.isatty()
    if not args.quiet:
        print(f"pysph-lite: running {args.case} (preset {case.preset!r}) -> {out}/", flush=True)
    try:
        summary = run_case(case, t_end=args.t_end, out=out, progress=progress)
    except SimulationDiverged as exc:
        print(f"pysph-lite: the run diverged: {exc}", file=sys.stderr)
        print(f"pysph-lite: results up to then are in {out}/", file=sys.stderr)
        return 3
    print(f"{summary['case']} / {summary['preset']}: {summary['n_fluid']} fluid + "
          f"{summary['n_wall']} virtual particles, {summary['steps']} steps "
          f"(dt = {summary['dt']:.4g} s), {summary['wall_time_s']:.2f} s wall time, "
          f"{summary['fluid_particle_steps_per_s']:.3g} fluid particle-steps/s")
    print(f"errors relative to the velocity scale:\n{error_table(summary)}")
    print(f"wrote {out}/summary.json, {out}/profiles.csv, {out}/{summary['case']}.png")
    return 0


def plugins_table() -> str:
    """Every registry group with name, class and distribution."""
    lines = []
    for group in registry.GROUPS:
        entries = registry.entries(group)
        lines.append(f"[{registry.PREFIX}{group}]")
        if not entries:
            lines.append("  (none)")
        width = max((len(e.name) for e in entries), default=0)
        cwidth = max((len(e.value) for e in entries), default=0)
        for e in entries:
            lines.append(f"  {e.name:<{width}}  {e.value:<{cwidth}}  ({e.distribution})")
    return "\n".join(lines)


def cmd_plugins(args: argparse.Namespace) -> int:
    print(plugins_table())
    return 0


def cmd_convergence(args: argparse.Namespace) -> int:
    from .convergence import ConvergenceStudy, convergence_table

    case = _case_from_args(args)
    out = args.out or f"{args.case}-{case.preset}-convergence"
    study = ConvergenceStudy(case, args.levels, args.t_end, resume=args.resume)
    log = None if args.quiet else (lambda msg: print(f"pysph-lite: {msg}", flush=True))
    if log:
        log(f"convergence of {args.case} (preset {case.preset!r}), {args.levels} levels -> {out}/")
    try:
        result = study.run(out=out, log=log)
    except SimulationDiverged as exc:
        print(f"pysph-lite: a run diverged: {exc}", file=sys.stderr)
        return 3
    print("errors relative to the velocity scale; order = log2(e_coarse / e_fine):")
    print(convergence_table(result))
    print(f"wrote {out}/convergence.json, {out}/convergence.png")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from .validation import validate, validation_table

    log = (lambda msg: print(f"pysph-lite: {msg}", flush=True)) if args.verbose_runs else None
    rows = validate(quick=args.quick, log=log)
    if not rows:
        print("no registered case declares validation runs")
        return 0
    print(validation_table(rows))
    failed = [r for r in rows if not r["passed"]]
    print(f"{len(rows) - len(failed)} of {len(rows)} checks passed")
    return 1 if failed else 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pysph-lite", description=__doc__.split("\n\n")[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress messages")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a case and write summary.json, profiles.csv, a plot")
    run.add_argument("case", help="registered case name, e.g. poiseuille")
    run.add_argument("--preset", help="named configuration of the case (e.g. seed, default)")
    run.add_argument("--t-end", type=float, default=None,
                     help="end time in s (default: the case's)")
    run.add_argument("--dt", type=float, default=None, help="fixed time step in s")
    run.add_argument("--out", default=None, help="output directory (default: CASE-PRESET)")
    run.add_argument("--ny", type=int, default=None, help="particles across the channel")
    run.add_argument("--nx", type=int, default=None, help="particles along the channel")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="set any case parameter (repeatable)")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    run.set_defaults(func=cmd_run)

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
    conv.add_argument("--set", action="append", metavar="KEY=VALUE",
                      help="set any case parameter (repeatable)")
    conv.add_argument("--resume", action="store_true",
                      help="reuse levels already completed in the output directory")
    conv.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    conv.set_defaults(func=cmd_convergence, dt=None)

    val = sub.add_parser("validate", help="run every case with an exact solution against "
                                          "its tolerances; exit 1 if any fails")
    val.add_argument("--quick", action="store_true", help="only the quick runs (seconds)")
    val.add_argument("--verbose-runs", action="store_true", help="print each run as it ends")
    val.set_defaults(func=cmd_validate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except ConfigurationError as exc:
        print(f"pysph-lite: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
