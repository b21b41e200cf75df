"""Feature construction: tile coding and input normalisation."""

from .normalize import RangeNormalizer
from .tiles import TileCoder, Tiling

__all__ = ["TileCoder", "Tiling", "RangeNormalizer"]
