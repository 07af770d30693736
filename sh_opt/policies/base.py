"""The policy protocol, the registry and the shared tie-breaking rule.

A policy is a small object: settings in ``__init__`` (stored unchanged, no work), per-instance
work in :meth:`Policy.prepare` (learned state ends in ``_``), and one decision per call of
:meth:`Policy.choose`, which sees only the belief state. The one declared exception is the
clairvoyant ``offline-optimal`` bound, which is told the arrangement by :meth:`Policy.reveal`.

``choose`` returns a *target* node. The movement model (``direct`` or ``walk``) is applied by
whoever runs the hunt (:mod:`sh_opt.hunt`), never by the policy.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance

__all__ = ["Policy", "PolicySpec", "register", "get", "available", "resolve", "resolve_specs",
           "select", "TIE_RTOL"]

TIE_RTOL = 1e-9
"""Scores within this relative distance of the best are ties (rounding noise must not decide)."""


class Policy(ABC):
    """Base class of every policy.

    Class attributes
    ----------------
    name
        Registry name, e.g. ``"prob-prox"``.
    clairvoyant
        ``True`` only for bounds that are told the hidden arrangement.
    deterministic
        ``True`` if :meth:`choose` is a function of ``belief.key`` (and, for clairvoyant
        policies, of the arrangement); the simulator and the exact evaluator may then memoise.
    reference
        ``True`` for slow reference implementations kept for tests and benchmarks (e.g. the
        paper's brute-force Bayesian search) and for policies whose ``prepare`` is expensive
        (``dqn`` trains a network); :func:`available` leaves them out of ``all``.
    """

    name: ClassVar[str] = ""
    clairvoyant: ClassVar[bool] = False
    deterministic: ClassVar[bool] = True
    reference: ClassVar[bool] = False

    instance_: Instance | None = None
    warm_for_: Instance | None = None  # the instance of the last warm-up (sh_opt.hunt)

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        """Do the per-instance work (called once before the hunts on ``instance``).

        Parameters
        ----------
        instance
            The instance the coming hunts are on.
        rng
            A seeded generator for a stochastic policy's own randomness (the caller derives
            it from the run's seed, so results are reproducible); deterministic policies
            ignore it. ``None`` means "no seed given": a stochastic policy then seeds itself
            from its own ``seed`` setting.

        Raises
        ------
        PolicyError
            If the policy cannot finish a hunt on this instance.
        """
        self.instance_ = instance

    def warm_up(self, belief: Belief) -> None:
        """Pay the first call's one-off set-up, untimed (numba compiling, a lazy table).

        The hunt step (:class:`sh_opt.hunt.HuntStep`) calls it once before the first timed
        decision after :meth:`prepare`, on the belief of that decision. The default makes one
        :meth:`choose` and discards its answer; a policy whose first call costs nothing extra
        may override it with a no-op, one with a cheaper warm-up (an expensive anytime search)
        with that.
        """
        self.choose(belief)

    def reveal(self, arrangement: tuple[int, ...]) -> None:
        """Tell a clairvoyant policy the arrangement of the coming hunt."""
        if self.clairvoyant:
            raise NotImplementedError
        raise PolicyError(f"policy {self.name!r} does not see the arrangement")

    @abstractmethod
    def choose(self, belief: Belief) -> int:
        """Return the next target node (an index) given the belief state."""

    def info(self) -> dict[str, Any]:
        """How the policy was computed (e.g. exact or heuristic tour); empty by default."""
        return {}

    def get_params(self) -> dict[str, Any]:
        """The settings given to ``__init__``."""
        return {k: v for k, v in vars(self).items() if not k.endswith("_")}

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({params})"


_REGISTRY: dict[str, Callable[..., Policy]] = {}


def register(cls: type[Policy]) -> type[Policy]:
    """Class decorator: add a policy class to the registry under ``cls.name``."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    if cls.name in _REGISTRY:
        raise ValueError(f"policy name {cls.name!r} is registered twice")
    _REGISTRY[cls.name] = cls
    return cls


def available(*, include_reference: bool = False) -> list[str]:
    """Names of the registered policies, in registration order (what ``all`` means).

    Reference implementations (``Policy.reference``) are listed only on request.
    """
    return [n for n, c in _REGISTRY.items() if include_reference or not c.reference]


def get(name: str | Policy, **params: Any) -> Policy:
    """A new policy by registry name (or the policy itself, if one is given).

    Raises
    ------
    KeyError
        If the name is unknown; the message lists the known names.
    ValueError
        If settings are given together with a policy object.
    """
    if isinstance(name, Policy):
        if params:
            raise ValueError(
                f"settings {sorted(params)} given with a policy object {name!r}; pass them to "
                "its constructor or give the policy by name"
            )
        return name
    if name not in _REGISTRY:
        known = ", ".join(available(include_reference=True))
        raise KeyError(f"unknown policy {name!r}; known policies: {known}")
    return _REGISTRY[name](**params)


PolicySpec = "str | Policy | type[Policy] | Iterable[str | Policy | type[Policy]]"
"""What :func:`resolve` accepts: a registry name, ``"all"``, a policy, a policy class, or a
sequence of those."""


def resolve_specs(spec: Any, *, include_reference: bool = False) -> list[str | Policy]:
    """The one resolver of sh_opt: ``"all"``, names, policies and classes to a checked list.

    Names stay names (so that a caller can build a fresh policy where it runs, e.g. a batch
    worker); policy objects stay the objects given; a policy class becomes an instance with
    its default settings. Order is kept; a name given twice (also through ``"all"``) counts
    once.

    Parameters
    ----------
    spec
        A registry name, ``"all"`` (every registered policy but the reference ones, see
        :func:`available`), a :class:`Policy`, a :class:`Policy` subclass, or an iterable of
        those.
    include_reference
        Let ``"all"`` include the reference policies too.

    Raises
    ------
    KeyError
        For an unknown name (the message lists the known ones).
    TypeError
        For an entry that is none of the above (e.g. a number).
    ValueError
        If no policy is given, or two different policies share a name.
    """
    items = [spec] if isinstance(spec, (str, Policy, type)) else list(spec)
    out: dict[str, str | Policy] = {}
    for item in items:
        if isinstance(item, str) and item == "all":
            expanded: list[Any] = available(include_reference=include_reference)
        else:
            expanded = [item]
        for p in expanded:
            if isinstance(p, type) and issubclass(p, Policy):
                p = p()
            if isinstance(p, str):
                if p not in _REGISTRY:
                    get(p)  # raises the KeyError that lists the known names
                name = p
            elif isinstance(p, Policy):
                name = p.name
            else:
                raise TypeError(
                    f"a policy is a registry name, a Policy or a Policy class, got {p!r}"
                )
            if name in out:
                if isinstance(p, str) and isinstance(out[name], str):
                    continue
                if out[name] is not p:
                    raise ValueError(f"policy {name!r} is given twice")
                continue
            out[name] = p
    if not out:
        raise ValueError("no policy given")
    return list(out.values())


def resolve(spec: Any, *, include_reference: bool = False) -> list[Policy]:
    """:func:`resolve_specs`, with every name made a new policy (:func:`get`).

    >>> [p.name for p in resolve(["prob-prox", "proximity", "prob-prox"])]
    ['prob-prox', 'proximity']
    """
    return [get(p) for p in resolve_specs(spec, include_reference=include_reference)]


def select(candidates: np.ndarray, *keys: np.ndarray) -> int:
    """Lexicographic arg-min over ``candidates`` with relative ties, then lowest node index.

    Parameters
    ----------
    candidates
        Node indices in increasing order.
    keys
        One array per criterion, aligned with ``candidates``; smaller is better (negate a
        score to maximise it). Values within ``TIE_RTOL`` (relative) of the best tie and go
        on to the next criterion; the final tie-break is node order.

    Examples
    --------
    >>> select(np.array([0, 2, 5]), np.array([3.0, 1.0, 1.0 + 1e-12]))
    2
    """
    if len(candidates) == 0:
        raise PolicyError("no node is worth visiting, but the hunt is not over")
    idx = np.arange(len(candidates))
    for key in keys:
        k = np.asarray(key, dtype=float)[idx]
        best = k.min()
        if np.isinf(best):
            idx = idx[k == best]
        else:
            idx = idx[k <= best + TIE_RTOL * abs(best)]
        if len(idx) == 1:
            break
    return int(candidates[idx[0]])
