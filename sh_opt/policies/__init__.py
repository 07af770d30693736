"""Policies behind one interface, and their registry.

>>> from sh_opt import policies
>>> "prob-prox" in policies.available()
True
"""

from . import heuristics  # noqa: F401, I001  (registers the heuristics first)
from . import bounds  # noqa: F401  (registers salesman and offline-optimal)
from . import bayes  # noqa: F401  (registers bayes-open-loop and its brute-force twin)
from . import optimal  # noqa: F401  (registers the Bayes-optimal policy)
from . import dqn  # noqa: F401  (registers dqn and dqn-nomap; PyTorch imported lazily)
from . import replan  # noqa: F401  (registers salesman-replan)
from . import rollout  # noqa: F401  (registers rollout)
from . import mcts  # noqa: F401  (registers mcts)
from . import _rollout_tables  # noqa: F401  (registers table-rollout)
from . import learned  # noqa: F401  (registers learned: imitation-trained, NumPy inference)
from .base import (
    TIE_RTOL,
    Policy,
    available,
    get,
    register,
    resolve,
    resolve_specs,
    select,
)

__all__ = [
    "Policy", "available", "get", "register", "resolve", "resolve_specs", "select", "TIE_RTOL",
]
