"""The parts of an instance: placements, objects, arrangements, and their flat tables."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .instance import Instance

__all__ = ["Placement", "HuntObject", "Arrangement", "PlacementTables", "readonly", "frozen",
           "is_frozen"]


def frozen(a: np.ndarray | object, dtype: np.dtype | type | None = None) -> np.ndarray:
    """A read-only copy of ``a`` that can never be made writable again.

    The copy's memory is an immutable :class:`bytes` object (``np.frombuffer``): numpy refuses
    ``setflags(write=True)`` on it and on every view of it, so no caller can change a value an
    instance exposes, and the caller's own array (which is copied, not frozen) stays theirs.
    An array that is already frozen (and of the asked ``dtype``) is returned as it is.
    """
    arr = np.asarray(a, dtype=dtype)
    if is_frozen(arr):
        return arr
    arr = np.ascontiguousarray(arr)
    if arr.dtype.hasobject:
        raise TypeError(f"cannot freeze an array of Python objects ({arr.dtype})")
    return np.frombuffer(arr.tobytes(), dtype=arr.dtype).reshape(arr.shape)


def is_frozen(a: object) -> bool:
    """Whether ``a`` is an array backed by immutable bytes (see :func:`frozen`)."""
    if not isinstance(a, np.ndarray) or a.flags.writeable:
        return False
    base = a
    while isinstance(base, np.ndarray):
        base = base.base
    return isinstance(base, bytes)


#: Former name of :func:`frozen` (it now copies instead of freezing the caller's array).
readonly = frozen


@dataclass(frozen=True)
class Placement:
    """One possible placement of an object: the nodes it is visible from, and its probability."""

    nodes: tuple[int, ...]
    prob: float


@dataclass(frozen=True)
class HuntObject:
    """An object of the hunt with its prior over placements."""

    name: str
    placements: tuple[Placement, ...]

    @property
    def support(self) -> frozenset[int]:
        """Nodes where the object may be seen."""
        return frozenset(n for p in self.placements for n in p.nodes)


@dataclass(frozen=True)
class Arrangement:
    """A fixed arrangement: the index of each object's true placement."""

    name: str
    placement: tuple[int, ...]


@dataclass(frozen=True, eq=False)
class PlacementTables:
    """All placements of an instance as flat arrays (one row per placement).

    Attributes
    ----------
    obj
        Object index of each placement.
    prob
        Prior probability of each placement.
    mask
        Python-int bitmask of the placement's nodes.
    inc_pl, inc_node
        The incidence entries (placement, node), one per node of each placement.
    pair_obj, pair_node, entry_pair
        Distinct (object, node) pairs and, for each incidence entry, its pair.
    node_placements
        For each node, the array of placements that contain it.
    first
        Index of each object's first placement (placements of an object are contiguous).
    """

    obj: np.ndarray
    prob: np.ndarray
    mask: tuple[int, ...]
    inc_pl: np.ndarray
    inc_node: np.ndarray
    pair_obj: np.ndarray
    pair_node: np.ndarray
    entry_pair: np.ndarray
    node_placements: tuple[np.ndarray, ...]
    first: np.ndarray

    @classmethod
    def build(cls, inst: Instance) -> PlacementTables:
        obj, prob, mask, inc_pl, inc_node, first = [], [], [], [], [], []
        for k, o in enumerate(inst.objects):
            first.append(len(obj))
            for p in o.placements:
                j = len(obj)
                obj.append(k)
                prob.append(p.prob)
                mask.append(sum(1 << n for n in p.nodes))
                for n in p.nodes:
                    inc_pl.append(j)
                    inc_node.append(n)
        inc_pl_a = np.array(inc_pl, dtype=np.int64)
        inc_node_a = np.array(inc_node, dtype=np.int64)
        obj_a = np.array(obj, dtype=np.int64)
        key = obj_a[inc_pl_a] * inst.n_nodes + inc_node_a
        uniq, entry_pair = np.unique(key, return_inverse=True)
        node_pl: list[list[int]] = [[] for _ in range(inst.n_nodes)]
        for j, n in zip(inc_pl, inc_node, strict=True):
            node_pl[n].append(j)
        return cls(
            obj=frozen(obj_a),
            prob=frozen(np.array(prob, dtype=float)),
            mask=tuple(mask),
            inc_pl=frozen(inc_pl_a),
            inc_node=frozen(inc_node_a),
            pair_obj=frozen(uniq // inst.n_nodes),
            pair_node=frozen(uniq % inst.n_nodes),
            entry_pair=frozen(entry_pair.astype(np.int64)),
            node_placements=tuple(frozen(np.array(x, dtype=np.int64)) for x in node_pl),
            first=frozen(np.array(first, dtype=np.int64)),
        )
