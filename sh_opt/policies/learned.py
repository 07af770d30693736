"""``learned``: a policy trained once, by imitation of the Bayes optimum, for unseen instances.

The paper's stated future work is a learned policy that generalises across environments. This
one is trained once (:mod:`sh_opt.rl.imitation`) on random paper-rule instances of 8-30 nodes
and applied to any instance without retraining. At a belief it scores every candidate node
(``p_any > 0``) with a small permutation-equivariant network and moves to the best:

1. per-candidate belief features (:func:`features`): ``p_any``, the sum and maximum over the
   unfound objects of the probability of seeing each, the travel cost from the current node,
   the mean and minimum cost to the other candidates (costs divided by the mean cost from the
   current node to the candidates, so the features do not depend on the map's unit), the
   ``p_any`` / cost ratio, the ranks of cost and ratio, the number of objects certain to be
   there, and two global features (``1 / #candidates``, ``1 / #unfound objects``);
2. an input layer, then two attention layers over the candidates whose attention logits carry
   a learned penalty on the (scaled) travel cost between the two candidates, so each node's
   score depends on what lies near it;
3. a linear read-out per candidate; the arg-max goes through :func:`~sh_opt.policies.select`
   (ties: lower travel cost, then lower node index), in :func:`decide`.

Inference is NumPy only, from the weights shipped in ``sh_opt/data/learned_policy.npz`` (no
PyTorch needed): the decision is a function of ``belief.key`` (``deterministic = True``), so
:func:`sh_opt.evaluate` scores the policy exactly. ``formulations/learned.md`` gives the
training command and the measured quality: on unseen instances it is 0.7-5% above the optimum
on average, better than ``prob-prox`` and ``salesman``, but ``bayes-open-loop`` is better and
faster on the measured families, so the policy is marked ``reference`` (left out of ``all``;
ask for it by name).

>>> import sh_opt
>>> inst = sh_opt.Instance.from_matrix(
...     [[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"mug": {"1": 0.5, "2": 0.5}})
>>> sh_opt.evaluate(inst, "learned").expected_cost   # node 1 first, then node 2 half the time
1.5
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from .base import Policy, register, select

__all__ = [
    "LearnedPolicy", "features", "scores", "decide", "load_weights", "N_FEATURES", "WEIGHTS_FILE",
]

N_FEATURES = 13
"""Length of a candidate's feature vector (:func:`features`)."""

WEIGHTS_FILE = "learned_policy.npz"
"""Name of the shipped weights inside the ``sh_opt.data`` package folder."""

_RATIO_EPS = 0.05  # scaled cost added in the p_any / cost ratio (a node at cost 0 stays finite)


def features(belief: Belief) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The candidates of a belief, their feature matrix and their scaled cost matrix.

    Parameters
    ----------
    belief
        A belief of a hunt that is not over.

    Returns
    -------
    cand : numpy.ndarray
        The candidate nodes (``belief.candidates``), in node order, length ``k``.
    x : numpy.ndarray
        ``(k, N_FEATURES)`` float64 features, columns as in the module docstring.
    dist : numpy.ndarray
        ``(k, k)`` travel costs between the candidates divided by the same cost scale.
    """
    inst = belief.instance
    cand = belief.candidates
    k = len(cand)
    if k == 0:
        raise PolicyError("no node is worth visiting, but the hunt is not over")
    cost = inst.cost
    c = cost[belief.node, cand].astype(float)
    d = cost[np.ix_(cand, cand)].astype(float)
    finite = np.concatenate([c[np.isfinite(c)], d[np.isfinite(d)]])
    big = 10.0 * float(finite.max(initial=1.0))
    c = np.where(np.isfinite(c), c, big)
    d = np.where(np.isfinite(d), d, big)
    scale = float(c.mean())
    if not scale > 0:
        scale = float(d.mean()) if d.mean() > 0 else 1.0
    cs, ds = c / scale, d / scale
    prob = belief.node_prob[:, cand]
    unfound = max(len(belief.unfound), 1)
    pa = belief.p_any[cand]
    ratio = pa / (cs + _RATIO_EPS)
    ratio = ratio / ratio.max()
    if k > 1:
        off = ds + np.diag(np.full(k, np.inf))
        d_min = off.min(axis=1)
        d_mean = (ds.sum(axis=1)) / (k - 1)
    else:
        d_min = d_mean = np.zeros(1)
    denom = max(k - 1, 1)
    rank_c = np.argsort(np.argsort(cs, kind="stable"), kind="stable") / denom
    rank_r = np.argsort(np.argsort(-ratio, kind="stable"), kind="stable") / denom
    x = np.column_stack([
        pa, prob.sum(axis=0), prob.max(axis=0), cs, ratio, d_mean, d_min, rank_c, rank_r,
        (prob >= 1 - 1e-9).sum(axis=0), np.full(k, 1.0 / k), np.full(k, 1.0 / unfound),
        cs - cs.min(),
    ])
    return cand, x, ds


def _softplus(z: np.ndarray | float) -> np.ndarray:
    return np.logaddexp(0.0, z)


def scores(weights: dict[str, np.ndarray], x: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """The network's score of every candidate (NumPy forward pass; higher is better).

    Parameters
    ----------
    weights
        Arrays as saved by :func:`sh_opt.rl.imitation.save_weights`.
    x, dist
        As returned by :func:`features`.
    """
    h = (x - weights["mean"]) / weights["std"]
    h = np.maximum(h @ weights["w_in"] + weights["b_in"], 0.0)
    d = h.shape[1]
    for layer in range(int(weights["n_layers"])):
        p = f"l{layer}_"
        q = h @ weights[p + "wq"]
        kk = h @ weights[p + "wk"]
        v = h @ weights[p + "wv"]
        logits = q @ kk.T / np.sqrt(d) - _softplus(weights[p + "beta"]) * dist
        logits = logits - logits.max(axis=1, keepdims=True)
        att = np.exp(logits)
        att = att / att.sum(axis=1, keepdims=True)
        msg = att @ v
        h = h + np.maximum(np.concatenate([h, msg], axis=1) @ weights[p + "w"]
                           + weights[p + "b"], 0.0)
    return h @ weights["w_out"] + weights["b_out"]


def decide(weights: dict[str, np.ndarray], belief: Belief) -> int:
    """The node of highest score (the policy's decision; training rolls out the same rule)."""
    cand, x, dist = features(belief)
    if len(cand) == 1:
        return int(cand[0])
    s = scores(weights, x, dist)
    return select(cand, -s, belief.instance.cost[belief.node, cand])


@lru_cache(maxsize=8)
def _load(path: str | None) -> dict[str, np.ndarray]:
    if path is None:
        ref = resources.files("sh_opt") / "data" / WEIGHTS_FILE
        with resources.as_file(ref) as p:
            return _read(Path(p))
    return _read(Path(path))


def _read(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise PolicyError(f"learned-policy weights not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as data:
            w = {k: np.asarray(data[k], dtype=float) for k in data.files
                 if not k.startswith("meta_")}
    except (OSError, ValueError) as exc:
        raise PolicyError(f"{path}: not a learned-policy weights file ({exc})") from exc
    need = {"mean", "std", "w_in", "b_in", "n_layers", "w_out", "b_out"}
    missing = sorted(need - set(w))
    if missing:
        raise PolicyError(f"{path}: weights file lacks the arrays {missing}")
    if w["mean"].shape != (N_FEATURES,):
        raise PolicyError(f"{path}: field 'mean' has shape {w['mean'].shape}, "
                          f"expected ({N_FEATURES},)")
    return w


def load_weights(path: str | Path | None = None) -> dict[str, np.ndarray]:
    """The network weights: the shipped ones (``path=None``) or those of an ``.npz`` file.

    Raises
    ------
    PolicyError
        If the file is missing or is not a weights file (the message names it).
    """
    return _load(None if path is None else str(path))


@register
class LearnedPolicy(Policy):
    """Candidate scorer trained by imitation of the Bayes-optimal policy (see the module).

    Parameters
    ----------
    weights : str or None
        Path of an ``.npz`` weights file from :mod:`sh_opt.rl.imitation`; ``None`` (default):
        the weights shipped with sh_opt.
    """

    name = "learned"
    reference = True  # measured: does not earn its place (formulations/learned.md)

    def __init__(self, weights: str | None = None) -> None:
        self.weights = weights

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        self.weights_ = load_weights(self.weights)
        super().prepare(instance, rng)

    def choose(self, belief: Belief) -> int:
        if self.instance_ is None or belief.instance is not self.instance_:
            raise PolicyError("policy 'learned' was not prepared for this instance; "
                              "call prepare(instance) first")
        return decide(self.weights_, belief)

    def info(self) -> dict[str, Any]:
        return {"weights": self.weights or f"sh_opt/data/{WEIGHTS_FILE}"}
