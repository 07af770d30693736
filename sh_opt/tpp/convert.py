"""Turn a TPP instance into a stochastic scavenger hunt (:func:`to_hunt`).

Product ``k`` becomes object ``"p<k>"``; the markets that offer it become its support (one
single-node placement each); the depot becomes the start. The probability of each market is
given by a rule (see :data:`RULES` and ``formulations/conversion.md``), optionally after
keeping only the ``markets`` cheapest offers, and optionally for a seeded sample of
``products`` of the products. Travel costs are the TPP's distance matrix under its rule
(``cost_kind = "matrix"``; the hunt instance computes the metric closure). Demands and
quantities are not used (except by the ``quantity`` rule).

Everything needed to rebuild the hunt is stored in ``metadata["conversion"]``, and the source
in ``metadata["source"]``: its file *name* (no folder: nothing machine-specific is recorded)
and its SHA-256; :func:`rebuild` re-reads the source file, checks its hash and converts it
again.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path, PurePath
from typing import Any

import numpy as np

from ..errors import InstanceError
from ..instance import Instance
from .model import TPPInstance

__all__ = ["RULES", "to_hunt", "market_probabilities", "rebuild"]

#: Probability rules over the (kept) markets of a product.
RULES = ("uniform", "quantity", "inverse-price", "softmax", "dirichlet")


def market_probabilities(
    prices: np.ndarray,
    quantities: np.ndarray,
    rule: str,
    *,
    beta: float = 1.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Probabilities of the offering markets of one product under ``rule``.

    Parameters
    ----------
    prices, quantities : numpy.ndarray
        Price and quantity of each offering market.
    rule : str
        ``uniform``: equal; ``quantity``: proportional to the quantity offered;
        ``inverse-price``: proportional to ``1 / (price + 1)``; ``softmax``: proportional to
        ``exp(-beta * price)``; ``dirichlet``: a draw from the flat Dirichlet (needs ``rng``).
    beta : float
        Softmax inverse temperature (``0`` = uniform; large = the cheapest market).

    Returns
    -------
    numpy.ndarray
        Probabilities summing to 1 (entries can be 0 under a sharp softmax).
    """
    p = np.asarray(prices, dtype=float)
    if rule == "uniform":
        w = np.ones_like(p)
    elif rule == "quantity":
        w = np.asarray(quantities, dtype=float)
    elif rule == "inverse-price":
        w = 1.0 / (p + 1.0)
    elif rule == "softmax":
        w = np.exp(-beta * (p - p.min()))
    elif rule == "dirichlet":
        if rng is None:
            raise ValueError("rule 'dirichlet' needs a random generator (a seed)")
        w = rng.dirichlet(np.ones(len(p)))
    else:
        raise ValueError(f"unknown conversion rule {rule!r}; expected one of {', '.join(RULES)}")
    return w / w.sum()


def _check(rule: str, beta: float, markets: int | None, products: int | None, k: int) -> None:
    if rule not in RULES:
        raise ValueError(f"unknown conversion rule {rule!r}; expected one of {', '.join(RULES)}")
    if not np.isfinite(beta) or beta < 0:
        raise ValueError(f"beta={beta!r} not understood; expected a finite number >= 0")
    if markets is not None and markets < 1:
        raise ValueError(f"markets={markets!r} not understood; expected >= 1 (or None = all)")
    if products is not None and not 1 <= products <= k:
        raise ValueError(f"products={products!r} not understood; expected 1..{k}")


def to_hunt(
    tpp: TPPInstance,
    rule: str = "softmax",
    *,
    beta: float = 1.0,
    markets: int | None = 3,
    products: int | None = None,
    seed: int = 0,
    name: str | None = None,
) -> Instance:
    """Convert a TPP instance into a scavenger-hunt :class:`~sh_opt.Instance`.

    Parameters
    ----------
    tpp : TPPInstance
        The source; its distance rule gives the travel costs.
    rule : str
        One of :data:`RULES` (default ``"softmax"``).
    beta : float
        Softmax inverse temperature (only for ``"softmax"``; default 1).
    markets : int or None
        Keep only the ``markets`` cheapest offers of each product (ties: lower node index
        first), then apply the rule; ``None`` keeps all (default 3).
    products : int or None
        Keep a seeded uniform sample of this many products (in product order); ``None`` = all.
    seed : int
        Seed of the product sample and of the Dirichlet draws (independent streams).
    name : str, optional
        Instance name (default: derived from the source and the rule).

    Returns
    -------
    Instance
        Costs ``matrix`` (the raw TPP distances; ``Instance.cost`` is their metric closure),
        TPPLIB node ids as node names, the conversion recorded in ``metadata["conversion"]``.

    Examples
    --------
    >>> from sh_opt.tpp import read_tpp, to_hunt
    >>> hunt = to_hunt(read_tpp("tests/data/tpp/tiny.tpp"))  # doctest: +SKIP
    """
    k_all = tpp.n_products
    _check(rule, beta, markets, products, k_all)
    sample_ss, dir_ss = np.random.SeedSequence(seed).spawn(2)
    keep = np.arange(k_all)
    if products is not None:
        keep = np.sort(np.random.default_rng(sample_ss).choice(k_all, products, replace=False))
    dir_rng = np.random.default_rng(dir_ss)
    nodes = [str(i + 1) for i in range(tpp.n_nodes)]
    objects = []
    for k in keep:
        offer = tpp.markets_of(int(k))
        if offer.size == 0:
            continue  # demand-free product nobody offers: nothing to find
        order = np.lexsort((offer, tpp.price[offer, k]))
        chosen = offer[order][: markets if markets is not None else None]
        probs = market_probabilities(tpp.price[chosen, k], tpp.quantity[chosen, k], rule,
                                     beta=beta, rng=dir_rng)
        pls = [{"nodes": [nodes[int(i)]], "p": float(p)}
               for i, p in zip(chosen, probs, strict=True) if p > 0]
        total = sum(pl["p"] for pl in pls)
        for pl in pls:
            pl["p"] = pl["p"] / total
        objects.append({"name": f"p{int(k) + 1}", "placements": pls})
    if not objects:
        raise InstanceError("no product is offered by any market: the hunt has no object")
    conversion = {
        "rule": rule, "beta": float(beta), "markets": markets, "products": products,
        "seed": int(seed), "distance": tpp.distance,
    }
    source = tpp.metadata.get("source")
    origin: dict[str, Any] = {"format": "tpplib",
                              "file": PurePath(str(source)).name if source else None,
                              "name": tpp.name}
    if tpp.metadata.get("sha256"):
        origin["sha256"] = tpp.metadata["sha256"]
    data = {
        "name": name or f"{tpp.name}.{rule}"
        + (f".b{beta:g}" if rule == "softmax" and beta != 1 else "")
        + (f".s{markets}" if markets else "") + (f".k{products}" if products else ""),
        "nodes": [{"name": nodes[i], "x": float(x), "y": float(y)}
                  for i, (x, y) in enumerate(tpp.coords)],
        "start": nodes[tpp.depot],
        "costs": {"type": "matrix", "matrix": tpp.dist.tolist()},
        "objects": objects,
        "metadata": {
            "source": origin,
            "conversion": conversion,
        },
    }
    return Instance.from_dict(data)


def rebuild(hunt: Instance, source: str | os.PathLike[str] | None = None) -> Instance:
    """Convert the source TPP file of ``hunt`` again with the recorded parameters.

    The metadata records the source by its file name (portable: no folder of the machine it
    was built on) and its SHA-256; the file read here must have that hash.

    Parameters
    ----------
    hunt : Instance
        A hunt made by :func:`to_hunt` (its metadata names the rule, parameters and file).
    source : path, optional
        The ``.tpp`` file, or a folder holding it under its recorded name (default: the
        recorded name, relative to the current folder).

    Raises
    ------
    InstanceError
        If the metadata is missing, or the file's SHA-256 is not the recorded one.
    """
    from .reader import read_tpp

    meta: dict[str, Any] = dict(hunt.metadata)
    conv = meta.get("conversion")
    src = meta.get("source") or {}
    if not isinstance(conv, Mapping):
        raise InstanceError("the instance has no 'conversion' metadata", field="metadata")
    name = src.get("file")
    if source is None and not name:
        raise InstanceError("the conversion metadata names no source file", field="metadata")
    path = Path(source) if source is not None else Path(name)
    if path.is_dir() and name:
        path = path / PurePath(name).name
    tpp = read_tpp(path, distance=conv["distance"])
    want = src.get("sha256")
    if want and tpp.metadata.get("sha256") != want:
        raise InstanceError(f"{path} has SHA-256 {tpp.metadata.get('sha256')}, but the hunt "
                            f"was converted from a file with SHA-256 {want}",
                            field="metadata.source")
    if name:  # the recorded name, so that the result compares equal wherever the file is
        tpp = TPPInstance(tpp.name, tpp.coords, tpp.depot, tpp.price, tpp.quantity,
                          tpp.demand, tpp.distance, {**tpp.metadata, "source": name})
    return to_hunt(tpp, conv["rule"], beta=conv["beta"], markets=conv["markets"],
                   products=conv["products"], seed=conv["seed"], name=hunt.name)
