"""The one status vocabulary of sh_opt: how good an answer is.

Every result (:class:`~sh_opt.exact.SolveResult`, :class:`~sh_opt.tpp.TPPResult`, the
stand-alone bound, every batch row and every ``--json`` output) says its status with this one
enum. It is a :class:`~enum.StrEnum`, so ``df.status == SolveStatus.TIME_LIMIT`` works on a
results frame read back from Parquet or CSV, and ``json.dumps`` writes the plain string.
The vocabulary is written down once, in ``formulations/vocabulary.md``.

>>> SolveStatus("time-limit") is SolveStatus.TIME_LIMIT
True
>>> SolveStatus.OPTIMAL == "optimal"
True
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["SolveStatus"]


class SolveStatus(StrEnum):
    """How good a result is; one spelling everywhere (library, CLI, Parquet).

    Members
    -------
    OPTIMAL
        Proved optimal: the value equals the certified lower bound.
    FEASIBLE
        A complete answer with its value, no optimality proof sought (a heuristic policy's
        evaluated cost; a batch row of a policy other than ``optimal``).
    TIME_LIMIT, STATE_LIMIT, MEMORY_LIMIT
        The search stopped at that limit; the best answer found and a certified lower bound.
    INFEASIBLE
        No solution exists (e.g. a TPP demand no market set can supply).
    FAILED
        Nothing was computed: the policy or the instance failed (a batch row; numbers NaN,
        the reason reported).
    """

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    TIME_LIMIT = "time-limit"
    STATE_LIMIT = "state-limit"
    MEMORY_LIMIT = "memory-limit"
    INFEASIBLE = "infeasible"
    FAILED = "failed"

    @property
    def limited(self) -> bool:
        """Whether a limit stopped the search (the answer is the best found, with a bound)."""
        return self in (SolveStatus.TIME_LIMIT, SolveStatus.STATE_LIMIT, SolveStatus.MEMORY_LIMIT)
