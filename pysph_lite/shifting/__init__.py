"""Particle shifting: keeping particles evenly spread in flows that stretch them."""

from .base import ParticleShifting
from .builtin import FickianShifting
from .order import disorder

__all__ = ["FickianShifting", "ParticleShifting", "disorder"]
