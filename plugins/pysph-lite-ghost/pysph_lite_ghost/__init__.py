"""Fixed ghost-particle (mirror) walls, as a pysph_lite plugin."""

from .walls import MirrorWall

__all__ = ["MirrorWall"]
