"""Random scavenger-hunt instances by the paper's rules.

The paper (Section "Simulation Setup") generates its hunts so: 4 objects; each object at
between 1 and 3 locations, with its probability "partitioned randomly between locations" (its
simulator draws a flat Dirichlet and picks the locations without replacement among all nodes,
the start included); node locations uniform in an ``m x m`` square, ``m`` = 100 x the number
of nodes; complete graph with Euclidean distances; the first node is the start. Every rule is
a parameter here, and the same parameters and seed give the same instance (and the same JSON
file, byte for byte): the draws come from one :class:`numpy.random.Generator` in a fixed order.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from .instance import MAX_NODES, Instance

__all__ = ["generate", "GENERATOR_VERSION", "MAX_OBJECTS"]

#: Most objects generate() makes (a request beyond it is refused at once, not run for hours).
MAX_OBJECTS = 100_000

#: Bumped whenever the sequence of random draws changes (recorded in the metadata).
GENERATOR_VERSION = 1


def _int(name: str, value: Any, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if value < low:
        raise ValueError(f"{name} must be at least {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be at most {high}, got {value!r}"
                         + (" (sh_opt.instance.MAX_NODES: an instance's n x n cost matrices "
                            f"would take {8 * int(value) ** 2 / 1e9:.3g} GB each)"
                            if name == "n_nodes" else ""))
    return int(value)


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return float(value)


def generate(
    n_nodes: int,
    n_objects: int = 4,
    min_locations: int = 1,
    max_locations: int = 3,
    alpha: float = 1.0,
    square: float | None = None,
    seed: int = 0,
    name: str | None = None,
    *,
    exclude_start: bool = False,
    disjoint: bool = False,
) -> Instance:
    """Generate a complete Euclidean instance by the paper's rules.

    Parameters
    ----------
    n_nodes : int
        Number of nodes (named ``l0``, ``l1``, ...; ``l0`` is the start), 1 to
        :data:`~sh_opt.instance.MAX_NODES` (5000).
    n_objects : int
        Number of objects (named ``o0``, ``o1``, ...), 1 to :data:`MAX_OBJECTS`.
    min_locations, max_locations : int
        Each object's number of distinct locations is uniform in this range (inclusive).
    alpha : float
        Concentration of the symmetric Dirichlet for the probabilities (1 = flat, the paper).
    square : float, optional
        Side of the square of node coordinates; default ``100 * n_nodes`` (the paper).
    seed : int
        Seed of the :func:`numpy.random.default_rng` generator (a non-negative integer).
    name : str, optional
        Instance name; default ``"gen-n{n_nodes}-k{n_objects}-s{seed}"``.
    exclude_start : bool
        Never place an object at the start (the paper's simulator may).
    disjoint : bool
        Give the objects pairwise disjoint locations (then the support has exactly the sum
        of the location counts); needs enough nodes.

    Returns
    -------
    Instance
        With ``metadata["generator"]`` holding every parameter, the seed and the version.

    Raises
    ------
    ValueError
        For a parameter out of range, naming it and its value.

    Examples
    --------
    >>> inst = generate(5, seed=1)
    >>> inst.n_nodes, inst.n_objects, inst.nodes[inst.start]
    (5, 4, 'l0')
    >>> generate(5, seed=1) == inst
    True
    """
    n_nodes = _int("n_nodes", n_nodes, 1, MAX_NODES)
    n_objects = _int("n_objects", n_objects, 1, MAX_OBJECTS)
    min_locations = _int("min_locations", min_locations, 1)
    max_locations = _int("max_locations", max_locations, 1)
    seed = _int("seed", seed, 0)
    alpha = _positive("alpha", alpha)
    square = _positive("square", 100.0 * n_nodes if square is None else square)
    if min_locations > max_locations:
        raise ValueError(f"min_locations ({min_locations}) exceeds max_locations "
                         f"({max_locations})")
    places = n_nodes - 1 if exclude_start else n_nodes
    need = n_objects * max_locations if disjoint else max_locations
    if need > places:
        what = (f"{n_objects} objects x max_locations={max_locations} at disjoint nodes"
                if disjoint else f"max_locations={max_locations}")
        raise ValueError(f"{what} needs {need} distinct nodes, but only {places} can hold "
                         f"objects (n_nodes={n_nodes}, exclude_start={exclude_start})")
    if name is not None and not isinstance(name, str):
        raise ValueError(f"name must be a string, got {name!r}")

    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, square, size=(n_nodes, 2))
    free = list(range(1 if exclude_start else 0, n_nodes))
    nodes = [f"l{i}" for i in range(n_nodes)]
    objects = []
    for k in range(n_objects):
        count = int(rng.integers(min_locations, max_locations + 1))
        chosen = [free[int(j)] for j in rng.choice(len(free), size=count, replace=False)]
        if disjoint:
            free = [f for f in free if f not in chosen]
        probs = _partition(rng, count, alpha)
        objects.append({
            "name": f"o{k}",
            "placements": [{"nodes": [nodes[c]], "p": p} for c, p in zip(chosen, probs,
                                                                           strict=True)],
        })
    params = {
        "n_nodes": n_nodes, "n_objects": n_objects, "min_locations": min_locations,
        "max_locations": max_locations, "alpha": alpha, "square": square,
        "exclude_start": exclude_start, "disjoint": disjoint,
    }
    return Instance.from_dict({
        "name": name if name is not None else f"gen-n{n_nodes}-k{n_objects}-s{seed}",
        "nodes": [{"name": nm, "x": float(x), "y": float(y)}
                  for nm, (x, y) in zip(nodes, xy, strict=True)],
        "start": nodes[0],
        "costs": {"type": "euclidean"},
        "objects": objects,
        "metadata": {"generator": {"name": "sh_opt.generate", "version": GENERATOR_VERSION,
                                   "seed": seed, "params": params}},
    })


def _partition(rng: np.random.Generator, count: int, alpha: float) -> list[float]:
    """A Dirichlet draw with every entry positive (it sums to 1 within a few ulps).

    For a small ``alpha`` an entry may underflow to 0; the draw is then repeated (rare, and
    deterministic for a seed). For the flat ``alpha = 1`` this is the paper simulator's draw.
    """
    while True:
        p = rng.dirichlet(np.full(count, alpha))
        if np.all(p > 0):
            return [float(v) for v in p]
