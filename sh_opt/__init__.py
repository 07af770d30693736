"""sh_opt: operations research for the robot scavenger hunt.

A robot must find a list of objects in a building; for each object it knows a probability
distribution over the places where it may be, and learns where the objects are only by going
there. sh_opt gives the instance model, the belief state, the paper's policies behind one
interface, exact evaluation, the Bayes-optimal policy, a Monte-Carlo simulator and batch tools.
"""

from . import policies, tpp  # tpp: TPPLIB tools; registers the covering-path MILP
from .batch import BatchConfig, run_batch, solve_many
from .belief import Belief
from .errors import (
    FormatError,
    InstanceError,
    ObservationError,
    PolicyError,
    ShOptError,
)
from .exact import (
    BoundResult,
    EnumerationTooLarge,
    Evaluation,
    SolveResult,
    SolveStatus,
    bound,
    evaluate,
    solve,
)
from .formats import read, read_instance, write
from .generate import generate
from .hunt import MOVEMENTS, HuntRecord, run_hunt
from .instance import Arrangement, HuntObject, Instance, Placement
from .session import Session, start
from .simulate import simulate
from .warmup import warm_up

__version__ = "0.1.0"

__all__ = [
    "Arrangement",
    "BatchConfig",
    "Belief",
    "BoundResult",
    "bound",
    "EnumerationTooLarge",
    "Evaluation",
    "FormatError",
    "HuntObject",
    "HuntRecord",
    "Instance",
    "InstanceError",
    "MOVEMENTS",
    "ObservationError",
    "Placement",
    "PolicyError",
    "Session",
    "ShOptError",
    "__version__",
    "generate",
    "evaluate",
    "solve",
    "SolveResult",
    "SolveStatus",
    "policies",
    "tpp",
    "read",
    "read_instance",
    "write",
    "run_batch",
    "run_hunt",
    "simulate",
    "warm_up",
    "solve_many",
    "start",
]
