"""Equations of state p(ρ)."""

from .base import EquationOfState
from .builtin import IsothermalEOS, LinearEOS, TaitEOS

__all__ = ["EquationOfState", "IsothermalEOS", "LinearEOS", "TaitEOS"]
