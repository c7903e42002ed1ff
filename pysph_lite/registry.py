"""The component registry, fed by Python entry points.

Every pluggable component -- kernels, equations of state, density schemes,
viscosity models, boundary conditions, integrators, cases, kernel
corrections, particle-shifting techniques and geometric shapes -- is found
through an entry-point group ``pysph_lite.<group>``. The built-ins register
through pysph_lite's own ``pyproject.toml``, exactly as a third-party plugin
does through its own, so there is one path for both.

Rules
-----
* Look-up is by name (``get("kernels", "cubic_spline")``) or by class
  (a class is returned as it is, after checking it derives from the group's
  base class).
* An unknown name raises :class:`~pysph_lite.errors.UnknownComponentError`
  listing the names available.
* A plugin whose entry point fails to import, or does not load a subclass of
  the group's base class, gives a :class:`~pysph_lite.errors.PluginWarning`
  naming the plugin and the error, pointed at the plugin's own file and line
  where they are known; the rest of the registry stays usable, even when
  warnings are turned into errors (``-W error``): the warning is then logged
  as an error instead of raised. :func:`problems` keeps the reason, which
  ``pysph-lite plugins`` lists and a look-up of that name repeats.
* Two entry points under one name give a warning; the choice is
  deterministic: pysph_lite's own distribution wins, otherwise the
  distribution whose name sorts first. The loser stays reachable as
  ``"<distribution>:<name>"``, and is listed by :func:`problems` as shadowed.

The registry's cache is the only global state of the package;
:func:`refresh` clears it (after installing a plugin at run time, or in tests).
"""

from __future__ import annotations

import importlib
import importlib.metadata as md
import inspect
import logging
import os
import traceback
import warnings
from collections.abc import Callable, Iterable
from types import TracebackType
from typing import Any

import attrs

from .errors import PluginWarning, UnknownComponentError

#: Distribution name of this package (its entry points win name clashes).
OWN_DISTRIBUTION = "pysph-lite"

#: Entry-point group prefix.
PREFIX = "pysph_lite."

log = logging.getLogger(__name__)


def _base_classes() -> dict[str, type]:
    # Imported lazily: the component packages import this module.
    from .boundaries.base import BoundaryCondition
    from .cases.base import Case
    from .corrections.base import KernelCorrection
    from .density.base import DensityScheme
    from .eos.base import EquationOfState
    from .geometry.base import Shape
    from .integrators.base import Integrator
    from .kernels.base import Kernel
    from .shifting.base import ParticleShifting
    from .viscosity.base import ViscosityModel

    return {
        "kernels": Kernel,
        "eos": EquationOfState,
        "density": DensityScheme,
        "viscosity": ViscosityModel,
        "boundaries": BoundaryCondition,
        "integrators": Integrator,
        "cases": Case,
        "corrections": KernelCorrection,
        "shifting": ParticleShifting,
        "shapes": Shape,
    }


#: The groups, in the order ``pysph-lite plugins`` prints them.
GROUPS: tuple[str, ...] = (
    "kernels", "eos", "density", "viscosity", "boundaries", "integrators", "cases",
    "corrections",
    "shifting",
    "shapes",
)


@attrs.frozen
class Entry:
    """One registered component: its name, class and the distribution it came from."""

    group: str
    name: str
    cls: type
    distribution: str
    value: str

    @property
    def qualified_name(self) -> str:
        """``"<distribution>:<name>"``, unique even when names clash."""
        return f"{self.distribution}:{self.name}"


@attrs.frozen
class Problem:
    """An entry point that gives no component, or not the one its name finds.

    ``kind`` is ``"failed"`` (importing it raised), ``"not a subclass"`` (it
    loads something else than a subclass of the group's base class) or
    ``"shadowed"`` (another distribution's entry point of the same name wins;
    this one stays reachable as ``"<distribution>:<name>"``). ``reason`` says
    what happened, for messages and ``pysph-lite plugins``.
    """

    group: str
    name: str
    value: str
    distribution: str
    kind: str
    reason: str


def _distribution_name(ep: md.EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "<unknown>"
    # Reading a distribution's name parses its METADATA file; the entry points of one
    # distribution share one object, so the name is read once per distribution.
    known = _dist_names.get(id(dist))
    if known is not None and known[0] is dist:
        return known[1]
    name = getattr(dist, "name", None) or dist.metadata["Name"]
    name = (name or "<unknown>").replace("_", "-").lower()
    _dist_names[id(dist)] = (dist, name)
    return name


def _default_entry_points(group: str) -> Iterable[md.EntryPoint]:
    # One scan of the installed metadata serves every group (until refresh()).
    if not _installed:
        _installed.append(md.entry_points())
    return _installed[0].select(group=group)


# The hook tests use to feed fake entry points; production code never sets it.
_entry_point_source: Callable[[str], Iterable[Any]] = _default_entry_points
_cache: dict[str, dict[str, Entry]] = {}
_shadowed: dict[str, dict[str, Entry]] = {}
_problems: dict[str, list[Problem]] = {}
_distributions: dict[str, str] = {}
_dist_names: dict[int, tuple[Any, str]] = {}
_installed: list[md.EntryPoints] = []


def refresh() -> None:
    """Forget every loaded group; the next look-up reads the entry points again."""
    _cache.clear()
    _shadowed.clear()
    _problems.clear()
    _distributions.clear()
    _dist_names.clear()
    _installed.clear()


def set_entry_point_source(source: Callable[[str], Iterable[Any]] | None) -> None:
    """Replace where entry points come from (``None`` restores importlib.metadata).

    Meant for tests of the registry itself; clears the cache.
    """
    global _entry_point_source
    _entry_point_source = source or _default_entry_points
    refresh()


def _check_group(group: str) -> None:
    if group not in GROUPS:
        raise UnknownComponentError(
            f"unknown component group {group!r}; the groups are: {', '.join(GROUPS)}"
        )


def _rank(entry: Entry) -> tuple[int, str, str]:
    return (0 if entry.distribution == OWN_DISTRIBUTION else 1, entry.distribution, entry.value)


_IMPORT_MACHINERY = (os.path.dirname(importlib.__file__), os.path.abspath(__file__))


def _is_machinery(filename: str) -> bool:
    path = os.path.abspath(filename)
    return filename.startswith("<frozen") or any(
        path == m or path.startswith(m + os.sep) for m in _IMPORT_MACHINERY)


def _location(ep: Any, dist: str, tb: TracebackType | None = None, obj: Any = None,
              error: BaseException | None = None) -> tuple[str, int]:
    """File and line a warning about ``ep`` points at: the plugin's, never this module's.

    The innermost frame of the failure outside the import machinery, the
    line of a syntax error, the source of the object loaded, or else a name
    for the entry point itself.
    """
    if tb is not None:
        for frame in reversed(traceback.extract_tb(tb)):
            if not _is_machinery(frame.filename):
                return frame.filename, frame.lineno or 0
    if isinstance(error, SyntaxError) and error.filename:
        return error.filename, error.lineno or 0
    if obj is not None:
        try:
            target = obj if inspect.isclass(obj) or inspect.isfunction(obj) else type(obj)
            return inspect.getsourcefile(target) or "?", inspect.getsourcelines(target)[1]
        except (TypeError, OSError):
            pass
    return f"<plugin {dist}: entry point {ep.name} = {ep.value}>", 0


def _warn(message: str, where: tuple[str, int], value: str) -> None:
    module = value.split(":", 1)[0].strip() or "pysph_lite.registry"
    try:
        warnings.warn_explicit(message, PluginWarning, where[0], where[1], module=module)
    except PluginWarning:
        # Warnings turned into errors (-W error) must not let one broken plugin take every
        # other component down: report it as an error instead; `pysph-lite plugins` lists it.
        log.error("%s", message)


def _load(group: str) -> dict[str, Entry]:
    _check_group(group)
    if group in _cache:
        return _cache[group]
    base = _base_classes()[group]
    found: dict[str, list[Entry]] = {}
    problems: list[Problem] = []
    for ep in _entry_point_source(PREFIX + group):
        dist = _distribution_name(ep)
        try:
            obj = ep.load()
        except Exception as exc:  # any import failure must not take the registry down
            reason = f"failed to load: {type(exc).__name__}: {exc}"
            problems.append(Problem(group, ep.name, ep.value, dist, "failed", reason))
            _warn(f"plugin {dist!r}: entry point {ep.name!r} in group {PREFIX + group!r} "
                  f"({ep.value}) {reason}", _location(ep, dist, exc.__traceback__, error=exc),
                  ep.value)
            continue
        if not (isinstance(obj, type) and issubclass(obj, base)):
            reason = f"loads {obj!r}, which is not a subclass of {base.__name__}; ignored"
            problems.append(Problem(group, ep.name, ep.value, dist, "not a subclass", reason))
            _warn(f"plugin {dist!r}: entry point {ep.name!r} in group {PREFIX + group!r} "
                  f"{reason}", _location(ep, dist, obj=obj), ep.value)
            continue
        found.setdefault(ep.name, []).append(Entry(group, ep.name, obj, dist, ep.value))
    table: dict[str, Entry] = {}
    shadowed: dict[str, Entry] = {}
    for name in sorted(found):
        candidates = sorted(found[name], key=_rank)
        winner = candidates[0]
        table[name] = winner
        if len({c.value for c in candidates}) > 1:
            losers = ", ".join(f"{c.distribution} ({c.value})" for c in candidates[1:])
            for c in candidates[1:]:
                if c.value == winner.value:
                    continue
                problems.append(Problem(
                    group, name, c.value, c.distribution, "shadowed",
                    f"shadowed by {winner.distribution} ({winner.value}); use "
                    f"'{c.qualified_name}'"))
            loser = candidates[1]
            _warn(f"two or more plugins register {group} name {name!r}: using "
                  f"{winner.distribution} ({winner.value}); also offered by {losers}. "
                  f"Ask for a specific one as '<distribution>:{name}'.",
                  _location(loser, loser.distribution, obj=loser.cls), loser.value)
        for c in candidates:
            shadowed[c.qualified_name] = c
    _cache[group] = table
    _shadowed[group] = shadowed
    _problems[group] = problems
    return table


def problems(group: str) -> list[Problem]:
    """Entry points of ``group`` that failed to load, load the wrong thing, or are shadowed."""
    _load(group)
    return list(_problems.get(group, []))


def distributions() -> dict[str, str]:
    """``{distribution: version}`` of those that offer entry points in any group, sorted by
    name: read from their metadata, without importing a component."""
    if not _distributions:
        found: dict[str, str] = {}
        for group in GROUPS:
            for ep in _entry_point_source(PREFIX + group):
                name = _distribution_name(ep)
                if name not in found:  # reading the version opens the metadata file
                    dist = getattr(ep, "dist", None)
                    found[name] = str(getattr(dist, "version", None) or "unknown")
        _distributions.update(sorted(found.items()))
    return dict(_distributions)


def entries(group: str) -> list[Entry]:
    """All components registered in ``group``, sorted by name."""
    return [e for _, e in sorted(_load(group).items())]


def names(group: str) -> list[str]:
    """Registered names in ``group``, sorted."""
    return sorted(_load(group))


def get(group: str, name_or_class: str | type) -> type:
    """The component class registered in ``group`` under a name, or the class itself.

    ``name_or_class`` may be a registered name, ``"<distribution>:<name>"``,
    or a class (which must derive from the group's base class).
    """
    table = _load(group)
    base = _base_classes()[group]
    if isinstance(name_or_class, type):
        if not issubclass(name_or_class, base):
            raise UnknownComponentError(
                f"{name_or_class.__name__} is not a {base.__name__} subclass, so it cannot be "
                f"used as a component of group {group!r}"
            )
        return name_or_class
    if not isinstance(name_or_class, str):
        raise UnknownComponentError(
            f"a {group} component is named by a string or given as a class, got {name_or_class!r}"
        )
    if name_or_class in table:
        return table[name_or_class].cls
    if ":" in name_or_class and name_or_class in _shadowed.get(group, {}):
        return _shadowed[group][name_or_class].cls
    available = ", ".join(sorted(table)) or "(none)"
    why = "".join(f": plugin {p.distribution!r} registers it ({p.value}) but it {p.reason}"
                  for p in _problems.get(group, [])
                  if p.name == name_or_class and p.kind != "shadowed")
    raise UnknownComponentError(
        f"no {group} component named {name_or_class!r}{why}; available: {available}"
    )


def name_of(obj: Any, group: str) -> str | None:
    """The registered name of a component instance or class, if it has one."""
    cls = obj if isinstance(obj, type) else type(obj)
    for entry in _load(group).values():
        if entry.cls is cls:
            return entry.name
    return None


def create(group: str, name_or_class: str | type, /, **params: Any) -> Any:
    """Instantiate a registered component with keyword parameters."""
    return get(group, name_or_class)(**params)
