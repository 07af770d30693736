"""Monte-Carlo simulation of many hunts, with common random numbers.

:func:`simulate` samples the arrangements once and lets every policy meet the same ones, so
differences between policies are measured on paired hunts (see :mod:`sh_opt.stats`).

How it is fast, and why it is still the reference hunt
------------------------------------------------------
A deterministic policy (``Policy.deterministic``) is a function of the belief state, and the
belief state is identified by ``Belief.key = (node, visited, found)``. The simulator therefore
memoises, per policy, the decision taken at each key (the node moved to and its cost), so
each distinct state is decided once however many hunts pass through it; a belief is rebuilt
from the hunt's observations only to decide a state met for the first time. One hunt is then
a tight loop of dictionary look-ups over the arrangement's precomputed *found-masks* (for
each node, the bitmask of the objects visible there). The costs are added
in the same order as :func:`sh_opt.hunt.run_hunt` and are identical to it (the tests check).
Clairvoyant policies are told each distinct arrangement once (``reveal``) and are memoised per
arrangement; policies that are not deterministic run through :func:`~sh_opt.hunt.run_hunt`.

Every step goes through :class:`sh_opt.hunt.HuntStep` (decide, move, observe) and every loop
check through :class:`sh_opt.hunt.LoopGuard`; the arrangements come from the one prior
sampler, :func:`sh_opt.hunt.sample_arrangements`. Each policy is prepared with its own seeded
generator, :func:`sh_opt.hunt.policy_rng` of the run's seed and the policy's name.

``decision_time_s`` of a memoised hunt is the sum, over the decisions of that hunt, of the time
the policy took for that decision when it was first made (each decision is timed once and the
time is reused), i.e. the thinking time the hunt would have needed without memoisation. It
counts :meth:`Policy.choose` only, without the first call's one-off set-up (see
:mod:`sh_opt.hunt`): ``prepare`` (once per policy), the warm-up and a clairvoyant policy's
``reveal`` (once per distinct arrangement, where its route is planned) are not included.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from .belief import Belief
from .errors import ShOptError
from .hunt import (
    HuntStep,
    LoopGuard,
    check_movement,
    found_masks,
    policy_rng,
    prepare_policy,
    run_hunt,
    sample_arrangements,
    seed_sequence,
)
from .instance import Instance
from .policies.base import Policy, resolve

__all__ = [
    "COLUMNS",
    "Memo",
    "simulate",
    "sample_arrangements",
    "arrangement_ids",
    "arrangement_from_id",
]

MEMO_LIMIT = 1_000_000
"""Most decisions kept per policy; beyond, the memo starts afresh (bounded memory on large
instances, where states rarely repeat anyway)."""

ROW_BYTES = 200
"""Bytes per hunt and policy that :func:`simulate` budgets for its rows (measured: ~130)."""

COLUMNS = (
    "instance",
    "policy",
    "movement",
    "hunt",
    "arrangement",
    "cost",
    "visits",
    "decision_time_s",
)
"""Column order of the DataFrame returned by :func:`simulate`."""


# ---------------------------------------------------------------------- arrangements
def _radices(instance: Instance) -> list[int]:
    return [len(o.placements) for o in instance.objects]


def arrangement_ids(instance: Instance, arrangements: np.ndarray) -> np.ndarray:
    """Integer id of each arrangement: mixed radix over the objects' placement indices.

    ``id = sum_k j_k * prod_{k' < k} m_{k'}``, where ``j_k`` is the placement index of object
    ``k`` and ``m_k`` its number of placements (object 0 is the least significant digit); ids
    run over ``0 .. n_arrangements - 1``. int64 when that fits, else Python ints (object dtype).
    """
    arrangements = np.asarray(arrangements, dtype=np.int64).reshape(-1, instance.n_objects)
    if instance.n_arrangements < 2**62:
        ids = np.zeros(len(arrangements), dtype=np.int64)
        weight = 1
        for k, m in enumerate(_radices(instance)):
            ids += arrangements[:, k] * weight
            weight *= m
        return ids
    ids_obj = np.empty(len(arrangements), dtype=object)
    radices = _radices(instance)
    for h, row in enumerate(arrangements.tolist()):
        ids_obj[h] = _id_of(row, radices)
    return ids_obj


def _id_of(row: Sequence[int], radices: Sequence[int]) -> int:
    value, weight = 0, 1
    for j, m in zip(row, radices, strict=True):
        value += int(j) * weight
        weight *= m
    return value


def arrangement_from_id(instance: Instance, arrangement_id: int) -> tuple[int, ...]:
    """Inverse of :func:`arrangement_ids`: the placement index of each object."""
    rest = int(arrangement_id)
    if not 0 <= rest < instance.n_arrangements:
        raise ValueError(
            f"arrangement id {arrangement_id!r} is outside 0..{instance.n_arrangements - 1}"
        )
    out = []
    for m in _radices(instance):
        rest, j = divmod(rest, m)
        out.append(j)
    return tuple(out)


def _resolve_arrangements(
    instance: Instance, n_hunts: int | None, seed: Any, arrangements: Any
) -> np.ndarray:
    if arrangements is None:
        if n_hunts is None:
            raise ValueError("n_hunts is required when the arrangements are sampled")
        return sample_arrangements(instance, n_hunts, seed)
    if isinstance(arrangements, str):
        if arrangements != "stored":
            raise ValueError(
                f"arrangements must be None, 'stored' or a sequence, got {arrangements!r}"
            )
        if not instance.arrangements:
            raise ValueError(f"instance {instance.name!r} has no stored arrangements")
        rows = [a.placement for a in instance.arrangements]
    else:
        rows = [tuple(a.placement) if hasattr(a, "placement") else tuple(a) for a in arrangements]
    arr = np.array(rows, dtype=np.int64).reshape(len(rows), instance.n_objects)
    for k, m in enumerate(_radices(instance)):
        bad = np.flatnonzero((arr[:, k] < 0) | (arr[:, k] >= m))
        if len(bad):
            raise ValueError(
                f"arrangement {int(bad[0])}: placement {int(arr[bad[0], k])} of object "
                f"{instance.objects[k].name!r} is outside 0..{m - 1}"
            )
    if n_hunts is not None and n_hunts != len(arr):
        raise ValueError(f"n_hunts={n_hunts} but {len(arr)} arrangements were given")
    return arr


# ---------------------------------------------------------------------- the memoised hunt
class Memo:
    """Decisions of one prepared deterministic policy, keyed on ``Belief.key``.

    Only the decisions are kept (a few numbers per state): a belief is rebuilt, by replaying
    the hunt's observations through the step's Bayes update, only when a state is met for the
    first time, so memory stays small on large instances. The exact evaluator's pilot
    (:mod:`sh_opt.exact.evaluate`) shares it and hands its decisions on.
    """

    def __init__(self, instance: Instance, policy: Policy, movement: str) -> None:
        self.instance = instance
        self.policy = policy
        self.step = HuntStep(instance, policy, movement)
        self.guard = LoopGuard(instance, policy)
        self.prior = Belief.prior(instance)
        self.decisions: dict[tuple[int, int, int], tuple[int, float, float]] = {}
        self.full = (1 << instance.n_objects) - 1
        self.last_path: list[tuple[int, int]] = []

    def forget_decisions(self) -> None:
        """Drop the decisions (a clairvoyant policy was told a new arrangement)."""
        self.decisions.clear()

    def decide(self, key: tuple[int, int, int], belief: Belief) -> tuple[int, float, float]:
        """Decide a new state: ``(next node, travel cost, decision seconds)``, memoised."""
        out = self.step.decide_move(belief)
        if len(self.decisions) >= MEMO_LIMIT:
            self.decisions.clear()
        self.decisions[key] = out
        return out

    def hunt(self, found: dict[int, int], hunt: int = 0) -> tuple[float, int, float]:
        """One hunt against the found-masks of an arrangement: (cost, visits, decision time).

        ``hunt`` numbers the hunt for the loop guard. The observations, start included, are
        left in :attr:`last_path` as ``(node, found mask)`` pairs.
        """
        start = self.instance.start
        fm = found.get(start, 0)
        visited, seen = 1 << start, fm
        key = (start, visited, seen)
        decisions, full, guard = self.decisions, self.full, self.guard
        observe = self.step.observe
        path = [(start, fm)]  # observations so far; `belief` has absorbed path[:done]
        self.last_path = path
        belief, done = self.prior, 0
        cost = 0.0
        spent = 0.0
        moves = 0
        while seen != full:
            d = decisions.get(key)
            if d is None:
                for n, m in path[done:]:
                    belief = observe(belief, n, m)
                done = len(path)
                d = self.decide(key, belief)
            nxt, c, t = d
            cost += c
            spent += t
            moves += 1
            fm = found.get(nxt, 0)
            path.append((nxt, fm))
            grown = visited | (1 << nxt)
            seen |= fm
            key = (nxt, grown, seen)
            if grown == visited:  # only a move onto a visited node can repeat a state
                guard.see(key, hunt)
            visited = grown
        return cost, moves, spent


def _run_policy(
    instance: Instance, policy: Policy, movement: str, arr: np.ndarray, ids: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = len(arr)
    cost = np.empty(n)
    visits = np.empty(n, dtype=np.int64)
    spent = np.empty(n)
    rows = arr.tolist()
    if not policy.deterministic:
        for h, row in enumerate(rows):
            rec = run_hunt(instance, policy, tuple(row), movement)
            cost[h], visits[h], spent[h] = rec.cost, rec.visits, rec.decision_time_s
        return cost, visits, spent
    memo = Memo(instance, policy, movement)
    # distinct arrangements: found-masks built once each; clairvoyant policies told once each
    order = np.argsort(ids, kind="stable") if policy.clairvoyant else range(n)
    last_id: Any = None
    masks: dict[Any, dict[int, int]] = {}
    for h in order:
        aid = ids[h]
        found = masks.get(aid)
        if found is None:
            found = masks[aid] = found_masks(instance, rows[h])
        if policy.clairvoyant and aid != last_id:
            policy.reveal(tuple(rows[h]))
            memo.forget_decisions()
            last_id = aid
        cost[h], visits[h], spent[h] = memo.hunt(found, h)
    return cost, visits, spent


# ---------------------------------------------------------------------- front door
SKIPPED = (ShOptError, ImportError)
"""What ``on_error="skip"`` skips: a policy that refuses the instance, fails a check, loops,
or needs an optional dependency that is missing."""


def simulate(
    instance: Instance,
    policies: str | Policy | Iterable[str | Policy],
    n_hunts: int | None = None,
    seed: int | np.random.SeedSequence | None = None,
    movement: str = "direct",
    arrangements: str | Sequence[Sequence[int]] | None = None,
    *,
    on_error: str = "raise",
) -> pd.DataFrame:
    """Run every policy on the same hunts and return one row per hunt and policy.

    Parameters
    ----------
    instance
        The instance.
    policies
        Registry names, policies, policy classes, or ``"all"`` (every registered policy), as
        :func:`sh_opt.policies.resolve` reads them.
    n_hunts
        Number of hunts to sample (required unless ``arrangements`` is given).
    seed
        Seed of the run: of the arrangement sampler (:func:`sample_arrangements`; same seed,
        same rows) and of each policy's generator (:func:`sh_opt.hunt.policy_rng`).
    movement
        ``"direct"`` or ``"walk"`` (see :mod:`sh_opt.hunt`).
    arrangements
        ``None`` to sample from the prior; ``"stored"`` for the instance's stored arrangements
        (e.g. the robot runs), one hunt each; or a sequence of placement-index tuples.
    on_error
        ``"raise"`` (default): the first policy that fails stops the run. ``"skip"``: a policy
        that fails (:data:`SKIPPED`) is left out and its message kept in
        ``df.attrs["skipped"]`` (``{name: message}``); the others run on the same hunts.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS`: ``instance`` (name), ``policy``, ``movement``, ``hunt``
        (0-based; the same hunt number is the same arrangement for every policy),
        ``arrangement`` (id, see :func:`arrangement_ids`), ``cost`` (travel cost until the last
        object is found), ``visits`` (moves), ``decision_time_s`` (see the module docstring).
        ``df.attrs`` holds ``seed`` (the sampler's entropy), ``method`` ("monte-carlo") and
        ``skipped``.

    Raises
    ------
    sh_opt.limits.LimitError
        If the hunts' arrays would not fit in the memory budget (before any work).

    Examples
    --------
    >>> import sh_opt
    >>> inst = sh_opt.Instance.from_matrix([[0, 2], [2, 0]], {"mug": {"0": 0.5, "1": 0.5}})
    >>> df = sh_opt.simulate(inst, ["proximity"], n_hunts=1000, seed=1)
    >>> sorted(df.cost.unique().tolist())
    [0.0, 2.0]
    """
    from .limits import check_hunts

    check_movement(movement)
    if on_error not in ("raise", "skip"):
        raise ValueError(f"on_error must be 'raise' or 'skip', got {on_error!r}")
    pols = resolve(policies)
    if (arrangements is None and isinstance(n_hunts, (int, np.integer))
            and not isinstance(n_hunts, bool) and n_hunts > 0):
        # arrangements, their ids and found-masks, and one row per policy: refused up front
        check_hunts(int(n_hunts), 8 * instance.n_objects + 300 + ROW_BYTES * len(pols))
    ss = seed_sequence(seed)
    arr = _resolve_arrangements(instance, n_hunts, ss, arrangements)
    ids = arrangement_ids(instance, arr)
    frames = []
    skipped: dict[str, str] = {}
    for policy in pols:
        try:
            prepare_policy(policy, instance, policy_rng(ss, policy.name))
            cost, visits, spent = _run_policy(instance, policy, movement, arr, ids)
        except SKIPPED as exc:
            if on_error == "raise":
                raise
            skipped[policy.name] = str(exc)
            continue
        frames.append(
            pd.DataFrame(
                {
                    "instance": instance.name,
                    "policy": policy.name,
                    "movement": movement,
                    "hunt": np.arange(len(arr), dtype=np.int64),
                    "arrangement": ids,
                    "cost": cost,
                    "visits": visits,
                    "decision_time_s": spent,
                },
                columns=list(COLUMNS),
            )
        )
    df = (pd.concat(frames, ignore_index=True) if frames
          else pd.DataFrame({c: [] for c in COLUMNS}, columns=list(COLUMNS)))
    df.attrs.update(
        method="monte-carlo", seed=ss.entropy if arrangements is None else None,
        arrangements="sampled" if arrangements is None else "given", skipped=skipped,
    )
    return df
