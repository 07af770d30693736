"""Policies behind one interface, and their registry.

>>> from sh_opt import policies
>>> "prob-prox" in policies.available()
True
"""

from . import heuristics  # noqa: F401  (registers the heuristics)
from .base import TIE_RTOL, Policy, available, get, register, select

__all__ = ["Policy", "available", "get", "register", "select", "TIE_RTOL"]
