"""The default settings of sh_opt, in one place (library keywords and CLI flags read them).

Every command and function that takes one of these settings uses the value here, so
``sh-opt simulate``, ``sh-opt evaluate``, ``sh-opt demo`` and the batch agree.

Decisions
---------
``N_HUNTS = 10_000`` (``--hunts``, ``n_hunts=``)
    Simulated hunts per policy: the 95% interval of a mean is then about 2% of the cost's
    standard deviation; the memoised simulator does 10,000 hunts of a heuristic in well under
    a second on a 10-node instance.
``MAX_STATES = 1_000_000`` (``--max-states``, ``max_states=``)
    Belief states of one exact evaluation. Time, not memory, is what this limit bounds (about
    a minute at the full limit); memory is bounded separately by ``MAX_MEMORY``, and an
    enumeration that is estimated before it starts to need more states is refused at once.
``MAX_ARRANGEMENTS = 200_000`` (``--max-arrangements``, ``max_arrangements=``)
    Arrangements enumerated for the exact expectation of a clairvoyant bound.
``MAX_MEMORY`` (``--max-memory``, ``max_memory=``)
    Memory budget of one exact evaluation and of one simulation's arrays: 2 GiB, or a quarter
    of the machine's physical memory if that is less. The development machine has 23 GiB
    shared by about nine jobs, so one evaluation may take about its share; past the budget the
    exact evaluator first drops the cost distribution and then stops
    (``method="auto"`` falls back to Monte-Carlo), and a simulation is refused before it
    allocates anything.
"""

from __future__ import annotations

import os

__all__ = ["N_HUNTS", "MAX_STATES", "MAX_ARRANGEMENTS", "MAX_MEMORY", "MAX_SUPPORT",
           "physical_memory"]

N_HUNTS = 10_000
MAX_STATES = 1_000_000
MAX_ARRANGEMENTS = 200_000
#: The exact cost distribution is kept only while it has at most this many distinct values.
MAX_SUPPORT = 100_000


def physical_memory() -> int | None:
    """Physical memory of the machine in bytes (``None`` where the OS does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - non-POSIX
        return None


def _default_memory() -> int:
    two_gib = 2 << 30
    phys = physical_memory()
    return two_gib if phys is None else min(two_gib, phys // 4)


MAX_MEMORY = _default_memory()
