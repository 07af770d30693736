"""Training of the ``learned`` policy: imitation of the Bayes-optimal policy (DAgger).

On small instances :func:`sh_opt.solve` proves the optimum, and its policy gives the exact
optimal move at every belief (a belief off the solved tree is solved again from there), so the
labels are exact and the training is supervised: cross-entropy of the network's softmax over
the candidate nodes against the optimal move. Beliefs are collected DAgger-style: round 0 runs
the hunts of every arrangement under the optimal policy; each later round runs them under the
current network (so the data cover the beliefs the learner itself reaches, where its mistakes
lead) and labels every new belief with the optimal move. A belief is weighted by the
probability that the rolled-out policy reaches it, so the loss is the expected number of
wrong decisions per hunt.

PyTorch is imported in :func:`fit` only (``pip install 'sh_opt[dqn]'``); the data collection
and the learner's roll-outs use the NumPy forward pass of :mod:`sh_opt.policies.learned`, so
the policy that is trained and measured is the one that is shipped. Everything is seeded.

Command line (the shipped weights; ``formulations/learned.md``)::

    python -m sh_opt.rl.imitation --out sh_opt/data/learned_policy.npz --seed 0
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from ..belief import Belief
from ..generate import generate
from ..hunt import found_masks
from ..instance import Instance
from ..policies.learned import N_FEATURES, decide, features
from .train import import_torch

__all__ = ["Sample", "collect", "fit", "save_weights", "train", "training_instances", "main"]


@dataclass
class Sample:
    """One labelled belief: candidate features, scaled distances, index of the optimal move."""

    x: np.ndarray
    dist: np.ndarray
    label: int
    weight: float


@dataclass
class Dataset:
    """Samples keyed by ``(instance index, belief key)`` (a belief is labelled once)."""

    samples: dict[tuple[int, tuple[int, int, int]], Sample] = field(default_factory=dict)


def training_instances(seed: int, count: int, sizes: tuple[int, int] = (8, 30)) -> list[Instance]:
    """``count`` paper-rule instances, node counts uniform in ``sizes`` (inclusive).

    Instance ``i`` is ``generate(n_i, seed=1_000_000 * (seed + 1) + i)``; the benchmark's
    unseen instances use seeds below 1,000,000, so they are never trained on.
    """
    rng = np.random.default_rng(seed)
    ns = rng.integers(sizes[0], sizes[1] + 1, size=count)
    return [generate(int(n), seed=1_000_000 * (seed + 1) + i) for i, n in enumerate(ns)]


def _hunt_beliefs(instance: Instance, choose: Callable[[Belief], int]) -> dict:
    """``{belief key: (belief, reach probability)}`` over every arrangement's hunt."""
    out: dict[tuple[int, int, int], list] = {}
    for arr, prob in instance.all_arrangements():
        masks = found_masks(instance, arr)
        b = Belief.prior(instance).observe_mask(instance.start, masks.get(instance.start, 0))
        steps = 0
        while not b.done and steps <= instance.n_nodes:
            hit = out.get(b.key)
            if hit is None:
                out[b.key] = [b, prob]
            else:
                hit[1] += prob
            a = choose(b)
            b = b.observe_mask(a, masks.get(a, 0))
            steps += 1
    return out


def collect(
    instances: Sequence[Instance],
    optimal: Sequence,
    data: Dataset,
    weights: dict[str, np.ndarray] | None,
) -> int:
    """Add the beliefs reached by the optimal policy (``weights=None``) or the network.

    Returns the number of new samples.
    """
    new = 0
    for i, (inst, opt) in enumerate(zip(instances, optimal, strict=True)):
        choose = opt.choose if weights is None else partial(decide, weights)
        for key, (b, prob) in _hunt_beliefs(inst, choose).items():
            cand = b.candidates
            if len(cand) < 2:
                continue
            old = data.samples.get((i, key))
            if old is not None:
                old.weight = max(old.weight, prob)
                continue
            move = opt.choose(b)
            _, x, dist = features(b)
            data.samples[(i, key)] = Sample(x, dist, int(np.searchsorted(cand, move)), prob)
            new += 1
    return new


def _batches(samples: list[Sample]):
    """Padded arrays ``x (B, K, F)``, ``dist``, ``mask``, ``label``, ``weight``."""
    kmax = max(len(s.x) for s in samples)
    b = len(samples)
    x = np.zeros((b, kmax, N_FEATURES))
    dist = np.zeros((b, kmax, kmax))
    mask = np.zeros((b, kmax), dtype=bool)
    for j, s in enumerate(samples):
        k = len(s.x)
        x[j, :k] = s.x
        dist[j, :k, :k] = s.dist
        mask[j, :k] = True
    label = np.array([s.label for s in samples])
    weight = np.array([s.weight for s in samples])
    return x, dist, mask, label, weight


def _init(rng: np.random.Generator, hidden: int, n_layers: int, mean, std) -> dict:
    def lin(a: int, b: int) -> np.ndarray:
        return rng.normal(0.0, np.sqrt(2.0 / a), size=(a, b))

    w: dict[str, np.ndarray] = {
        "mean": mean, "std": std, "n_layers": np.array(float(n_layers)),
        "w_in": lin(N_FEATURES, hidden), "b_in": np.zeros(hidden),
        "w_out": lin(hidden, 1)[:, 0] * 0.1, "b_out": np.array(0.0),
    }
    for layer in range(n_layers):
        p = f"l{layer}_"
        w[p + "wq"] = lin(hidden, hidden) * 0.5
        w[p + "wk"] = lin(hidden, hidden) * 0.5
        w[p + "wv"] = lin(hidden, hidden)
        w[p + "beta"] = np.array(0.0)
        w[p + "w"] = lin(2 * hidden, hidden) * 0.5
        w[p + "b"] = np.zeros(hidden)
    return w


def fit(
    samples: list[Sample],
    weights: dict[str, np.ndarray],
    *,
    epochs: int,
    lr: float = 3e-3,
    batch_size: int = 256,
    seed: int = 0,
) -> tuple[dict[str, np.ndarray], list[float]]:
    """Minimise the weighted cross-entropy over ``samples`` (PyTorch, CPU, seeded).

    Adam, learning rate ``lr`` decaying linearly over the epochs (to ``lr / epochs`` in the
    last), mini-batches of similar candidate counts in a seeded random order, one thread.

    Returns the new weights (float64 NumPy arrays, same keys) and the mean loss per epoch.
    """
    torch = import_torch()
    torch.set_num_threads(1)  # one thread: deterministic sums, and no spinning on a busy box
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    fixed = {"mean", "std", "n_layers"}
    params = {k: torch.tensor(v, dtype=torch.float32, requires_grad=True)
              for k, v in weights.items() if k not in fixed}
    mean = torch.tensor(weights["mean"], dtype=torch.float32)
    std = torch.tensor(weights["std"], dtype=torch.float32)
    n_layers = int(weights["n_layers"])
    opt = torch.optim.Adam(params.values(), lr=lr)
    order = sorted(range(len(samples)), key=lambda j: len(samples[j].x))
    chunks = [order[j:j + batch_size] for j in range(0, len(order), batch_size)]
    packed = [tuple(_tensor(torch, a) for a in _batches([samples[j] for j in c])) for c in chunks]
    total_w = sum(s.weight for s in samples)
    losses: list[float] = []
    for epoch in range(epochs):
        for group in opt.param_groups:  # linear decay to lr / epochs: a quiet last epoch
            group["lr"] = lr * (1 - epoch / epochs)
        epoch_loss = 0.0
        for ci in rng.permutation(len(packed)):
            x, dist, mask, label, wt = packed[ci]
            logit = _forward(torch, params, mean, std, n_layers, x, dist, mask)
            logp = torch.log_softmax(logit, dim=1)
            nll = -logp.gather(1, label[:, None])[:, 0]
            loss = (nll * wt).sum() / total_w
            opt.zero_grad()
            loss.backward()
            opt.step()
            epoch_loss += float(loss.detach())
        losses.append(epoch_loss)
    out = dict(weights)
    out.update({k: v.detach().numpy().astype(float) for k, v in params.items()})
    return out, losses


def _tensor(torch, a: np.ndarray):
    """float32 for the float arrays (training speed), as is for the masks and labels."""
    return torch.tensor(a, dtype=torch.float32) if a.dtype == np.float64 else torch.tensor(a)


def _forward(torch, p, mean, std, n_layers, x, dist, mask):
    """Batched twin of :func:`sh_opt.policies.learned.scores` (padding masked out)."""
    h = torch.relu(((x - mean) / std) @ p["w_in"] + p["b_in"])
    d = h.shape[-1]
    neg = torch.tensor(-1e30, dtype=h.dtype)
    for layer in range(n_layers):
        q = h @ p[f"l{layer}_wq"]
        kk = h @ p[f"l{layer}_wk"]
        v = h @ p[f"l{layer}_wv"]
        logits = q @ kk.transpose(1, 2) / np.sqrt(d)
        logits = logits - torch.nn.functional.softplus(p[f"l{layer}_beta"]) * dist
        logits = torch.where(mask[:, None, :], logits, neg)
        att = torch.softmax(logits, dim=-1)
        msg = att @ v
        h = h + torch.relu(torch.cat([h, msg], dim=-1) @ p[f"l{layer}_w"] + p[f"l{layer}_b"])
    s = h @ p["w_out"] + p["b_out"]
    return torch.where(mask, s, neg)


def save_weights(path: str | Path, weights: dict[str, np.ndarray], **meta: str) -> None:
    """Write the weights (float32, compressed) and text metadata to an ``.npz`` file."""
    arrays = {k: np.asarray(v, dtype=np.float32) for k, v in weights.items()}
    arrays.update({f"meta_{k}": np.array(str(v)) for k, v in meta.items()})
    path = Path(path)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)


def train(
    instances: Sequence[Instance],
    *,
    rounds: int = 3,
    epochs: int = 30,
    hidden: int = 32,
    n_layers: int = 2,
    lr: float = 3e-3,
    seed: int = 0,
    time_limit: float = 30.0,
    log: Callable[[str], None] | None = None,
) -> tuple[dict[str, np.ndarray], list[float]]:
    """DAgger: label the optimal policy's beliefs, fit, then add the learner's beliefs, refit.

    Parameters
    ----------
    instances
        Training instances; each must be solvable to optimality within ``time_limit``
        (instances whose solve stops at a limit are left out: their labels are not exact).
    rounds
        Rounds of learner roll-outs after the first fit (0: behaviour cloning only).
    epochs
        Passes over the aggregated data per fit.

    Returns
    -------
    weights, losses
        The final weights and the loss of every epoch of every fit.
    """
    from ..exact.solve import SolveStatus, solve

    say = log or (lambda _m: None)
    t0 = time.perf_counter()
    insts, opts = [], []
    for inst in instances:
        res = solve(inst, time_limit)
        if res.status is SolveStatus.OPTIMAL:
            insts.append(inst)
            opts.append(res.policy)
    say(f"{len(insts)} of {len(instances)} instances solved ({time.perf_counter() - t0:.1f} s)")
    data = Dataset()
    n = collect(insts, opts, data, None)
    samples = list(data.samples.values())
    xs = np.concatenate([s.x for s in samples])
    mean, std = xs.mean(axis=0), xs.std(axis=0) + 1e-6
    weights = _init(np.random.default_rng(seed), hidden, n_layers, mean, std)
    losses: list[float] = []
    for r in range(rounds + 1):
        samples = list(data.samples.values())
        weights, ls = fit(samples, weights, epochs=epochs, lr=lr, seed=seed + r)
        losses += ls
        say(f"round {r}: {n} new, {len(samples)} samples, loss {ls[0]:.4f} -> {ls[-1]:.4f} "
            f"({time.perf_counter() - t0:.1f} s)")
        if r < rounds:
            n = collect(insts, opts, data, weights)
    return weights, losses


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sh_opt.rl.imitation``: train and write the weights."""
    ap = argparse.ArgumentParser(prog="python -m sh_opt.rl.imitation", description=__doc__
                                 .split("\n")[0])
    ap.add_argument("--out", required=True, help="output .npz file")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--instances", type=int, default=300, help="training instances")
    ap.add_argument("--min-nodes", type=int, default=8)
    ap.add_argument("--max-nodes", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=3, help="DAgger rounds after the first fit")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--hidden", type=int, default=32)
    ap.add_argument("--layers", type=int, default=2)
    ap.add_argument("--lr", type=float, default=3e-3)
    args = ap.parse_args(argv)
    insts = training_instances(args.seed, args.instances, (args.min_nodes, args.max_nodes))
    t0 = time.perf_counter()
    weights, losses = train(insts, rounds=args.rounds, epochs=args.epochs, hidden=args.hidden,
                            n_layers=args.layers, lr=args.lr, seed=args.seed,
                            log=lambda m: print(m, file=sys.stderr, flush=True))
    cmd = "python -m sh_opt.rl.imitation " + " ".join(sys.argv[1:] if argv is None else argv)
    save_weights(args.out, weights, command=cmd, final_loss=f"{losses[-1]:.6f}",
                 train_time_s=f"{time.perf_counter() - t0:.1f}")
    print(f"wrote {args.out} (final loss {losses[-1]:.4f}, "
          f"{time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
