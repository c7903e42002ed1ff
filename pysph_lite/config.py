"""Run configurations: a TOML file that names a case and everything around its run.

A configuration names a registered case and preset, overrides the case's
parameters, and optionally replaces or re-parameterises components, changes
Simulation settings, and asks for snapshots and checkpoints::

    [case]
    name = "poiseuille"          # registered case (pysph-lite plugins)
    preset = "default"

    [case.parameters]            # any parameter of the case
    ny = 21
    nx = 11

    [components.viscosity]       # kernel, eos, density, viscosity, integrator
    name = "morris"              # registered name (default: the case's choice)
    eta = 0.01                   # that component's parameters

    [simulation]                 # Simulation settings, applied after the case builds
    check_every = 1
    density_band = [0.5, 2.0]    # false: no density check

    [run]
    t_end = 0.1                  # s (default: the case's)

    [output]
    plot = true
    [output.snapshots]
    every = 50                   # steps
    times = [0.05]               # s
    fields = ["v", "rho", "p"]
    formats = ["npz", "vtk"]     # default: both if meshio is installed, else npz

    [checkpoint]
    every_steps = 200
    every_seconds = 600.0

Every table and key is checked: an unknown key is refused with the closest
known one. Component and Simulation settings are applied *after* the case
has built its Simulation, so they win over the case's own choices.

:func:`resolve` turns a built run into the *fully resolved* configuration
(every parameter in force, every component with all its parameters, and the
versions of pysph_lite and the installed plugins), which the run driver
writes as ``config.resolved.toml``; running that file reproduces the run.
"""

from __future__ import annotations

import difflib
import importlib.metadata as md
import logging
import math
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from . import registry
from .errors import ConfigurationError
from .io import _SAFE_NAME, FIELDS, FORMATS, inside

log = logging.getLogger(__name__)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10
    import tomli as tomllib

#: Simulation fields a configuration does not set: the case lays out the particles and
#: the boundaries that own them.
EXCLUDED: dict[str, str] = {
    "particles": "the case lays out the particles",
    "boundaries": "the case builds the walls and periodic faces around its particles",
}


def _simulation_fields() -> tuple[dict[str, str], tuple[str, ...]]:
    """``(components, settings)`` from :class:`~pysph_lite.simulation.Simulation`'s fields.

    A field whose type is a component (a class declaring its registry ``group``) is a
    component kind, ``[components.<field>]``; every other init field, except
    :data:`EXCLUDED`, is a setting of ``[simulation]``.
    """
    import typing

    from .simulation import Simulation

    hints = typing.get_type_hints(Simulation)
    components: dict[str, str] = {}
    settings: list[str] = []
    for field in attrs.fields(Simulation):
        if not field.init or field.name in EXCLUDED:
            continue
        kind = hints.get(field.name)
        args = [a for a in typing.get_args(kind) if a is not type(None)] or [kind]
        group = next((getattr(a, "group", None) for a in args
                      if isinstance(a, type) and isinstance(getattr(a, "group", None), str)),
                     None)
        if group is not None:
            components[field.name] = group
        else:
            settings.append(field.name)
    return components, tuple(settings)


#: Component kinds a configuration may replace, with their registry groups (derived from
#: the Simulation's fields).
COMPONENTS: dict[str, str]
#: Simulation settings a configuration may change (derived from the Simulation's fields).
SIMULATION_KEYS: tuple[str, ...]
COMPONENTS, SIMULATION_KEYS = _simulation_fields()
TOP_KEYS = ("case", "components", "simulation", "run", "output", "checkpoint", "versions")
CASE_KEYS = ("name", "preset", "parameters")
RUN_KEYS = ("t_end", "report_times")
OUTPUT_KEYS = ("directory", "plot", "snapshots")
SNAPSHOT_KEYS = ("every", "times", "fields", "formats", "directory", "prefix", "initial")
CHECKPOINT_KEYS = ("every_steps", "every_seconds")


def _check_keys(where: str, given: Mapping[str, Any], allowed: Iterable[str]) -> None:
    """Refuse keys not in ``allowed``, suggesting the closest one (difflib)."""
    allowed = list(allowed)
    for key in given:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigurationError(
                f"{where}: unknown key {key!r}{hint}; allowed: {', '.join(allowed) or '(none)'}")


def _table(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigurationError(f"{where} must be a table, got {value!r}")
    return dict(value)


def _positive_number(where: str, value: Any, optional: bool = True) -> float | None:
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0:
        raise ConfigurationError(f"{where} must be a finite number > 0, got {value!r}")
    return float(value)


def positive_time(where: str, value: Any) -> float:
    """``value`` as a time in s, which must be finite and > 0 (``where`` names it)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0:
        raise ConfigurationError(f"{where} must be a finite time > 0 (s), got {value!r}")
    return float(value)


def _positive_int(where: str, value: Any) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigurationError(f"{where} must be an integer >= 1, got {value!r}")
    return value


def late_times(times: Sequence[float], t_end: float) -> str:
    """The times after ``t_end`` (s), described for a message (``"3 of the 10, 4.5 to 6 s"``;
    every one of them if they are few), or ``""`` if there are none."""
    late = [t for t in times if t > t_end * (1 + 1e-12)]
    if not late:
        return ""
    if len(late) <= 5:
        return f"{', '.join(f'{t:g}' for t in late)} s"
    return f"{len(late)} of the {len(times)}, {late[0]:g} to {late[-1]:g} s"


def _times(where: str, value: Any) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        raise ConfigurationError(f"{where} must be a list of times in s, got {value!r}")
    out = []
    for t in value:
        pos = _positive_number(f"{where} entries", t, optional=False)
        assert pos is not None
        out.append(pos)
    return tuple(sorted(set(out)))


def _names(where: str, value: Any, allowed: Iterable[str]) -> tuple[str, ...]:
    allowed = list(allowed)
    if isinstance(value, str) or not isinstance(value, (list, tuple)) \
            or not all(isinstance(v, str) for v in value):
        raise ConfigurationError(f"{where} must be a list of names from {', '.join(allowed)}, "
                                 f"got {value!r}")
    for v in value:
        if v not in allowed:
            close = difflib.get_close_matches(v, allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigurationError(f"{where}: unknown name {v!r}{hint}; allowed: "
                                     f"{', '.join(allowed)}")
    return tuple(dict.fromkeys(value))


def _bool(where: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigurationError(f"{where} must be true or false, got {value!r}")
    return value


def _plain_name(where: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigurationError(f"{where} must be a non-empty string, got {value!r}")
    return value


def _relative_path(where: str, value: Any) -> str:
    _plain_name(where, value)
    try:
        inside(".", value)
    except ConfigurationError as exc:
        raise ConfigurationError(f"{where}: {exc}") from None
    return value


def default_formats() -> tuple[str, ...]:
    """``("npz", "vtk")`` if meshio is installed, else ``("npz",)`` (with a warning)."""
    try:
        import meshio  # noqa: F401
    except ImportError:
        log.warning("meshio is not installed: snapshots are written as .npz only "
                    "(pip install 'pysph-lite[vtk]' for ParaView files)")
        return ("npz",)
    return ("npz", "vtk")


@attrs.frozen
class SnapshotSpec:
    """Snapshot settings (``[output.snapshots]``); see :class:`pysph_lite.io.SnapshotWriter`."""

    every: int | None = None
    times: tuple[float, ...] = ()
    fields: tuple[str, ...] = ("v", "rho", "p")
    formats: tuple[str, ...] = attrs.field(factory=lambda: default_formats())
    directory: str = "snapshots"
    prefix: str = "snap"
    initial: bool = True

    @classmethod
    def parse(cls, data: Any) -> SnapshotSpec:
        """From the ``[output.snapshots]`` table."""
        where = "[output.snapshots]"
        data = _table(where, data)
        _check_keys(where, data, SNAPSHOT_KEYS)
        kw: dict[str, Any] = {}
        if "every" in data:
            kw["every"] = _positive_int(f"{where} every", data["every"])
        if "times" in data:
            kw["times"] = _times(f"{where} times", data["times"])
        if "fields" in data:
            kw["fields"] = _names(f"{where} fields", data["fields"], FIELDS)
        if "formats" in data:
            kw["formats"] = _names(f"{where} formats", data["formats"], FORMATS)
            if not kw["formats"]:
                raise ConfigurationError(f"{where} formats must name at least one of "
                                         f"{', '.join(FORMATS)}")
        if "directory" in data:
            kw["directory"] = _relative_path(f"{where} directory", data["directory"])
        if "prefix" in data:
            prefix = data["prefix"]
            if not isinstance(prefix, str) or not _SAFE_NAME.match(prefix):
                raise ConfigurationError(
                    f"{where} prefix must be a plain file name (letters, digits, '_', '-', "
                    f"'.'), got {prefix!r}")
            kw["prefix"] = prefix
        if "initial" in data:
            kw["initial"] = _bool(f"{where} initial", data["initial"])
        return cls(**kw)

    def to_dict(self) -> dict[str, Any]:
        """TOML-ready table."""
        out: dict[str, Any] = {"fields": list(self.fields), "formats": list(self.formats),
                               "directory": self.directory, "prefix": self.prefix,
                               "initial": self.initial}
        if self.every is not None:
            out["every"] = self.every
        if self.times:
            out["times"] = list(self.times)
        return out


@attrs.frozen
class CheckpointSpec:
    """Checkpoint settings (``[checkpoint]``): every N steps and/or every T s of wall time."""

    every_steps: int | None = None
    every_seconds: float | None = None

    @classmethod
    def parse(cls, data: Any) -> CheckpointSpec:
        """From the ``[checkpoint]`` table."""
        data = _table("[checkpoint]", data)
        _check_keys("[checkpoint]", data, CHECKPOINT_KEYS)
        spec = cls(every_steps=_positive_int("[checkpoint] every_steps", data.get("every_steps")),
                   every_seconds=_positive_number("[checkpoint] every_seconds",
                                                  data.get("every_seconds")))
        if spec.every_steps is None and spec.every_seconds is None:
            raise ConfigurationError("[checkpoint] needs every_steps and/or every_seconds")
        return spec

    def to_dict(self) -> dict[str, Any]:
        """TOML-ready table."""
        return {k: v for k, v in attrs.asdict(self).items() if v is not None}


def _optional_time(inst: Any, attr: Any, value: Any) -> None:
    _positive_number(f"RunConfig.{attr.name} (s)", value)


@attrs.frozen
class RunConfig:
    """A parsed configuration (see the module docstring for the file format).

    Attributes
    ----------
    case, preset, parameters:
        Registered case name, preset (None: the case's default) and parameter overrides.
    components:
        Component kind -> settings (``name`` and parameters) applied after the case builds.
    simulation:
        Simulation settings applied after the case builds.
    t_end, report_times:
        End time and the times the case reports its errors at (None: the case's).
    directory:
        Output directory (None: chosen by the caller, ``CASE-PRESET`` on the command line).
    plot:
        Draw the case's figure at the end.
    snapshots, checkpoint:
        Snapshot and checkpoint settings (None: none).
    versions:
        Versions recorded by :func:`resolve` (informational).
    """

    case: str
    preset: str | None = None
    parameters: dict[str, Any] = attrs.field(factory=dict)
    components: dict[str, dict[str, Any]] = attrs.field(factory=dict)
    simulation: dict[str, Any] = attrs.field(factory=dict)
    t_end: float | None = attrs.field(default=None, validator=_optional_time)
    report_times: tuple[float, ...] | None = None
    directory: str | None = None
    plot: bool = True
    snapshots: SnapshotSpec | None = None
    checkpoint: CheckpointSpec | None = None
    versions: dict[str, Any] = attrs.field(factory=dict)

    # ---- building -------------------------------------------------------------------
    def case_class(self) -> type:
        """The registered case class."""
        return registry.get("cases", self.case)

    def make_case(self) -> Any:
        """The case object, with its preset and parameters (validated by the case)."""
        cls = self.case_class()
        fields = attrs.fields_dict(cls)
        names = [f for f in fields if f != "preset"]
        unknown = sorted(set(self.parameters) - set(names))
        if unknown:
            hints = []
            for key in unknown:
                close = difflib.get_close_matches(key, names, n=1, cutoff=0.6)
                if close:
                    hints.append(f"{close[0]!r} for {key!r}")
            hint = f" (did you mean {', '.join(hints)}?)" if hints else ""
            raise ConfigurationError(
                f"case {self.case!r} has no parameter(s) {', '.join(unknown)}{hint}; "
                f"its parameters are: {', '.join(fields)}")
        kw = dict(self.parameters)
        if self.preset is not None:
            kw["preset"] = self.preset
        try:
            return cls(**kw)
        except TypeError as exc:
            raise ConfigurationError(f"case {self.case!r}: {exc}") from None

    def overrides(self, setup: dict[str, Any]) -> dict[str, Any]:
        """The Simulation keyword arguments this configuration changes, given the case's own
        (``setup``): replaced or re-parameterised components, then ``[simulation]``."""
        changes: dict[str, Any] = {}
        dim = setup["particles"].dim if "particles" in setup else 2
        for kind, spec in self.components.items():
            changes[kind] = _component(kind, spec, setup.get(kind), dim)
        for key, value in self.simulation.items():
            # TOML has no null: false switches the density band and the bounds off
            changes[key] = None if key in ("density_band", "bounds") and value is False \
                else value
        return changes

    def build(self, case: Any = None) -> tuple[Any, Any]:
        """``(case, simulation)``: the case's Simulation with this configuration's components
        and settings in place, built once. ``case`` is :meth:`make_case`'s result if the
        caller has it already."""
        from .simulation import Simulation

        case = self.make_case() if case is None else case
        kwargs = case.setup()
        kwargs.update(self.overrides(kwargs))
        try:
            sim = Simulation(**kwargs)
        except TypeError as exc:
            raise ConfigurationError(f"[simulation]: {exc}") from None
        return case, sim

    # ---- parsing --------------------------------------------------------------------
    @classmethod
    def parse(cls, data: Mapping[str, Any]) -> RunConfig:
        """From the dictionary of a TOML document; every key is checked."""
        data = _table("the configuration", data)
        if "sweep" in data:
            raise ConfigurationError("this file has a [sweep] table: it describes many runs; "
                                     "run it with 'pysph-lite sweep FILE'")
        _check_keys("the configuration", data, TOP_KEYS)
        if "case" not in data:
            raise ConfigurationError("the configuration needs a [case] table with the case's "
                                     "name")
        case = _table("[case]", data["case"])
        _check_keys("[case]", case, CASE_KEYS)
        if "name" not in case:
            raise ConfigurationError("[case] needs name = \"<registered case>\"; available: "
                                     f"{', '.join(registry.names('cases'))}")
        name = case["name"]
        if not isinstance(name, str):
            raise ConfigurationError(f"[case] name must be a string, got {name!r}")
        registry.get("cases", name)
        preset = case.get("preset")
        if preset is not None and not isinstance(preset, str):
            raise ConfigurationError(f"[case] preset must be a string, got {preset!r}")
        params = _table("[case.parameters]", case.get("parameters", {}))

        components: dict[str, dict[str, Any]] = {}
        for kind, spec in _table("[components]", data.get("components", {})).items():
            _check_keys("[components]", {kind: None}, COMPONENTS)
            components[kind] = _table(f"[components.{kind}]", spec)

        simulation = _table("[simulation]", data.get("simulation", {}))
        _check_keys("[simulation]", simulation, SIMULATION_KEYS)

        run = _table("[run]", data.get("run", {}))
        _check_keys("[run]", run, RUN_KEYS)
        t_end = _positive_number("[run] t_end", run.get("t_end"))
        report = run.get("report_times")
        report_times = None if report is None else _times("[run] report_times", report)
        late = late_times(report_times or (), t_end) if t_end is not None else ""
        if late:
            raise ConfigurationError(
                f"[run] report_times go beyond t_end = {t_end:g} s: {late}; end them at "
                "t_end or raise t_end")

        output = _table("[output]", data.get("output", {}))
        _check_keys("[output]", output, OUTPUT_KEYS)
        directory = output.get("directory")
        if directory is not None:
            _plain_name("[output] directory", directory)
        plot = _bool("[output] plot", output.get("plot", True))
        snapshots = SnapshotSpec.parse(output["snapshots"]) if "snapshots" in output else None
        checkpoint = CheckpointSpec.parse(data["checkpoint"]) if "checkpoint" in data else None
        versions = _table("[versions]", data.get("versions", {}))
        return cls(case=name, preset=preset, parameters=params, components=components,
                   simulation=simulation, t_end=t_end, report_times=report_times,
                   directory=directory, plot=plot, snapshots=snapshots, checkpoint=checkpoint,
                   versions=versions)

    def to_dict(self) -> dict[str, Any]:
        """The configuration as a TOML-ready dictionary (None values left out)."""
        case: dict[str, Any] = {"name": self.case}
        if self.preset is not None:
            case["preset"] = self.preset
        if self.parameters:
            case["parameters"] = _toml_values(self.parameters)
        out: dict[str, Any] = {"case": case}
        if self.components:
            out["components"] = {k: _toml_values(v) for k, v in self.components.items()}
        if self.simulation:
            out["simulation"] = _toml_values(self.simulation)
        run: dict[str, Any] = {}
        if self.t_end is not None:
            run["t_end"] = self.t_end
        if self.report_times is not None:
            run["report_times"] = list(self.report_times)
        if run:
            out["run"] = run
        output: dict[str, Any] = {"plot": self.plot}
        if self.directory is not None:
            output["directory"] = self.directory
        if self.snapshots is not None:
            output["snapshots"] = self.snapshots.to_dict()
        out["output"] = output
        if self.checkpoint is not None:
            out["checkpoint"] = self.checkpoint.to_dict()
        if self.versions:
            out["versions"] = self.versions
        return out


def _named_class(kind: str, spec: Mapping[str, Any]) -> type | None:
    """The registered class ``spec`` names (None: it names none, the case's choice stays)."""
    group = COMPONENTS[kind]
    name = spec.get("name")
    if name is None:
        return None
    if not isinstance(name, str):
        raise ConfigurationError(f"[components.{kind}] name must be a string, got {name!r}")
    try:
        return registry.get(group, name)
    except ConfigurationError as exc:
        close = difflib.get_close_matches(name, registry.names(group), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigurationError(f"[components.{kind}]: {exc}{hint}") from None


def check_components(cfg: RunConfig) -> None:
    """Check ``[components]`` without building the case: every named component is
    registered and takes the parameters given. A table that names no component sets
    parameters of the case's own choice, known only once the case has laid out its
    particles; its keys are checked against the parameters that some registered
    component of that kind takes (the exact check comes when the run is built)."""
    for kind, spec in cfg.components.items():
        cls = _named_class(kind, spec)
        if cls is not None:
            _check_keys(f"[components.{kind}] ({cls.__name__})", spec,
                        ["name", *_init_params(cls)])
            continue
        classes = [registry.get(COMPONENTS[kind], n) for n in registry.names(COMPONENTS[kind])]
        if not classes or not all(attrs.has(c) for c in classes):
            continue  # a class without attrs fields: its parameters cannot be listed
        allowed: dict[str, None] = {"name": None}
        for c in classes:
            allowed.update(dict.fromkeys(_init_params(c)))
        _check_keys(f"[components.{kind}] (no name: the case's {kind})", spec, allowed)


def _component(kind: str, spec: dict[str, Any], current: Any, dim: int) -> Any:
    """A component from ``spec`` (``name`` + parameters), parameters not given taken from the
    case's ``current`` component where the names agree."""
    group = COMPONENTS[kind]
    cls = _named_class(kind, spec)
    spec = dict(spec)
    spec.pop("name", None)
    if cls is None:
        if current is None:
            raise ConfigurationError(
                f"[components.{kind}]: the case has no {kind}; give name = \"...\" "
                f"(available: {', '.join(registry.names(group))})")
        cls = type(current)
    params = _init_params(cls)
    _check_keys(f"[components.{kind}] ({cls.__name__})", spec, ["name", *params])
    kw = {}
    if current is not None and attrs.has(type(current)):
        have = _init_params(type(current))
        kw = {k: getattr(current, have[k]) for k in params if k in have}
    if kind == "kernel":
        kw["dim"] = dim
    kw.update(spec)
    try:
        return cls(**kw)
    except TypeError as exc:
        raise ConfigurationError(f"[components.{kind}] ({cls.__name__}): {exc}") from None


def _init_params(cls: type) -> dict[str, str]:
    """Constructor keyword -> attribute name of an attrs class (public init fields)."""
    if not attrs.has(cls):
        return {}
    return {a.alias: a.name for a in attrs.fields(cls) if a.init and not a.name.startswith("_")}


def _toml_value(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, tuple):
        return [_toml_value(v) for v in value]
    if isinstance(value, list):
        return [_toml_value(v) for v in value]
    if isinstance(value, Mapping):
        return _toml_values(value)
    return value


def _toml_values(data: Mapping[str, Any]) -> dict[str, Any]:
    """Values TOML can hold (arrays as lists); None (TOML has no null) left out."""
    return {k: _toml_value(v) for k, v in data.items() if v is not None}


def load(path: str | Path) -> RunConfig:
    """Read and check a configuration file (TOML; no code is ever evaluated).

    A relative ``[output] directory`` is taken relative to the folder of the
    file (so the same file writes to the same place from any working
    directory); :func:`loads` leaves it relative to the working directory.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "it is not UTF-8 text"
        raise ConfigurationError(f"cannot read the configuration {str(path)!r}: "
                                 f"{reason}") from None
    cfg = loads(text, source=str(path))
    if cfg.directory is not None and not Path(cfg.directory).expanduser().is_absolute():
        cfg = attrs.evolve(cfg, directory=str(path.parent / cfg.directory))
    return cfg


def loads(text: str, source: str = "<string>") -> RunConfig:
    """Parse and check a configuration from TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError(f"{source} is not valid TOML: {exc}") from None
    try:
        return RunConfig.parse(data)
    except ConfigurationError as exc:
        raise ConfigurationError(f"{source}: {exc}") from None


def dumps(data: Mapping[str, Any]) -> str:
    """TOML text of a configuration dictionary (tomli-w)."""
    import tomli_w

    return tomli_w.dumps(dict(data))


def versions() -> dict[str, Any]:
    """Versions of pysph_lite and of every distribution that offers components."""
    def version(dist: str) -> str:
        try:
            return md.version(dist)
        except md.PackageNotFoundError:
            return "unknown"

    # From the metadata alone: resolving a run's configuration must not import every
    # registered component.
    plugins = {d: v for d, v in registry.distributions().items()
               if d != registry.OWN_DISTRIBUTION}
    return {"pysph-lite": version(registry.OWN_DISTRIBUTION),
            "python": ".".join(map(str, sys.version_info[:3])),
            "plugins": plugins}


def resolve(cfg: RunConfig, case: Any, sim: Any, *, t_end: float,
            report_times: Iterable[float]) -> dict[str, Any]:
    """The fully resolved configuration of a built run, as a TOML-ready dictionary.

    Every case parameter in force, every component with its registered name and
    all its parameters, every Simulation setting, the end and report times, the
    output and checkpoint settings, and :func:`versions`. The output directory
    is left out: the command line chooses it.
    """
    params = {k: v for k, v in case.parameters().items() if k != "preset"}
    out: dict[str, Any] = {"case": {"name": cfg.case, "preset": case.preset,
                                    "parameters": _toml_values(params)}}
    components: dict[str, Any] = {}
    for kind, group in COMPONENTS.items():
        comp = getattr(sim, kind)
        if comp is None:
            continue
        name = registry.name_of(comp, group)
        if name is None:
            continue
        table = {"name": name}
        table.update(_toml_values({k: getattr(comp, a) for k, a in _init_params(type(comp))
                                   .items()}))
        components[kind] = table
    out["components"] = components
    simulation: dict[str, Any] = {}
    for key in SIMULATION_KEYS:
        value = getattr(sim, key)
        if key in ("density_band", "bounds") and value is None:
            value = False
        simulation[key] = value
    out["simulation"] = _toml_values(simulation)
    out["run"] = {"t_end": float(t_end), "report_times": [float(t) for t in report_times]}
    output: dict[str, Any] = {"plot": cfg.plot}
    if cfg.snapshots is not None:
        output["snapshots"] = cfg.snapshots.to_dict()
    out["output"] = output
    if cfg.checkpoint is not None:
        out["checkpoint"] = cfg.checkpoint.to_dict()
    out["versions"] = versions()
    return out


__all__ = ["COMPONENTS", "SIMULATION_KEYS", "CheckpointSpec", "RunConfig", "SnapshotSpec",
           "check_components", "dumps", "load", "loads", "positive_time", "resolve",
           "versions"]
