"""A stand-alone lower bound on the Bayes-optimal expected cost of a hunt: ``sh_opt.bound``.

:func:`bound` runs the methods that fit the instance and returns the tightest, as a
:class:`BoundResult`. Every certified method is a proved lower bound on the optimum
(``formulations/optimal.md``, "The stand-alone bound"):

``search``
    The branch-and-bound of :func:`sh_opt.solve` run for its lower bound only (ascending
    targets, no policy evaluation) within the time limit: its root value is certified whether
    or not the search finished. Status ``optimal`` if it proved the optimum, else the limit.
    Fits instances the exact solver can represent (at most 62 bits of state).
``perfect-information``
    The expected cost of the clairvoyant robot, computed exactly: by the solver's Held-Karp
    tables when they cover every object (the root bound of ``search`` is then at least this),
    else by enumerating the arrangements (at most 4,096) with the covering-path solver.
``pair`` and ``distance``
    Closed-form expectations (any size, certified, cheap, weaker).
``perfect-information-sampled``
    The mean of the clairvoyant cost over sampled arrangements (any size): **sampled**, with a
    95% confidence interval (``ci95_low``, ``ci95_high``); it is an unbiased estimate of a lower
    bound, not a certified one, and is reported only when it exceeds every certified bound.

>>> import sh_opt
>>> inst = sh_opt.Instance.from_matrix(
...     [[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"mug": {"1": 0.5, "2": 0.5}})
>>> res = sh_opt.exact.bound(inst, time_limit=5)
>>> res.lower_bound, res.method, res.status.value
(1.5, 'search', 'optimal')
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import PolicyError
from ..hunt import check_movement
from ..instance import Instance
from ..status import SolveStatus
from ._problem import SearchConfig

__all__ = ["BoundResult", "bound", "BOUND_METHODS"]

#: The methods, tightest first where several fit (see the module docstring).
BOUND_METHODS = ("search", "perfect-information", "pair", "distance",
                 "perfect-information-sampled")
#: Default memo limit of the search (bytes).
_MAX_MEMORY_BYTES = 2 << 30
#: Ascending targets: each run asks "is the optimum at least lower * (1 + step)?".
_FIRST_STEP = 0.01
_Z95 = 1.959963984540054
#: Enumerate the arrangements for the perfect-information bound up to this many.
_ENUMERATE_MAX = 4096
#: Share of the time limit for the clairvoyant cost when a search follows.
_PI_SHARE = 0.2


@dataclass(frozen=True)
class BoundResult:
    """A lower bound on the optimal expected cost of one hunt (see :func:`bound`).

    Attributes
    ----------
    instance : str
        Name of the instance.
    lower_bound : float
        The tightest bound found (certified unless ``sampled``).
    method : str
        The method that gave it (one of :data:`BOUND_METHODS`).
    runtime_s : float
        Wall time of the call.
    status : SolveStatus
        ``optimal`` if the bound is the proved optimum; the limit (``time-limit``,
        ``memory-limit``) that stopped the search; ``feasible`` if no search ran (closed-form
        or sampled bounds only).
    sampled : bool
        Whether ``lower_bound`` is a Monte-Carlo estimate (then with its 95% interval).
    ci95_low, ci95_high : float or None
        The 95% confidence interval of a sampled bound; ``None`` for a certified one.
    n_samples : int
        Arrangements sampled (0 unless sampled).
    bounds : dict
        Every method's value (certified ones, and the sampled mean if computed).
    states_expanded : int
        Search expansions (0 if no search ran).
    """

    instance: str
    lower_bound: float
    method: str
    runtime_s: float
    status: SolveStatus
    sampled: bool = False
    ci95_low: float | None = None
    ci95_high: float | None = None
    n_samples: int = 0
    bounds: dict[str, float] = field(default_factory=dict)
    states_expanded: int = 0

    def __post_init__(self) -> None:
        if not math.isfinite(self.lower_bound) or self.lower_bound < 0:
            raise ValueError(f"lower_bound = {self.lower_bound} must be finite and >= 0")
        if self.runtime_s < 0:
            raise ValueError(f"runtime_s = {self.runtime_s} < 0 not understood")
        if self.method not in BOUND_METHODS:
            raise ValueError(f"method {self.method!r} is not one of {BOUND_METHODS}")
        if self.sampled != (self.ci95_low is not None):
            raise ValueError("a sampled bound has a confidence interval, a certified one none")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types, the names of ``formulations/vocabulary.md``."""
        return {
            "instance": self.instance,
            "lower_bound": self.lower_bound,
            "method": self.method,
            "status": self.status.value,
            "sampled": self.sampled,
            "ci95_low": self.ci95_low,
            "ci95_high": self.ci95_high,
            "n_samples": self.n_samples,
            "runtime_s": self.runtime_s,
            "states_expanded": self.states_expanded,
            "bounds": dict(self.bounds),
        }

    def __repr__(self) -> str:
        ci = f", ci95=[{self.ci95_low:.6g}, {self.ci95_high:.6g}]" if self.sampled else ""
        return (f"BoundResult({self.instance!r}, lower_bound={self.lower_bound:.6g}, "
                f"method={self.method!r}, status={self.status.value!r}{ci}, "
                f"runtime_s={self.runtime_s:.3g})")


def bound(
    instance: Instance,
    time_limit: float | None = 60.0,
    *,
    movement: str = "direct",
    seed: int | None = 0,
    max_memory_bytes: int | None = _MAX_MEMORY_BYTES,
    max_states: int | None = None,
    n_samples: int = 2000,
    config: SearchConfig | None = None,
) -> BoundResult:
    """The tightest lower bound on the optimal expected cost that fits within the limits.

    Parameters
    ----------
    instance : Instance
        The hunt.
    time_limit : float or None
        Wall-time limit in seconds for the whole call (``None``: the search runs to the proved
        optimum, which may take very long on large hunts).
    movement : str
        ``"direct"`` or ``"walk"``: the optimum, and so every bound, is the same under both.
    seed : int or None
        Seed of the arrangements sampled by ``perfect-information-sampled``.
    max_memory_bytes : int or None
        Limit on the search's memo table.
    max_states : int or None
        Limit on the search's expansions (machine-independent).
    n_samples : int
        Most arrangements sampled where the clairvoyant cost is estimated.
    config : SearchConfig or None
        Search settings, as in :func:`sh_opt.solve` (default: the measured best).

    Returns
    -------
    BoundResult

    Raises
    ------
    ValueError
        For a negative or NaN limit or an unknown movement.
    """
    check_movement(movement)
    for name, lim in (("time_limit", time_limit), ("max_states", max_states),
                      ("max_memory_bytes", max_memory_bytes)):
        if lim is not None and not lim >= 0:
            raise ValueError(f"{name} = {lim} not understood; expected a number >= 0.")
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    bounds: dict[str, float] = {}
    status = SolveStatus.FEASIBLE
    expanded = 0
    try:
        from ._problem import Problem
        from .solve import _with_memory

        prob = Problem(instance, config=_with_memory(config, max_memory_bytes))
    except PolicyError:
        prob = None
    if prob is not None:
        bounds.update(_root_bounds(prob))
    else:
        bounds.update(_closed_form_bounds(instance))
    sampled = None
    if "perfect-information" not in bounds:
        # the clairvoyant cost first (enumerated, else sampled), within a share of the time
        # when a search follows
        share = None if deadline is None else (
            deadline if prob is None else t0 + _PI_SHARE * (deadline - t0))
        exact_pi = _enumerated_offline(instance, share)
        if exact_pi is not None:
            bounds["perfect-information"] = exact_pi
        else:
            sampled = _sampled_offline(instance, share, seed, n_samples)
    if prob is not None:
        prob.ensure_tables(None if deadline is None else 0.5 * (deadline - time.perf_counter()))
        value, status, expanded = _search_bound(prob, deadline, max_memory_bytes, max_states)
        bounds["search"] = value
    best_method = max(bounds, key=lambda m: (bounds[m], -BOUND_METHODS.index(m)))
    best = bounds[best_method]
    if status is SolveStatus.OPTIMAL:
        sampled = None
    if sampled is not None:
        mean, half, n = sampled
        bounds["perfect-information-sampled"] = mean
        if mean > best:
            return BoundResult(instance.name, mean, "perfect-information-sampled",
                               time.perf_counter() - t0, status, True, mean - half, mean + half,
                               n, bounds, expanded)
    return BoundResult(instance.name, best, best_method, time.perf_counter() - t0, status,
                       bounds=bounds, states_expanded=expanded)


def _root_bounds(prob) -> dict[str, float]:
    """The closed-form bounds at the root (after the free look at the start), exactly."""
    from . import _kernel as K
    from .bounds import distance_bound, offline_bound, pair_bound

    pb, sc = prob.pb, prob.sc
    inst = prob.instance
    cur = prob.local[inst.start]
    pl_nodes = [tuple(prob.local[g] for g in p.nodes) for o in inst.objects for p in o.placements]
    post0 = pb.pl_prob.copy()
    totals = {"perfect-information": 0.0, "pair": 0.0, "distance": 0.0}
    covered_all = True
    for p, found, _ in _start_outcomes_py(inst, pl_nodes, cur, post0, pb.pl_obj):
        post = np.zeros(len(post0))
        K.mask_posterior(pb.pl_obj, pb.pl_prob, pb.pl_mask, np.int64(1 << cur), np.int64(found),
                         sc.mass, post)
        h, covered = offline_bound(cur, post, found, pb.cost, pb.hk, pb.stride, pb.obj_first,
                                   pb.obj_count, pb.pl_node, pb.max_arrangements, sc.lst, sc.cnt,
                                   sc.idx, sc.pos)
        covered_all &= bool(covered)
        totals["perfect-information"] += p * h
        totals["pair"] += p * pair_bound(cur, post, pb.obj_first, pb.obj_count, pb.pair_path,
                                         found, inst.n_objects)
        totals["distance"] += p * distance_bound(cur, post, pb.pl_obj, pb.pl_dist, found,
                                                 inst.n_objects, sc.sort_buf, sc.cdf)
    if not covered_all:
        del totals["perfect-information"]
    return totals


def _search_bound(prob, deadline, max_memory_bytes, max_states):
    """Certified lower bound by the branch-and-bound search, ascending targets."""
    from ._deadline import Deadline

    with Deadline(deadline) as timer:  # stops a kernel call at the deadline (C_STOP)
        return _search_bound_runs(prob, timer, max_memory_bytes, max_states)


def _search_bound_runs(prob, timer, max_memory_bytes, max_states):
    """The runs of :func:`_search_bound` under the armed ``timer``."""
    from . import _kernel as K
    from ._problem import _Table

    deadline = timer.at
    memo = _Table()
    timer.arm(memo.ctr)
    cur = prob.local[prob.instance.start]
    memo_limit = None if max_memory_bytes is None else max_memory_bytes - prob.nbytes
    lower, step, chunk, rate = 0.0, _FIRST_STEP, 1 << 14, None
    status = None
    while status is None:
        ctr = memo.ctr
        allowed = chunk
        if max_states is not None:
            allowed = min(allowed, max_states - int(ctr[K.C_EXPANDED]))
        if deadline is not None:
            left = deadline - time.perf_counter()
            if left <= 0:
                allowed = 0
            elif rate:
                allowed = min(allowed, int(rate * left) + 1)
        ctr[K.C_MAX_EXPAND] = ctr[K.C_EXPANDED] + max(allowed, 0)
        ctr[K.C_ABORT] = 0
        target = max(lower * (1 + step), lower + 1e-9) if lower > 0 else np.inf
        if lower == 0 and max_states is None and deadline is None:
            target = np.inf
        elif lower == 0:
            target = 1e-300  # the first run only computes the root's bound
        t1, e1 = time.perf_counter(), int(ctr[K.C_EXPANDED])
        value, exact = K.search(cur, 0, 0, target, 0, True, prob.pb, memo.arrays, prob.sc, ctr)
        if ctr[K.C_FULL]:
            if memo_limit is None or 3 * memo.nbytes <= memo_limit:
                memo.grow()
                continue
            lower = max(lower, value)
            status = SolveStatus.MEMORY_LIMIT
            break
        rate = (int(ctr[K.C_EXPANDED]) - e1) / max(time.perf_counter() - t1, 1e-6)
        if exact:
            return float(value), SolveStatus.OPTIMAL, int(ctr[K.C_EXPANDED])
        lower = max(lower, float(value))
        if ctr[K.C_ABORT]:
            chunk *= 2
            step = max(step / 2, 1e-4)
            if max_states is not None and ctr[K.C_EXPANDED] >= max_states:
                status = SolveStatus.STATE_LIMIT
            elif timer.passed:
                status = SolveStatus.TIME_LIMIT
        elif value >= target:
            step *= 1.5
    return float(lower), status, int(memo.ctr[K.C_EXPANDED])


def _closed_form_bounds(instance: Instance) -> dict[str, float]:
    """Pair and distance bounds at the root of an instance too large for the solver (an exact
    expectation over what the free look at the start shows)."""
    from .bounds import placement_tables

    nodes = sorted(instance.support | {instance.start})
    local = {g: i for i, g in enumerate(nodes)}
    cost = np.ascontiguousarray(instance.cost[np.ix_(nodes, nodes)])
    pl_nodes = [tuple(local[g] for g in p.nodes) for o in instance.objects for p in o.placements]
    t = instance.tables
    start = local[instance.start]
    post = t.prob.astype(np.float64).copy()
    obj = t.obj.astype(np.int64)
    pl_dist, pair_path = placement_tables(cost, pl_nodes)
    dist_total = pair_total = 0.0
    for p, found, cond in _start_outcomes_py(instance, pl_nodes, start, post, obj):
        dist_total += p * _distance_py(start, cond, obj, pl_dist, found, instance.n_objects)
        pair_total += p * _pair_py(start, cond, obj, pair_path, found, instance.n_objects)
    return {"pair": pair_total, "distance": dist_total}


def _start_outcomes_py(instance, pl_nodes, start, post, obj):
    """(probability, found mask, posterior) of each outcome of the look at the start."""
    n_obj = instance.n_objects
    seen = [j for j, ns in enumerate(pl_nodes) if start in ns]
    q = np.zeros(n_obj)
    for j in seen:
        q[obj[j]] += post[j]
    outs = [(1.0, 0)]
    for k in range(n_obj):
        if q[k] <= 0:
            continue
        if q[k] >= 1.0 - 1e-15:
            outs = [(p, f | (1 << k)) for p, f in outs]
        else:
            outs = [(p * q[k], f | (1 << k)) for p, f in outs] + [(p * (1 - q[k]), f)
                                                                  for p, f in outs]
    res = []
    for p, found in outs:
        cond = post.copy()
        for k in range(n_obj):
            sel = obj == k
            if (found >> k) & 1:
                cond[sel] = 0.0
                continue
            for j in seen:
                if obj[j] == k:
                    cond[j] = 0.0
            s = cond[sel].sum()
            if s > 0:
                cond[sel] /= s
        res.append((p, found, cond))
    return res


def _distance_py(cur, post, obj, pl_dist, found, n_obj) -> float:
    """:func:`sh_opt.exact.bounds.distance_bound` in numpy (any size)."""
    live = np.flatnonzero(post > 0)
    if len(live) == 0:
        return 0.0
    order = live[np.argsort(pl_dist[cur, live], kind="stable")]
    cdf = np.zeros(n_obj)
    unfound = [k for k in range(n_obj) if not (found >> k) & 1]
    g_old = total = 0.0
    for j in order:
        cdf[obj[j]] += post[j]
        g = float(np.prod(np.minimum(cdf[unfound], 1.0)))
        total += pl_dist[cur, j] * (g - g_old)
        g_old = g
    return total


def _pair_py(cur, post, obj, pair_path, found, n_obj) -> float:
    """:func:`sh_opt.exact.bounds.pair_bound` in numpy (any size)."""
    best = 0.0
    idx = [np.flatnonzero((obj == k) & (post > 0)) for k in range(n_obj)]
    for a in range(n_obj):
        if (found >> a) & 1 or len(idx[a]) == 0:
            continue
        for b in range(a + 1, n_obj):
            if (found >> b) & 1 or len(idx[b]) == 0:
                continue
            s = float(post[idx[a]] @ pair_path[cur][np.ix_(idx[a], idx[b])] @ post[idx[b]])
            best = max(best, s)
    return best


def _enumerated_offline(instance, deadline, cap: int = _ENUMERATE_MAX):
    """The expected clairvoyant cost by enumeration of the arrangements (certified), or
    ``None`` if there are more than ``cap`` or the time runs out."""
    from ..routing import RoutingError, offline_optimal_cost

    if instance.n_arrangements > cap:
        return None
    total = 0.0
    for arr, p in instance.all_arrangements():
        if deadline is not None and time.perf_counter() >= deadline:
            return None
        try:
            total += p * offline_optimal_cost(instance, arr)
        except RoutingError:
            return None
    return total


def _sampled_offline(instance, deadline, seed, n_samples):
    """Mean clairvoyant cost over sampled arrangements, its 95% half-width and count."""
    from ..routing import RoutingError, offline_optimal_cost

    rng = np.random.default_rng(seed)
    probs = [np.array([p.prob for p in o.placements]) for o in instance.objects]
    costs = []
    for _ in range(n_samples):
        if deadline is not None and time.perf_counter() >= deadline:
            break
        arr = tuple(int(rng.choice(len(p), p=p / p.sum())) for p in probs)
        try:
            costs.append(offline_optimal_cost(instance, arr))
        except RoutingError:
            return None
    if len(costs) < 2:
        return None
    x = np.asarray(costs)
    return float(x.mean()), float(_Z95 * x.std(ddof=1) / math.sqrt(len(x))), len(x)
