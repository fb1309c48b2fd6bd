"""Numeric fuzzy core: membership functions and the flat neurofuzzy network (numpy only)."""

from .membership import Partition
from .network import FuzzyNetwork

__all__ = ["FuzzyNetwork", "Partition"]
