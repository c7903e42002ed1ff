"""The :class:`Case` abstraction: a named flow problem with a reference solution.

A case builds a :class:`~pysph_lite.simulation.Simulation` from one of its
presets, says at which times it reports, and measures the run against its
exact solution. The command line (``pysph-lite run CASE``) and the
validation tools drive cases only through this interface, so a plugin can
add one through the ``pysph_lite.cases`` entry-point group.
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
    #: Velocity scale (m/s) the errors are relative to, per instance (see :meth:`velocity_scale`).

    def __attrs_post_init__(self) -> None:
        if not isinstance(self.preset, str) or self.preset not in self.presets:
            raise ConfigurationError(
                f"{type(self).__name__}: unknown preset {self.preset!r}; "
                f"available: {', '.join(self.presets)}"
            )

    @abstractmethod
    def build(self) -> Simulation:
        """A ready-to-run simulation at t = 0."""

    @abstractmethod
    def velocity_scale(self) -> float:
        """The velocity (m/s) errors are made relative to."""

    @abstractmethod
    def errors(self, sim: Simulation) -> dict[str, float]:
        """Error metrics of the current state against the exact solution (relative)."""

    @abstractmethod
    def profile(self, sim: Simulation) -> dict[str, np.ndarray]:
        """Columns written to ``profiles.csv`` for the current state (after ``t``)."""

    def plot(self, records: list[dict[str, Any]], path: Path) -> None:
        """Draw the recorded profiles to ``path`` (optional)."""

    def counts(self, sim: Simulation) -> dict[str, int]:
        """Particle counts reported in the summary."""
        n_fluid = sim.particles.n_fluid
        return {"n_fluid": n_fluid, "n_wall": sim.particles.n - n_fluid}

    def parameters(self) -> dict[str, Any]:
        """The case's parameters, JSON-friendly."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in attrs.asdict(self, recurse=False).items()}
