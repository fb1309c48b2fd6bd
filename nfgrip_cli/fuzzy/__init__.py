"""Numeric fuzzy core (numpy only): memberships, the defuzzifier, the rule models.

:class:`FuzzyNetwork` (the flat network, also the limiter) and :class:`Hierarchy` (V = V_A (1 + b_B))
both satisfy the :class:`RuleModel` protocol; both defuzzify with one :class:`Defuzzifier`.
"""

from .defuzz import Defuzzifier
from .hierarchy import Hierarchy
from .membership import Partition
from .model import RuleModel
from .network import FuzzyNetwork

__all__ = ["Defuzzifier", "FuzzyNetwork", "Hierarchy", "Partition", "RuleModel"]
