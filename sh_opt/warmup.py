"""Compile (and cache) the numba kernels once, before any clock starts.

The compiled kernels (exact search, subset tables, the anytime policies, the TPP separation) are
built on first use and cached on disk by numba (``cache=True``, beside the sources). A
compilation cannot be interrupted, so the first solve after installing would overrun its time
limit by the compile time (measured in a fresh clone: ``sh-opt solve ... --time-limit 5``
reported ``runtime_s`` 10.4, the next run 5.007) and the first ``sh-opt demo`` printed nothing
for minutes. :func:`warm_up` runs each kernel family once on a small instance, untimed;
``make demo`` and ``make test`` call it (``sh-opt warm-up``) when they create the environment,
and a user who installs with pip runs ``sh-opt warm-up`` once. After it, every time limit holds
from the first call. Measured with an empty numba cache (``NUMBA_CACHE_DIR`` fresh, niced, load
1-3): ``sh-opt warm-up`` 285 s wall (exact solver 40 s, policies 239 s, TPP 2 s), then the first
``sh-opt solve`` of a 10 x 3 hunt with ``--time-limit 5`` reported ``runtime_s`` 5.011 (without
the warm-up: 10.4) and ``sh-opt demo`` took 3.6 s; once cached, the warm-up takes about 5 s.

Each step is a real call of the public entry point on a tiny instance, so a kernel that a later
release adds to one of these paths is compiled without this module knowing it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["warm_up", "WarmUpReport", "STEPS"]


def _hunt(n_objects: int, places: int, seed: int):
    from .generate import generate
    return generate(n_nodes=n_objects * places + 1, n_objects=n_objects,
                    min_locations=places, max_locations=places, exclude_start=True,
                    disjoint=True, seed=seed)


def _exact() -> None:
    """The exact search with dense and compact subset tables, the bound, exact evaluation."""
    from .exact.bound import bound
    from .exact.solve import SearchConfig, solve
    inst = _hunt(5, 2, 0)
    for layout in ("dense", "compact"):
        solve(inst, config=SearchConfig(table_layout=layout, max_table_k=3))
    solve(inst)
    bound(inst, time_limit=None)
    solve(inst, movement="walk")
    # 8 x 3 (dense tables of 5 objects) and 10 x 3 (compact tables of 6, lazy child bounds)
    # reach kernels the tiny hunt does not (measured: after the steps above alone, the first
    # 10 x 3 solve with --time-limit 5 still took 10.4 s); a time limit keeps them short
    for n_objects in (8, 10):
        solve(_hunt(n_objects, 3, 0), time_limit=1.0)


def _policies() -> None:
    """Every registered policy's ``choose`` and the exact evaluation of each, on a small hunt,
    and ``mcts`` on a hunt past its no-tree size (the path kernels)."""
    from .exact.evaluate import evaluate
    from .policies import available, get
    from .simulate import simulate
    small = _hunt(4, 2, 1)
    for name in available(include_reference=True):
        if name in ("dqn", "dqn-nomap", "learned", "bayes-open-loop-brute"):
            continue  # (torch; or brute force: nothing compiled)
        evaluate(small, get(name))
    large = _hunt(21, 3, 2)  # 63 support: past mcts.FOLLOW_SUPPORT (60)
    for name in ("mcts", "salesman-replan"):
        simulate(large, get(name), n_hunts=1, seed=0)


def _tpp() -> None:
    """The TPP branch-and-cut: separation and flow kernels, our tree and HiGHS's MILP path."""
    from .tpp.generate import random_tpp
    from .tpp.solver import solve
    tpp = random_tpp(12, 4, seed=0)
    for tree in ("ours", "highs"):
        solve(tpp, tree=tree)
    solve(tpp, open_path=True)


#: The warm-up steps, in order: (name, function).
STEPS: list[tuple[str, Callable[[], None]]] = [
    ("exact solver", _exact), ("policies", _policies), ("tpp", _tpp)]


@dataclass
class WarmUpReport:
    """What :func:`warm_up` ran: ``steps`` maps each step's name to its wall seconds."""

    steps: dict[str, float] = field(default_factory=dict)

    @property
    def runtime_s(self) -> float:
        """Total wall seconds."""
        return sum(self.steps.values())

    def to_dict(self) -> dict:
        """The steps and the total, for ``--json``."""
        return {"steps": dict(self.steps), "runtime_s": self.runtime_s}

    def __repr__(self) -> str:
        return f"WarmUpReport({len(self.steps)} steps, runtime_s={self.runtime_s:.1f})"


def warm_up(progress: Callable[[str], None] | None = None) -> WarmUpReport:
    """Run every kernel family once, so that numba compiles and caches it.

    Parameters
    ----------
    progress : callable or None
        Called with a line of text before and after each step (``sh-opt warm-up`` prints them).

    Returns
    -------
    WarmUpReport
        The wall seconds of each step (minutes on a fresh install; seconds once cached).
    """
    report = WarmUpReport()
    for name, step in STEPS:
        if progress is not None:
            progress(f"warm-up: {name} ...")
        t0 = time.perf_counter()
        step()
        report.steps[name] = time.perf_counter() - t0
        if progress is not None:
            progress(f"warm-up: {name} {report.steps[name]:.1f} s")
    return report
