"""Start-up Poiseuille flow between parallel plates: the seed paper's case (section 4).

Fluid at rest between plates at ``y = 0`` and ``y = l``, periodic in ``x``;
a body force ``F`` along +x starts at ``t = 0``. The exact solution is the
series (18), sign-corrected (see ``METHOD.md``):

    v_x(y, t) = F/(2ν) y (l - y)
                - Σ_{n>=0} 4 F l² / (ν π³ (2n+1)³) sin((2n+1) π y / l) exp(-(2n+1)² π² ν t / l²)

with steady centre-line velocity ``v0 = F l² / (8 ν)``. Errors are reported
relative to ``v0``.

Particle placement and presets: :mod:`pysph_lite.cases.channel`.
"""

from __future__ import annotations

import math
from typing import ClassVar

import attrs
import numpy as np

from ..errors import ConfigurationError
from ..validators import positive
from .base import ValidationRun
from .channel import CHANNEL_PRESETS, ChannelCase

#: Times (s) of the paper's / Morris et al.'s profiles; 1 s is steady state.
REPORT_TIMES = (0.0225, 0.045, 0.1125, 1.0)


def poiseuille_velocity(y: np.ndarray, t: float, *, l: float, nu: float, F: float,
                        tol: float = 1e-13) -> np.ndarray:
    """Exact start-up Poiseuille velocity v_x(y, t) (m/s), the corrected eq. (18).

    The series is truncated once a bound on the remaining terms falls below
    ``tol · v0`` (v0 = F l²/(8ν)); for ``t = 0`` the fluid is at rest.
    """
    y = np.asarray(y, dtype=float)
    if t < 0:
        raise ConfigurationError(f"t must be >= 0, got {t!r}")
    if t == 0:
        return np.zeros_like(y)
    v0 = F * l * l / (8.0 * nu)
    A = 4.0 * F * l * l / (nu * math.pi**3)
    lam = math.pi**2 * nu * t / (l * l)
    # Tail bound after the term with odd index k: A e^{-(k+2)² λ} (1/(k+2)³ + 1/(4 (k+2)²)).
    k = 1
    while True:
        k2 = k + 2
        tail = A * math.exp(-k2 * k2 * lam) * (1.0 / k2**3 + 1.0 / (4.0 * k2 * k2))
        if tail <= tol * v0:
            break
        k += 2
    ks = np.arange(1, k + 1, 2, dtype=float)
    coeff = A / ks**3 * np.exp(-ks * ks * lam)
    series = np.zeros_like(y)
    # Chunk over terms so that early times (many terms) stay within memory.
    for start in range(0, ks.size, 4096):
        kk = ks[start:start + 4096]
        series += np.sin(np.multiply.outer(y, kk) * (math.pi / l)) @ coeff[start:start + 4096]
    return F / (2.0 * nu) * y * (l - y) - series


#: Component choices of each preset (shared with the Couette case).
PRESET_CHOICES = CHANNEL_PRESETS


@attrs.frozen
class PoiseuilleCase(ChannelCase):
    """Start-up plane Poiseuille flow (seed paper, section 4; Morris et al. 1997).

    Parameters (SI units): those of :class:`~pysph_lite.cases.channel.ChannelCase`
    and ``F``, the body force along +x. Presets: ``"default"`` (consistent
    operators, the most accurate), ``"morris"``, ``"seed-walls-fixed"`` (the
    paper's equations with walls that continue velocity and strain rate) and
    ``"seed"`` (the paper's method as printed); see
    :data:`~pysph_lite.cases.channel.CHANNEL_PRESETS`.
    """

    report_times: ClassVar[tuple[float, ...]] = REPORT_TIMES
    default_t_end: ClassVar[float] = 1.0
    title: ClassVar[str] = "Start-up Poiseuille flow"

    F: float = attrs.field(default=2e-4, validator=positive)

    @property
    def v0(self) -> float:
        """Steady centre-line velocity F l²/(8ν), m/s."""
        return self.F * self.l * self.l / (8.0 * self.nu)

    def velocity_scale(self) -> float:
        return self.v0

    def exact(self, y: np.ndarray, t: float) -> np.ndarray:
        """Exact v_x at heights ``y`` (m from the lower plate) and time ``t``."""
        return poiseuille_velocity(y, t, l=self.l, nu=self.nu, F=self.F)

    def driving_force(self) -> float:
        return self.F

    def plate_speeds(self) -> tuple[float, float]:
        return 0.0, 0.0

    @classmethod
    def validation(cls) -> tuple[ValidationRun, ...]:
        accept = ("the acceptance bar at the paper's resolution, L2 <= 0.1 % and L∞ <= 0.3 % "
                  "of v0 at every report time (the default preset reaches 0.025 % / 0.037 %)")
        accept3d = ("the same bar for the channel in 3-D (plates y = 0 and y = l, periodic in x "
                    "and z, 8 layers along z) at the three transient report times")
        return (
            ValidationRun("default", 0.045, "l2", 1e-3, accept, quick=True),
            ValidationRun("default", 0.045, "linf", 3e-3, accept, quick=True),
            ValidationRun("default", 1.0, "l2", 1e-3, accept),
            ValidationRun("default", 1.0, "linf", 3e-3, accept),
            ValidationRun("default", 0.1125, "l2", 1e-3, accept3d, params={"dim": 3}),
            ValidationRun("default", 0.1125, "linf", 3e-3, accept3d, params={"dim": 3}),
            ValidationRun("seed-walls-fixed", 1.0, "l2", 1e-2,
                          "the paper's own equations made accurate: 1 % of v0, fifty times "
                          "below the literal reading's 49 % (it reaches 0.24 %)"),
        )
