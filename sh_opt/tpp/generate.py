"""Random TPPLIB-like instances (our own generator, for sizes the shared files lack).

:func:`random_tpp` imitates the layout of TPPLIB's Class 3 (``EEuclideo``) files as measured
on the shared ones: integer coordinates uniform in ``[0, 1000]^2``, node 0 the depot, every
product offered by a uniform random number ``1 .. n-1`` of markets chosen uniformly, integer
prices uniform in ``1 .. 10``, quantity 1, demand 1. It is *not* TPPLIB's generator and its
instances have no published optima.
"""

from __future__ import annotations

import numpy as np

from .model import TPPInstance

__all__ = ["random_tpp"]


def random_tpp(n_nodes: int, n_products: int, seed: int = 0, *,
               distance: str = "floor") -> TPPInstance:
    """A seeded uncapacitated TPP with ``n_nodes`` nodes (depot included) and ``n_products``.

    Parameters
    ----------
    n_nodes : int
        Depot plus markets, at least 2.
    n_products : int
        At least 1.
    seed : int
        Seed of :func:`numpy.random.default_rng`; same seed, same instance.
    distance : str
        Distance rule (default ``floor``, as TPPLIB).
    """
    if n_nodes < 2 or n_products < 1:
        raise ValueError(
            f"n_nodes={n_nodes!r}, n_products={n_products!r} not understood; "
            "expected n_nodes >= 2 and n_products >= 1"
        )
    rng = np.random.default_rng(seed)
    coords = rng.integers(0, 1001, size=(n_nodes, 2)).astype(float)
    price = np.full((n_nodes, n_products), np.inf)
    quantity = np.zeros((n_nodes, n_products), dtype=np.int64)
    for k in range(n_products):
        m = int(rng.integers(1, n_nodes))
        markets = 1 + rng.choice(n_nodes - 1, size=m, replace=False)
        price[markets, k] = rng.integers(1, 11, size=m).astype(float)
        quantity[markets, k] = 1
    return TPPInstance(
        f"random.{n_nodes}.{n_products}.{seed}", coords, 0, price, quantity,
        np.ones(n_products, dtype=np.int64), distance,
        {"source": None, "generator": {"name": "random_tpp", "seed": seed}},
    )
