"""DQN with experience replay on one instance (the paper's Section IV-A), in PyTorch.

PyTorch is imported inside :func:`train` only (``pip install 'sh_opt[dqn]'``). Acting (the
epsilon-greedy moves, the test episodes and the trained policy's decisions) uses a NumPy
forward pass over the network's weights (:func:`q_values`), so the policy that is tested is,
bit for bit, the policy that is kept.

Schedule, per gradient step ``t`` of ``T = epochs * steps_per_epoch``: learning rate
``lr * (1 - t / T)`` (linear to 0 at the end, the paper's 0.05 -> 0 over 40 epochs) and
``epsilon = max(eps_final, eps_start - eps_decay * t / steps_per_epoch)`` (0.1 less per epoch,
0.02 from the tenth epoch on). One environment step and, once the buffer holds a batch, one
gradient step (Huber loss on the masked one-step target ``r + gamma max_a' Q_target(s', a')``)
per training step. After each epoch the greedy policy is tested on ``test_episodes`` fixed
arrangements drawn once from the seed, or, where the instance has at most ``test_episodes``
arrangements, on all of them weighted by their prior probability (our choice: the test is then
the exact expected cost, and the kept policy does not depend on sampling luck); the weights
with the lowest test cost are kept (the first such epoch on ties).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import PolicyError
from ..policies.base import select
from .env import HuntEnv

__all__ = [
    "TrainResult", "q_values", "greedy", "evaluation_set", "greedy_cost", "train", "import_torch",
]

Layers = list[tuple[np.ndarray, np.ndarray]]


def import_torch():
    """Import PyTorch, or raise a :class:`PolicyError` that says how to install it."""
    try:
        import torch
    except ImportError as exc:
        raise PolicyError(
            "policy 'dqn' needs PyTorch, which is not installed; install it with "
            "pip install 'sh_opt[dqn]'"
        ) from exc
    return torch


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train` returns.

    Attributes
    ----------
    layers
        The kept network as ``[(W, b), ...]`` float32 arrays (ReLU between layers).
    test_costs
        Mean travel cost of the greedy policy on the test arrangements after each epoch.
    best_epoch
        Index of the epoch whose weights were kept (-1 if nothing was trained).
    train_time_s
        Wall time of the training.
    steps
        Environment steps taken.
    """

    layers: Layers
    test_costs: list[float] = field(default_factory=list)
    best_epoch: int = -1
    train_time_s: float = 0.0
    steps: int = 0


def q_values(layers: Layers, obs: np.ndarray) -> np.ndarray:
    """Q-values of every action for one observation (NumPy forward pass)."""
    x = obs
    for w, b in layers[:-1]:
        x = np.maximum(x @ w.T + b, 0.0)
    w, b = layers[-1]
    return x @ w.T + b


def greedy(layers: Layers, obs: np.ndarray, mask: np.ndarray) -> int:
    """Arg-max Q over the allowed actions; ties by :func:`sh_opt.policies.select`."""
    cand = np.flatnonzero(mask)
    return select(cand, -q_values(layers, obs)[cand].astype(float))


def evaluation_set(env: HuntEnv, n: int, seed: int) -> tuple[list[tuple[int, ...]], np.ndarray]:
    """The test arrangements and their weights (summing to 1).

    Every arrangement weighted by its prior probability if there are at most ``n`` (the test
    is then the exact expected cost), else ``n`` drawn from the prior with ``seed``, weight
    ``1 / n`` each.
    """
    inst = env.instance
    if inst.n_arrangements <= n:
        arrs, w = zip(*inst.all_arrangements(), strict=True)
        w = np.array(w)
        return list(arrs), w / w.sum()
    env.reset(seed=seed)
    return [env.sample_arrangement() for _ in range(n)], np.full(n, 1.0 / n)


def greedy_cost(env: HuntEnv, layers: Layers, arrangements: list[tuple[int, ...]],
              weights: np.ndarray) -> float:
    """Weighted mean travel cost of the greedy policy over fixed arrangements."""
    memo: dict[tuple[int, int, int], int] = {}
    total = 0.0
    for arr, wt in zip(arrangements, weights, strict=True):
        obs, info = env.reset(options={"arrangement": arr})
        done = info["done"]
        while not done:
            key = env.belief.key
            if key not in memo:
                memo[key] = greedy(layers, obs, info["mask"])
            before = env.belief.node
            obs, _, done, _, info = env.step(memo[key])
            total += wt * float(env.instance.cost[before, env.belief.node])
    return float(total)


def _check(name: str, value, lo: float, integer: bool) -> None:
    ok = isinstance(value, (int, np.integer)) if integer else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok or not value >= lo:
        kind = "an integer" if integer else "a number"
        raise ValueError(f"DQN setting {name} must be {kind} >= {lo}, got {value!r}")


def train(
    env: HuntEnv,
    *,
    hidden: tuple[int, ...],
    epochs: int,
    steps_per_epoch: int,
    batch_size: int,
    buffer_size: int,
    lr: float,
    gamma: float,
    eps_start: float,
    eps_decay: float,
    eps_final: float,
    test_episodes: int,
    target_update: int,
    seed: int,
) -> TrainResult:
    """Train a Q-network on ``env``.

    Every setting is required here: the paper's values are the defaults of
    :class:`sh_opt.policies.dqn.DQN`, the one place they are written down.

    ``target_update`` is the number of gradient steps between copies into the target network
    (0: no target network). ``seed`` fixes everything: the initial weights, the episodes'
    arrangements, the exploration and the replay samples (one thread, deterministic kernels).
    """
    for name, value, lo in [("epochs", epochs, 1), ("steps_per_epoch", steps_per_epoch, 1),
                            ("batch_size", batch_size, 1), ("test_episodes", test_episodes, 1),
                            ("target_update", target_update, 0), ("seed", seed, 0)]:
        _check(name, value, lo, integer=True)
    _check("buffer_size", buffer_size, batch_size, integer=True)
    for name, value in [("lr", lr), ("gamma", gamma), ("eps_decay", eps_decay)]:
        _check(name, value, 0.0, integer=False)
    if not all(isinstance(h, (int, np.integer)) and h >= 1 for h in hidden):
        raise ValueError(f"DQN setting hidden must be positive layer widths, got {hidden!r}")
    torch = import_torch()
    threads, det = torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)
    try:
        return _train(torch, env, hidden, epochs, steps_per_epoch, batch_size, buffer_size, lr,
                      gamma, (eps_start, eps_decay, eps_final), test_episodes, target_update,
                      seed)
    finally:
        torch.set_num_threads(threads)
        torch.use_deterministic_algorithms(det)


def _forward(torch, params, x):
    for w, b in params[:-1]:
        x = torch.relu(torch.addmm(b, x, w.t()))
    w, b = params[-1]
    return torch.addmm(b, x, w.t())


def _fresh(env: HuntEnv):
    """Reset until the episode is not over at the start (it cannot always be, see _train)."""
    obs, info = env.reset()
    while info["done"]:
        obs, info = env.reset()
    return obs, info


def _train(torch, env, hidden, epochs, steps_per_epoch, batch_size, buffer_size, lr, gamma,
           eps, test_episodes, target_update, seed) -> TrainResult:
    t0 = time.perf_counter()
    s_net, s_test, s_env, s_act = np.random.SeedSequence(seed).spawn(4)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(s_net.generate_state(1)[0]))
        sizes = [env.obs_size, *hidden, env.n_actions]
        linears = [torch.nn.Linear(a, b) for a, b in zip(sizes, sizes[1:], strict=False)]
    params = [(m.weight, m.bias) for m in linears]
    live = [(w.detach().numpy(), b.detach().numpy()) for w, b in params]

    def snapshot() -> Layers:
        return [(w.copy(), b.copy()) for w, b in live]

    inst = env.instance
    if not (inst.support - {inst.start}):  # every hunt is over at the start: nothing to learn
        return TrainResult(snapshot(), train_time_s=time.perf_counter() - t0)
    tests = evaluation_set(env, test_episodes, int(s_test.generate_state(1)[0]))
    tester = HuntEnv(inst, env.use_map)  # test episodes must not disturb the training episode
    frozen = snapshot() if target_update else live  # the target network, in NumPy
    opt = torch.optim.Adam([t for wb in params for t in wb], lr=lr, fused=True)
    rng = np.random.default_rng(s_act)
    buf_o = np.zeros((buffer_size, env.obs_size), np.float32)
    buf_n = np.zeros_like(buf_o)
    buf_a = np.zeros(buffer_size, np.int64)
    buf_r = np.zeros(buffer_size, np.float32)
    buf_m = np.zeros((buffer_size, env.n_actions), bool)
    buf_d = np.zeros(buffer_size, bool)
    eps_start, eps_decay, eps_final = eps
    total, size, updates = epochs * steps_per_epoch, 0, 0
    best, best_layers, best_epoch, history = np.inf, snapshot(), -1, []

    env.reset(seed=int(s_env.generate_state(1)[0]))
    obs, info = _fresh(env)
    for epoch in range(epochs):
        for i in range(steps_per_epoch):
            t = epoch * steps_per_epoch + i
            cand = np.flatnonzero(info["mask"])
            if rng.random() < max(eps_final, eps_start - eps_decay * t / steps_per_epoch):
                act = int(cand[rng.integers(len(cand))])
            else:
                act = greedy(live, obs, info["mask"])
            nxt, reward, done, _, ninfo = env.step(act)
            j = t % buffer_size
            buf_o[j], buf_a[j], buf_r[j], buf_n[j] = obs, act, reward, nxt
            buf_m[j], buf_d[j] = ninfo["mask"], done
            size = min(size + 1, buffer_size)
            obs, info = _fresh(env) if done else (nxt, ninfo)
            if size < batch_size:
                continue
            idx = rng.integers(size, size=batch_size)
            qn = np.where(buf_m[idx], q_values(frozen, buf_n[idx]), -np.inf).max(axis=1)
            y = buf_r[idx] + np.float32(gamma) * np.where(buf_d[idx], np.float32(0.0), qn)
            q = _forward(torch, params, torch.from_numpy(buf_o[idx]))
            q = q.gather(1, torch.from_numpy(buf_a[idx])[:, None]).squeeze(1)
            loss = torch.nn.functional.smooth_l1_loss(q, torch.from_numpy(y))
            opt.param_groups[0]["lr"] = lr * (1.0 - t / total)
            opt.zero_grad()
            loss.backward()
            opt.step()
            updates += 1
            if target_update and updates % target_update == 0:
                frozen = snapshot()
        history.append(greedy_cost(tester, live, *tests))
        if history[-1] < best:
            best, best_layers, best_epoch = history[-1], snapshot(), epoch
    return TrainResult(best_layers, history, best_epoch, time.perf_counter() - t0, total)
