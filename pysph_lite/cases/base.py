"""The :class:`Case` abstraction: a named flow problem with a reference solution.

A case builds a :class:`~pysph_lite.simulation.Simulation` from one of its
presets, says at which times it reports, and measures the run against its
exact solution. The command line (``pysph-lite run CASE``) and the
validation tools drive cases only through this interface, so a plugin can
add one through the ``pysph_lite.cases`` entry-point group.

Hooks used by the tools
-----------------------
* :meth:`Case.validation` -- the runs ``pysph-lite validate`` makes of a case
  that has an exact solution: a tuple of :class:`ValidationRun` (preset,
  parameters, end time, metric, tolerance and the reason for the tolerance;
  ``quick=True`` marks the runs of ``validate --quick``). A case without an
  exact solution returns ``()``, the default. For example::

      @classmethod
      def validation(cls):
          why = "acceptance bar: 0.1 % of U at n = 32 (reached: 0.02 %)"
          return (ValidationRun("default", 0.1, "l2", 1e-3, why, params={"n": 32},
                                quick=True),)
* :meth:`Case.refine` -- the same case with the particle spacing divided by
  an integer factor at fixed h/Δ (``pysph-lite convergence``); and
  :meth:`Case.resolution`, the spacing (m) it is plotted against.
* :meth:`Case.tables` -- extra CSV files (:class:`Table`) written at every
  report time next to ``profiles.csv``, such as a centre-line profile.
* :meth:`Case.summary_entries` -- figures of the current state written at
  the top level of ``summary.json`` at every report time (the cylinder
  array's ``drag_K``, the pipe's ``radius``, ``nu`` and ``F``).
* :meth:`Case.size` -- how many particles :meth:`Case.build` will make,
  computed without allocating them, so that a run too large for the
  machine is refused before it starts (:mod:`pysph_lite.resources`).
  Optional (None: unknown), but it must be exact when given.
* :meth:`Case.results` -- quantities of the run as a whole (a benchmark's
  peak values, a frequency), computed from the records and forces so far and
  merged into ``summary.json`` at every report time; its ``"run_errors"``
  (metric -> relative error) are metrics a :class:`ValidationRun` may name
  (listed in :attr:`Case.run_metrics`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

import attrs
import numpy as np

from ..errors import ConfigurationError
from ..simulation import Simulation


@attrs.frozen
class ValidationRun:
    """One run of ``pysph-lite validate``: what to run and what it must achieve.

    The run's ``metric`` (a key of :meth:`Case.errors`) is taken at every
    report time up to ``t_end``; the largest value must not exceed ``tolerance``.
    With ``at_end`` (a steady-state target, reached only late) the value at
    ``t_end`` alone counts.
    """

    preset: str
    t_end: float
    metric: str
    tolerance: float
    #: Why the tolerance is what it is (printed by ``validate --verbose`` and in the docs).
    reason: str
    params: dict[str, Any] = attrs.field(factory=dict)
    #: Part of ``validate --quick`` (keep those runs to a few seconds each).
    quick: bool = False
    #: Judge the error at ``t_end`` only, not its maximum over the run (a steady target).
    at_end: bool = False


def _columns(value: Any) -> dict[str, np.ndarray]:
    cols = {str(k): np.asarray(v) for k, v in dict(value).items()}
    lengths = {c.shape for c in cols.values()}
    if not cols or len(lengths) != 1 or len(next(iter(lengths))) != 1:
        raise ConfigurationError(
            f"a Table needs 1-D columns of one length, got shapes "
            f"{ {k: v.shape for k, v in cols.items()} }")
    return cols


@attrs.frozen
class Table:
    """A CSV file a case writes besides ``profiles.csv`` (see :meth:`Case.tables`).

    Attributes
    ----------
    columns:
        Column name -> 1-D array, all of one length; the file's columns, in order.
    """

    columns: dict[str, np.ndarray] = attrs.field(converter=_columns)


@attrs.frozen
class CaseSize:
    """What :meth:`Case.build` will make, known before it allocates anything.

    Attributes
    ----------
    particles:
        Number of particles, fluid and virtual.
    dim:
        Number of space dimensions.
    """

    particles: int
    dim: int


def l2_linf(err: np.ndarray) -> dict[str, float]:
    """``{"l2": root mean square, "linf": largest magnitude}`` of relative errors ``err``."""
    err = np.asarray(err, dtype=float)
    return {"l2": float(np.sqrt(np.mean(err * err))), "linf": float(np.max(np.abs(err)))}


@attrs.frozen
class Case(ABC):
    """A flow problem: parameters (attrs fields), presets, exact solution and metrics.

    Subclasses are attrs classes whose fields are the case's parameters; the
    first field, ``preset``, picks a named configuration from ``presets``.
    """

    preset: str = "default"

    #: Presets, each a short description.
    presets: ClassVar[dict[str, str]] = {"default": ""}
    #: Times (s) at which the case reports its errors by default.
    report_times: ClassVar[tuple[float, ...]] = ()
    #: Default end time, s.
    default_t_end: ClassVar[float] = 1.0
    #: Per preset, the value a field left at None takes (:meth:`choice`).
    preset_choices: ClassVar[dict[str, dict[str, Any]]] = {}
    #: Metrics of the whole run that :meth:`results` reports under ``"run_errors"``.
    run_metrics: ClassVar[tuple[str, ...]] = ()
    #: Velocity scale (m/s) the errors are relative to, per instance (see :meth:`velocity_scale`).

    def __attrs_post_init__(self) -> None:
        if not isinstance(self.preset, str) or self.preset not in self.presets:
            raise ConfigurationError(
                f"{type(self).__name__}: unknown preset {self.preset!r}; "
                f"available: {', '.join(self.presets)}"
            )

    def choice(self, key: str) -> Any:
        """The value in force for ``key``: the field if set, else the preset's."""
        value = getattr(self, key)
        return self.preset_choices[self.preset].get(key) if value is None else value

    @abstractmethod
    def setup(self) -> dict[str, Any]:
        """The keyword arguments of the case's :class:`~pysph_lite.simulation.Simulation`
        at t = 0 (particles, components, settings)."""

    def build(self, **overrides: Any) -> Simulation:
        """The ready-to-run simulation at t = 0, with ``overrides`` (Simulation keyword
        arguments) replacing the case's own choices. The Simulation is built once."""
        kwargs = self.setup()
        kwargs.update(overrides)
        return Simulation(**kwargs)

    @abstractmethod
    def velocity_scale(self) -> float:
        """The velocity (m/s) errors are made relative to."""

    @abstractmethod
    def errors(self, sim: Simulation) -> dict[str, float]:
        """Error metrics of the current state against the exact solution (relative)."""

    @abstractmethod
    def profile(self, sim: Simulation) -> dict[str, np.ndarray]:
        """Columns written to ``profiles.csv`` for the current state (after ``t``)."""

    def tables(self, sim: Simulation) -> dict[str, Table]:
        """Extra CSV files for the current state, by file name (default: none).

        Called at every report time; each file holds the latest report time's
        table, rewritten with ``summary.json`` and carried through a checkpoint
        (e.g. the cavity's ``u_centreline.csv``).
        """
        return {}

    def forces(self, sim: Simulation) -> dict[str, np.ndarray]:
        """Forces (N, or N/m in 2-D) written to ``forces.csv`` at every report time, by name
        (default: the traction on each body, :func:`~pysph_lite.forces.body_forces`; a case
        may add other measures of them)."""
        from ..forces import body_forces

        return body_forces(sim)

    def results(self, records: list[dict[str, Any]], forces: list[tuple[Any, ...]]
                ) -> dict[str, Any]:
        """Quantities of the run so far for ``summary.json`` (default: none).

        ``records`` are the report times' ``{"t", "errors", "profile"}``, ``forces`` the
        rows ``(t, body, f_x, f_y[, f_z])`` of ``forces.csv``. A ``"run_errors"`` entry
        (metric -> relative error >= 0, for the metrics in :attr:`run_metrics`) is what
        validation runs naming those metrics are judged by.
        """
        return {}

    def summary_entries(self, sim: Simulation) -> dict[str, Any]:
        """Entries (JSON-friendly) set at the top level of ``summary.json`` at every report
        time, the latest time's values (default: none)."""
        return {}

    def plot(self, records: list[dict[str, Any]], path: Path) -> None:
        """Draw the recorded profiles to ``path`` (optional)."""

    @classmethod
    def validation(cls) -> tuple[ValidationRun, ...]:
        """Runs and tolerances for ``pysph-lite validate`` (none unless overridden)."""
        return ()

    def refine(self, factor: int) -> Case:
        """This case with the spacing divided by ``factor`` at fixed h/Δ (for convergence)."""
        raise ConfigurationError(f"{type(self).__name__} does not support refinement")

    def resolution(self) -> float:
        """Particle spacing (m) the case's errors are plotted against."""
        raise ConfigurationError(f"{type(self).__name__} does not report a resolution")

    def size(self) -> CaseSize | None:
        """The particle count and dimension :meth:`build` will give, computed without
        building (None: unknown; then only the built run is checked against memory)."""
        return None

    def counts(self, sim: Simulation) -> dict[str, int]:
        """Particle counts reported in the summary."""
        n_fluid = sim.particles.n_fluid
        return {"n_fluid": n_fluid, "n_wall": sim.particles.n - n_fluid}

    def parameters(self) -> dict[str, Any]:
        """The case's parameters, JSON-friendly."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in attrs.asdict(self, recurse=False).items()}


@attrs.frozen
class LatticeCase(Case):
    """A case discretised at one particle spacing with its preset's kernel and h/Δ.

    A subclass sets :attr:`~Case.preset_choices` (per preset, the component names and
    settings used where the field of that name is None) and :attr:`lattice_dim`,
    and defines the property ``spacing`` (m); it has the fields ``kernel`` and
    ``h_factor``.
    """

    #: Dimension of the case's particles.
    lattice_dim: ClassVar[int] = 2
    #: The fields naming a registered component, with their entry-point group.
    component_fields: ClassVar[tuple[tuple[str, str], ...]] = (
        ("kernel", "kernels"), ("density", "density"), ("eos", "eos"),
        ("viscosity", "viscosity"), ("wall", "boundaries"), ("integrator", "integrators"),
        ("shifting", "shifting"))

    def __attrs_post_init__(self) -> None:
        super().__attrs_post_init__()
        from .. import registry
        from ..validators import registered_wall

        for key, group in self.component_fields:
            value = getattr(self, key, None)
            if value is not None and not (key == "shifting" and value == "none"):
                registry.get(group, value)  # names the available ones if unknown
        if getattr(self, "wall", None) is not None:
            # a wall is built with indices and a velocity: an inlet or a periodic end is not one
            registered_wall(self, attrs.fields_dict(type(self))["wall"], self.wall)

    def resolution(self) -> float:
        return float(self.spacing)  # type: ignore[attr-defined]

    def kernel_of_run(self) -> Any:
        """The run's kernel, from the registry by the name in force."""
        from .. import registry

        return registry.create("kernels", self.choice("kernel"), dim=self.lattice_dim)

    def smoothing_length(self) -> float:
        """h = h_factor · Δ, m."""
        return float(self.choice("h_factor")) * self.resolution()

    def reach(self) -> float:
        """The kernel's support radius at :meth:`smoothing_length`, m."""
        return float(self.kernel_of_run().radius(self.smoothing_length()))
