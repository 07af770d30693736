"""Knowledge base -> prior: the posterior mean of a Dirichlet over each object's locations.

This module is pure (numbers and :class:`sh_opt.Instance` only; no database, no web).

The model
---------
For one object in one environment the *categories* are where the object can be: the
placements of the environment's typed-in prior (usually single nodes; a placement is a set of
nodes the object is visible from at once), plus a single-node category for every node that no
typed-in placement covers (so a find where nobody expected the object still counts). An object
without a typed-in prior (a task for an object the instance does not list) has one category
per node: the paper's appendix ("Acquiring the object distribution") starts the robot with a
uniform distribution of every object over all nodes.

The unknown location distribution ``theta`` gets the Dirichlet prior
``Dir(alpha)``, ``alpha_k = s * p_k``, where ``p`` is the typed-in prior (``1/n`` per node
where there is none) and ``s > 0`` the environment's *strength*: the prior weighs as much as
``s`` verified finds. Each verified find at node ``v`` adds one count ``c_k`` to the category
containing ``v`` (split equally if several typed-in placements contain ``v``); unverified and
rejected proofs add nothing. The Dirichlet is conjugate to these categorical observations, so
the posterior is ``Dir(alpha + c)`` and the prior handed to the planners is its mean

    E[theta_k | c] = (s * p_k + c_k) / (s + C),    C = sum_k c_k.

With no finds it is the typed-in prior; as finds accumulate it tends to the empirical
frequencies (the weight of the typed-in prior is ``s / (s + C)``). The default ``s = 2``
(:data:`sh_opt.service.config.DEFAULT_STRENGTH`) lets two or three verified finds outweigh a
guess typed in by hand, which suits the paper's lab where people type rough priors; an
environment whose priors come from a survey should get a larger strength.

Categories whose mean is zero (no typed-in mass and no find) are left out of the exported
instance, so its placements are exactly the places the object can be.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["ObjectKnowledge", "object_knowledge", "posterior_instance"]


@dataclass(frozen=True)
class ObjectKnowledge:
    """One object's Dirichlet: categories, pseudo-counts, verified counts and posterior mean.

    Attributes
    ----------
    name
        Object name.
    categories
        Each a tuple of node names (a placement).
    pseudo
        ``alpha_k = strength * p_k``.
    counts
        Verified finds credited to each category.
    mean
        The posterior mean ``(alpha_k + c_k) / (strength + C)``.
    """

    name: str
    categories: tuple[tuple[str, ...], ...]
    pseudo: tuple[float, ...]
    counts: tuple[float, ...]
    mean: tuple[float, ...]

    def node_probabilities(self) -> dict[str, float]:
        """Probability that the object is seen from each node (a placement's nodes share it)."""
        out: dict[str, float] = {}
        for cat, m in zip(self.categories, self.mean, strict=True):
            for v in cat:
                out[v] = out.get(v, 0.0) + m
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain structure (for the REST API and the pages)."""
        return {
            "name": self.name,
            "categories": [list(c) for c in self.categories],
            "pseudo": list(self.pseudo),
            "counts": list(self.counts),
            "mean": list(self.mean),
            "nodes": self.node_probabilities(),
        }


def object_knowledge(
    name: str,
    nodes: Sequence[str],
    placements: Iterable[tuple[Sequence[str], float]] | None,
    finds: Mapping[str, float],
    strength: float,
) -> ObjectKnowledge:
    """The Dirichlet posterior of one object (see the module docstring for the maths).

    Parameters
    ----------
    name
        Object name (for messages).
    nodes
        Every node of the map.
    placements
        The typed-in prior as ``(node names, probability)``; ``None`` for none (uniform).
    finds
        Verified finds per node name.
    strength
        ``s > 0``, the weight of the typed-in prior in finds.

    Raises
    ------
    ValueError
        For a non-positive strength, a negative count, or a find at an unknown node.
    """
    if not strength > 0:
        raise ValueError(f"object {name!r}: strength must be positive, got {strength!r}")
    nodes = list(nodes)
    if placements is None:
        cats = [(v,) for v in nodes]
        probs = [1.0 / len(nodes)] * len(nodes)
    else:
        cats, probs = [], []
        for cat, p in placements:
            cats.append(tuple(cat))
            probs.append(float(p))
        covered = {v for c in cats for v in c}
        for v in nodes:
            if v not in covered:
                cats.append((v,))
                probs.append(0.0)
    known = set(nodes)
    counts = [0.0] * len(cats)
    for v, n in finds.items():
        if v not in known:
            raise ValueError(f"object {name!r}: find at unknown node {v!r}")
        if n < 0:
            raise ValueError(f"object {name!r}: negative count {n!r} at node {v!r}")
        if not n:
            continue
        holders = [k for k, c in enumerate(cats) if v in c]
        for k in holders:
            counts[k] += n / len(holders)
    total = strength + sum(counts)
    pseudo = [strength * p for p in probs]
    mean = [(a + c) / total for a, c in zip(pseudo, counts, strict=True)]
    return ObjectKnowledge(name, tuple(cats), tuple(pseudo), tuple(counts), tuple(mean))


def posterior_instance(
    instance: Any,
    finds: Mapping[str, Mapping[str, float]],
    strength: float,
    *,
    extra_objects: Iterable[str] = (),
    objects: Sequence[str] | None = None,
) -> Any:
    """The instance whose priors are the knowledge base's posterior means.

    Parameters
    ----------
    instance
        The environment's typed-in :class:`sh_opt.Instance`.
    finds
        ``{object: {node: verified finds}}``.
    strength
        The environment's prior strength.
    extra_objects
        Objects not in ``instance`` (tasks added later): uniform typed-in prior.
    objects
        Keep only these objects, in this order (a hunt's); default every object.

    Returns
    -------
    sh_opt.Instance
        Validated by :meth:`sh_opt.Instance.from_dict`; stored arrangements are dropped (they
        refer to the typed-in placements), ``metadata["knowledge"]`` says what it comes from.
    """
    from ..instance import Instance

    data = instance.to_dict()
    typed = {o.name: o for o in instance.objects}
    names = list(typed) + [o for o in extra_objects if o not in typed]
    if objects is not None:
        unknown = [o for o in objects if o not in names]
        if unknown:
            raise ValueError(f"unknown object {unknown[0]!r}")
        names = list(objects)
    out_objects = []
    n_finds = 0.0
    for name in names:
        obj = typed.get(name)
        placements = None if obj is None else [
            ([instance.nodes[i] for i in p.nodes], p.prob) for p in obj.placements
        ]
        k = object_knowledge(name, instance.nodes, placements, finds.get(name, {}), strength)
        n_finds += sum(k.counts)
        out_objects.append({
            "name": name,
            "placements": [{"nodes": list(c), "p": m}
                           for c, m in zip(k.categories, k.mean, strict=True) if m > 0],
        })
    data["objects"] = out_objects
    data.pop("arrangements", None)
    meta = dict(data.get("metadata") or {})
    meta["knowledge"] = {"strength": float(strength), "verified_finds": n_finds,
                         "prior": "posterior mean of Dirichlet(strength * typed-in prior)"}
    data["metadata"] = meta
    return Instance.from_dict(data)
