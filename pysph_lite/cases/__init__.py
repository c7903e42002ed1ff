"""Flow problems with exact solutions, registered in the ``pysph_lite.cases`` group."""

from .base import Case
from .poiseuille import PoiseuilleCase, poiseuille_velocity

__all__ = ["Case", "PoiseuilleCase", "poiseuille_velocity"]
