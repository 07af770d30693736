"""The closed-loop ("skip") cost of an a-priori order, and its local search, for one instance.

An a-priori order ``π`` of the candidates is followed as the robot goes: a node that can show no
unfound object when its turn comes is skipped (``salesman-replan`` and ``mcts``'s ``plan``
leaves skip it too), and the hunt stops when everything is found. Its expected cost,

.. math:: S(\\pi) = E\\Big[\\sum_{t:\\ \\pi_t \\text{ useful}} e(\\text{last useful before } t,
          \\pi_t)\\Big],

is the probabilistic TSP's objective (Jaillet 1988) for this hunt. It differs from the
*open-loop* cost (``formulations/anytime.md`` §2), which pays every arc of ``π`` while
anything is unfound: on the TPP-derived hunts nearly every object is unfound until late, so the
open-loop cost is nearly the length of the whole order, while the skip cost counts only the
nodes still worth a visit when reached. It is estimated on ``n`` arrangements drawn from the
belief by inverse CDF of one matrix of uniforms (:func:`~sh_opt.policies._order_kernels.
draw_placements`), compiled (:func:`~sh_opt.policies._order_kernels.skip_cost`), and improved
by insertion and 2-opt moves with neighbour lists scored on those same arrangements
(:func:`~sh_opt.policies._order_kernels.improve_skip`).

No Bayes' rule here: the posterior is the belief's (``placement_posterior``).
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief
from ..instance import Instance

__all__ = ["SkipOrder"]


class SkipOrder:
    """Skip costs and skip-cost local search on one instance (arrays built once).

    Parameters
    ----------
    instance
        The instance.
    """

    def __init__(self, instance: Instance) -> None:
        t = instance.tables
        n_pl = len(t.obj)
        self.instance = instance
        self.cost = np.ascontiguousarray(instance.cost, dtype=float)
        sizes = np.array([len(x) for x in t.node_placements], dtype=np.int64)
        self.np_ptr = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.np_pl = (np.concatenate(t.node_placements).astype(np.int64) if sizes.sum()
                      else np.zeros(0, dtype=np.int64))
        inc_pl = np.asarray(t.inc_pl, dtype=np.int64)
        order = np.argsort(inc_pl, kind="stable")
        self.pl_ptr = np.searchsorted(inc_pl[order], np.arange(n_pl + 1)).astype(np.int64)
        self.pl_node = np.ascontiguousarray(np.asarray(t.inc_node, dtype=np.int64)[order])
        self.pl_obj = np.ascontiguousarray(t.obj, dtype=np.int64)
        self.obj_first = np.append(np.asarray(t.first, dtype=np.int64), n_pl).astype(np.int64)
        self.n_objects = instance.n_objects

    def samples(self, belief: Belief, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(col, truepl)``: each object's column (-1: found) and the arrangements of the
        unfound ones that the uniforms ``u`` (rows: samples, one column per object) give
        under ``belief``."""
        from . import _order_kernels as kern

        unf = np.array(belief.unfound, dtype=np.int64)
        col = np.full(self.n_objects, -1, dtype=np.int64)
        col[unf] = np.arange(len(unf))
        truepl = kern.draw_placements(belief.placement_posterior, self.obj_first, unf,
                                      np.ascontiguousarray(u, dtype=float))
        return col, truepl

    def _arrays(self, belief: Belief, col: np.ndarray, truepl: np.ndarray) -> tuple:
        return (int(belief.node), self.cost, self.np_ptr, self.np_pl, self.pl_ptr,
                self.pl_node, belief.placement_posterior, col, self.pl_obj, truepl)

    def value(self, belief: Belief, order: np.ndarray, u: np.ndarray) -> float:
        """Estimated skip cost of ``order`` (node indices, every candidate once) from
        ``belief`` on the arrangements of ``u``."""
        from . import _order_kernels as kern

        col, truepl = self.samples(belief, u)
        return float(kern.skip_cost(np.ascontiguousarray(order, dtype=np.int64),
                                    *self._arrays(belief, col, truepl)))

    def improve(self, belief: Belief, order: np.ndarray, u: np.ndarray, max_scans: int,
                n_neighbours: int, horizon: int = 0) -> tuple[np.ndarray, float]:
        """``order`` improved on its skip cost (insertion and 2-opt moves, see
        :func:`~sh_opt.policies._order_kernels.improve_skip`); the order and its cost."""
        from . import _order_kernels as kern

        col, truepl = self.samples(belief, u)
        out, value, _, _ = kern.improve_skip(np.ascontiguousarray(order, dtype=np.int64),
                                             *self._arrays(belief, col, truepl), max_scans,
                                             n_neighbours, horizon)
        return out, float(value)
