"""Reference values computed from the problem definitions alone (no ``sh_opt`` import).

Everything here is written from the README and ``formulations/model.md`` (the hunt) and from
``../shared/tpplib/README.md`` (the TPP), by the plainest enumeration that fits tiny sizes:

* a hunt is a start node, a cost matrix (its metric closure is the travel cost, computed here
  by Floyd-Warshall), and objects with independent priors over *placements* (node sets from
  which the object is seen); the start is observed for free, each move observes its target
  only (``direct`` movement), and a hunt costs the travel until every object is seen;
* the Bayes optimum is a plain recursion over (robot node, observed nodes, the set of
  arrangements still consistent with everything seen): no Bayes rule, no independence, only
  the partition of the consistent arrangements by what the next observation shows;
* a paper policy's exact expected cost is the sum over every arrangement of its probability
  times the cost of the hunt the policy drives on it (the posterior it decides on is again the
  set of consistent arrangements);
* the perfect-information bound is the mean over arrangements of the shortest open path from
  the start that sees every object;
* a TPP's optimum is the least (tour or open path through a market subset) + (each product
  bought cheapest first up to its demand) over every subset and every order.

The module is imported by ``tests/acceptance/`` and by
``formulations/results/scripts/audit7_oracles.py``.
"""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Sequence
from functools import cache

TIE = 1e-9  #: relative tie tolerance of the README's policy rules ("Scores within 1e-9")

Placement = tuple[frozenset[int], float]
Object = list[Placement]


# --------------------------------------------------------------------------- the hunt
def closure(matrix: Sequence[Sequence[float]]) -> list[list[float]]:
    """Shortest-path costs of a complete (possibly asymmetric, non-metric) cost matrix."""
    n = len(matrix)
    d = [list(map(float, row)) for row in matrix]
    for k in range(n):
        for i in range(n):
            for j in range(n):
                if d[i][k] + d[k][j] < d[i][j]:
                    d[i][j] = d[i][k] + d[k][j]
    return d


def arrangements(objects: Sequence[Object]) -> list[tuple[tuple[int, ...], float]]:
    """Every arrangement (one placement index per object) with its prior probability."""
    out = []
    for pick in itertools.product(*[range(len(o)) for o in objects]):
        p = 1.0
        for o, j in zip(objects, pick, strict=True):
            p *= o[j][1]
        if p > 0:
            out.append((pick, p))
    return out


class Hunt:
    """A tiny hunt: closure costs, start, objects; arrangements enumerated once."""

    def __init__(self, matrix: Sequence[Sequence[float]], start: int,
                 objects: Sequence[Object]) -> None:
        self.cost = closure(matrix)
        self.n = len(matrix)
        self.start = start
        self.objects = [list(o) for o in objects]
        self.arr = arrangements(self.objects)

    # what the robot sees at node m under arrangement a: the objects visible from m
    def seen(self, a: int, m: int) -> frozenset[int]:
        pick = self.arr[a][0]
        return frozenset(o for o, j in enumerate(pick) if m in self.objects[o][j][0])

    def found(self, a: int, visited: frozenset[int]) -> frozenset[int]:
        pick = self.arr[a][0]
        return frozenset(o for o, j in enumerate(pick) if self.objects[o][j][0] & visited)

    def split(self, states: frozenset[int], m: int) -> list[tuple[float, frozenset[int]]]:
        """Partition ``states`` by what node ``m`` shows; each block with its probability."""
        total = sum(self.arr[a][1] for a in states)
        blocks: dict[frozenset[int], set[int]] = {}
        for a in states:
            blocks.setdefault(self.seen(a, m), set()).add(a)
        return [(sum(self.arr[a][1] for a in b) / total, frozenset(b)) for b in blocks.values()]

    def done(self, states: frozenset[int], visited: frozenset[int]) -> bool:
        a = next(iter(states))  # every consistent arrangement agrees on what was found
        return len(self.found(a, visited)) == len(self.objects)

    # ----------------------------------------------------------------- Bayes optimum
    def optimum(self) -> float:
        """The Bayes-optimal expected cost (closed loop, direct movement)."""

        @cache
        def value(node: int, visited: frozenset[int], states: frozenset[int]) -> float:
            if self.done(states, visited):
                return 0.0
            best = math.inf
            for m in range(self.n):
                if m in visited:
                    continue
                v = self.cost[node][m] + sum(
                    p * value(m, visited | {m}, block) for p, block in self.split(states, m))
                best = min(best, v)
            return best

        root = frozenset(range(len(self.arr)))
        s = self.start
        return sum(p * value(s, frozenset([s]), block) for p, block in self.split(root, s))

    # ----------------------------------------------------------------- paper policies
    def p_any(self, states: frozenset[int], visited: frozenset[int], m: int) -> float:
        """P(node m shows an unfound object | everything seen)."""
        total = sum(self.arr[a][1] for a in states)
        hit = 0.0
        for a in states:
            found = self.found(a, visited)
            if any(o not in found for o in self.seen(a, m)):
                hit += self.arr[a][1]
        return hit / total

    def evaluate(self, rule: str, tour: Sequence[int] | None = None) -> float:
        """Exact expected cost of a paper policy: sum over arrangements of P(X) * cost(X).

        ``salesman`` follows ``tour`` (default: the first of :meth:`salesman_orders`; the
        README does not say which of several shortest paths it takes).
        """
        if rule == "offline-optimal":
            return self.perfect_information()
        if rule == "salesman" and tour is None:
            tour = self.salesman_orders()[0]
        total = 0.0
        for a, (_, prob) in enumerate(self.arr):
            node, visited = self.start, frozenset([self.start])
            states = frozenset(b for b in range(len(self.arr))
                               if self.seen(b, node) == self.seen(a, node))
            cost, step = 0.0, 0
            while len(self.found(a, visited)) < len(self.objects):
                if tour is not None:
                    nxt = tour[step]
                    step += 1
                else:
                    nxt = self.choose(rule, node, visited, states)
                cost += self.cost[node][nxt]
                node, visited = nxt, visited | {nxt}
                states = frozenset(b for b in states if self.seen(b, nxt) == self.seen(a, nxt))
            total += prob * cost
        return total

    def choose(self, rule: str, node: int, visited: frozenset[int],
               states: frozenset[int]) -> int:
        """The README's rule of a paper policy at a belief (candidates: P(any) > 0)."""
        cand = [m for m in range(self.n) if self.p_any(states, visited, m) > 0]
        p = {m: self.p_any(states, visited, m) for m in cand}
        c = {m: self.cost[node][m] for m in cand}
        if rule == "proximity":
            keys = [c, {m: -p[m] for m in cand}]
        elif rule == "probability":
            keys = [{m: -p[m] for m in cand}, c]
        elif rule == "prob-prox":
            keys = [{m: -p[m] / c[m] if c[m] > 0 else -math.inf for m in cand}, c]
        elif rule == "bayes-open-loop":
            # formulations/bayes_open_loop.md, "The choice": least value, then shorter travel
            keys = [self._open_loop_values(node, visited, states, cand), c]
        else:
            raise ValueError(f"unknown rule {rule!r}")
        return _select(cand, keys)

    def _open_loop_values(self, node: int, visited: frozenset[int], states: frozenset[int],
                          cand: list[int]) -> dict[int, float]:
        """For each first node, the least expected cost of an order of every candidate."""
        total = sum(self.arr[a][1] for a in states)
        best = {m: math.inf for m in cand}
        for order in itertools.permutations(cand):
            pos = {m: t + 1 for t, m in enumerate(order)} | {m: 0 for m in visited}
            legs = [0.0]  # legs[t]: travel of the first t legs of the order
            here = node
            for m in order:
                legs.append(legs[-1] + self.cost[here][m])
                here = m
            ev = 0.0
            for a in states:  # the hunt ends at the leg where its last object is first seen
                pick = self.arr[a][0]
                end = max(min(pos.get(x, math.inf) for x in self.objects[o][j][0])
                          for o, j in enumerate(pick))
                ev += self.arr[a][1] * legs[end]
            best[order[0]] = min(best[order[0]], ev / total)
        return best

    def salesman_orders(self) -> list[list[int]]:
        """Every shortest open path (within the tie tolerance) from the start through every
        other node with positive prior."""
        nodes = sorted({m for o in self.objects for s, p in o if p > 0 for m in s}
                       - {self.start})
        paths = [(_path_cost(self.cost, self.start, perm), list(perm))
                 for perm in itertools.permutations(nodes)]
        best = min(c for c, _ in paths)
        return [perm for c, perm in paths if c <= best + TIE * best]

    # ----------------------------------------------------------------- perfect information
    def perfect_information(self) -> float:
        """Mean over arrangements of the shortest open path from the start seeing every object."""
        others = [m for m in range(self.n) if m != self.start]
        paths: list[tuple[float, frozenset[int]]] = []
        for r in range(len(others) + 1):
            for subset in itertools.combinations(others, r):
                c = min(_path_cost(self.cost, self.start, perm)
                        for perm in itertools.permutations(subset))
                paths.append((c, frozenset(subset) | {self.start}))
        total = 0.0
        for a, (_, prob) in enumerate(self.arr):
            total += prob * min(c for c, seen in paths
                                if len(self.found(a, seen)) == len(self.objects))
        return total


def _path_cost(cost: list[list[float]], start: int, order: Sequence[int]) -> float:
    c, here = 0.0, start
    for m in order:
        c += cost[here][m]
        here = m
    return c


def _select(cand: list[int], keys: list[dict[int, float]]) -> int:
    """Lexicographic arg-min with relative ties, then lowest node index (the README's rule)."""
    pool = sorted(cand)
    for key in keys:
        best = min(key[m] for m in pool)
        if math.isinf(best):
            pool = [m for m in pool if key[m] == best]
        else:
            pool = [m for m in pool if key[m] <= best + TIE * abs(best)]
        if len(pool) == 1:
            break
    return pool[0]


def random_hunt(seed: int, *, n_nodes: int, n_objects: int, max_places: int = 3,
                asymmetric: bool = False, multi_node: bool = False) -> dict:
    """A random tiny hunt as the plain JSON structure of ``sh_opt-instance/1``.

    Costs are random integers-and-fractions in [1, 100) (so the raw matrix is usually not
    metric); objects get 2..``max_places`` placements over nodes that other objects share, at
    random probabilities; with ``multi_node`` some placements hold two nodes.
    """
    rng = random.Random(seed)
    names = [f"n{i}" for i in range(n_nodes)]
    m = [[0.0 if i == j else round(rng.uniform(1, 100), 3) for j in range(n_nodes)]
         for i in range(n_nodes)]
    if not asymmetric:
        for i in range(n_nodes):
            for j in range(i):
                m[i][j] = m[j][i]
    start = rng.randrange(n_nodes)
    objects = []
    for k in range(n_objects):
        n_pl = rng.randint(2, max_places)
        pool = list(range(n_nodes))
        rng.shuffle(pool)
        placements, used = [], 0
        for _ in range(n_pl):
            size = 2 if multi_node and rng.random() < 0.3 and used + 2 <= n_nodes else 1
            if used + size > n_nodes:
                break
            placements.append(pool[used:used + size])
            used += size
        weights = [rng.uniform(0.1, 1.0) for _ in placements]
        s = sum(weights)
        probs = [round(w / s, 6) for w in weights]
        probs[-1] = round(1.0 - sum(probs[:-1]), 6)
        objects.append({"name": f"o{k}", "placements": [
            {"nodes": [names[i] for i in pl], "p": p} for pl, p in zip(placements, probs,
                                                                        strict=True)]})
    return {"format": "sh_opt-instance/1", "name": f"oracle-{seed}", "nodes": names,
            "start": names[start], "costs": {"type": "matrix", "matrix": m}, "objects": objects}


def hunt_from_dict(data: dict) -> Hunt:
    """The :class:`Hunt` of a plain ``sh_opt-instance/1`` structure with a matrix."""
    index = {name: i for i, name in enumerate(data["nodes"])}
    objects = [[(frozenset(index[n] for n in pl["nodes"]), float(pl["p"]))
                for pl in o["placements"]] for o in data["objects"]]
    return Hunt(data["costs"]["matrix"], index[data["start"]], objects)


# --------------------------------------------------------------------------- the TPP
def truncated_euclidean(a: tuple[float, float], b: tuple[float, float]) -> int:
    """TPPLIB's distances behind the published optima: ``floor(sqrt(dx^2 + dy^2))``."""
    return math.floor(math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2))


def tpp_optimum(coords: Sequence[tuple[float, float]], demand: dict[int, int],
                offers: dict[int, dict[int, tuple[int, int]]], *, closed: bool = True) -> int:
    """Brute-force TPP optimum: node 0 is the depot; ``offers[market][product] = (price, qty)``.

    Over every market subset: the least tour (or open path from the depot) through it, plus
    each product bought cheapest first up to its demand (optimal per product, the products
    being independent once the markets are fixed); infeasible subsets are skipped.
    """
    n = len(coords)
    d = [[truncated_euclidean(coords[i], coords[j]) for j in range(n)] for i in range(n)]
    best = math.inf
    markets = list(range(1, n))
    for r in range(1, n):
        for subset in itertools.combinations(markets, r):
            buy = 0
            for k, need in demand.items():
                offer = sorted(offers.get(m, {}).get(k, (None, 0)) for m in subset
                               if k in offers.get(m, {}))
                got = 0
                for price, qty in offer:
                    take = min(qty, need - got)
                    buy += take * price
                    got += take
                    if got == need:
                        break
                if got < need:
                    break
            else:
                route = math.inf
                for perm in itertools.permutations(subset):
                    c = d[0][perm[0]] + sum(d[perm[i]][perm[i + 1]] for i in range(r - 1))
                    if closed:
                        c += d[perm[-1]][0]
                    route = min(route, c)
                best = min(best, route + buy)
    return int(best)


def random_tpp(seed: int, *, n_markets: int, n_products: int,
               capacitated: bool) -> tuple[str, dict]:
    """A random tiny TPP as TPPLIB text, and its parts for :func:`tpp_optimum`.

    Laid out like ``../shared/tpplib`` files: ``NODE_COORD_SECTION``, ``DEMAND_SECTION`` (a
    count, then ``product demand``), ``OFFER_SECTION`` (``node count (product price qty)*``,
    the depot ``1 0``), ``EOF``. Capacitated: quantities 1-5 and a demand of
    ``ceil(0.5 * total)``; otherwise every quantity and demand is 1.
    """
    rng = random.Random(seed)
    n = n_markets + 1
    coords = [(rng.randrange(0, 1000), rng.randrange(0, 1000)) for _ in range(n)]
    offers: dict[int, dict[int, tuple[int, int]]] = {}
    for k in range(1, n_products + 1):
        sellers = rng.sample(range(1, n), rng.randint(1, n_markets))
        for m in sellers:
            qty = rng.randint(1, 5) if capacitated else 1
            offers.setdefault(m, {})[k] = (rng.randint(0 if capacitated else 1, 60), qty)
    demand = {}
    for k in range(1, n_products + 1):
        total = sum(o[k][1] for o in offers.values() if k in o)
        demand[k] = math.ceil(0.5 * total) if capacitated else 1
    lines = ["NAME : ", "TYPE : TPP", "COMMENT : ", f"DIMENSION : {n}",
             "EDGE_WEIGHT_TYPE : EUC_2D", "DISPLAY_DATA_TYPE : COORD_DISPLAY",
             "NODE_COORD_SECTION :"]
    lines += [f"{i + 1} {x} {y}" for i, (x, y) in enumerate(coords)]
    lines += ["DEMAND_SECTION :", str(n_products)]
    lines += [f"{k} {demand[k]}" for k in range(1, n_products + 1)]
    lines += ["OFFER_SECTION :", "1 0  "]
    for m in range(1, n):
        row = offers.get(m, {})
        parts = [f"{k} {p} {q}" for k, (p, q) in sorted(row.items())]
        lines.append(f"{m + 1} {len(row)}  " + " ".join(parts) + " ")
    lines.append("EOF")
    return "\n".join(lines) + "\n", {"coords": coords, "demand": demand, "offers": offers}
