"""Built-in equations of state: the paper's p = c²ρ (19), its gauge-shifted form, and Tait."""

from __future__ import annotations

import attrs
import numpy as np

from ..errors import ConfigurationError
from ..validators import finite, positive
from .base import EquationOfState


@attrs.frozen
class IsothermalEOS(EquationOfState):
    """Artificial compressibility of Morris et al. (1997): ``p = c² ρ`` (eq. 19).

    The seed paper uses ``c² = 5·10⁻¹² m²/s²``, i.e. ``c ≈ 2.24·10⁻⁶ m/s``.
    """

    has_inverse = True

    def pressure(self, rho: np.ndarray) -> np.ndarray:
        return self.c * self.c * np.asarray(rho, dtype=float)

    def density(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p, dtype=float) / (self.c * self.c)


@attrs.frozen
class LinearEOS(EquationOfState):
    """``p = c² (ρ - ρ0) + p_b``: eq. (19) without the constant background pressure."""

    p_background: float = attrs.field(default=0.0, validator=finite)
    has_inverse = True

    def pressure(self, rho: np.ndarray) -> np.ndarray:
        # In place on one array; ρ - ρ0 is never -0, so adding a zero p_b changes nothing.
        p = np.subtract(rho, self.rho0, dtype=float)
        p *= self.c * self.c
        if self.p_background:
            p += self.p_background
        return p

    def density(self, p: np.ndarray) -> np.ndarray:
        rho = np.subtract(p, self.p_background, dtype=float)
        rho /= self.c * self.c
        rho += self.rho0
        return rho


@attrs.frozen
class TaitEOS(EquationOfState):
    """Tait's equation ``p = B [(ρ/ρ0)^γ - 1] + p_b`` with ``B = ρ0 c² / γ``.

    ``c`` is the sound speed at ``ρ0``; the local sound speed is
    ``c (ρ/ρ0)^((γ-1)/2)``. The inverse exists for ``p > p_b - B``.
    """

    gamma: float = attrs.field(default=7.0, validator=positive)
    p_background: float = attrs.field(default=0.0, validator=finite)
    has_inverse = True

    @property
    def B(self) -> float:
        """Stiffness ρ0 c²/γ, Pa."""
        return self.rho0 * self.c * self.c / self.gamma

    def pressure(self, rho: np.ndarray) -> np.ndarray:
        ratio = np.asarray(rho, dtype=float) / self.rho0
        return self.B * (ratio**self.gamma - 1.0) + self.p_background

    def sound_speed(self, rho: np.ndarray) -> np.ndarray:
        ratio = np.asarray(rho, dtype=float) / self.rho0
        return self.c * ratio ** (0.5 * (self.gamma - 1.0))

    def density(self, p: np.ndarray) -> np.ndarray:
        arg = 1.0 + (np.asarray(p, dtype=float) - self.p_background) / self.B
        if np.any(arg <= 0):
            raise ConfigurationError(
                f"TaitEOS.density: pressure below p_b - B = {self.p_background - self.B:.6g} Pa "
                "has no density"
            )
        return self.rho0 * arg ** (1.0 / self.gamma)


__all__ = ["IsothermalEOS", "LinearEOS", "TaitEOS"]
