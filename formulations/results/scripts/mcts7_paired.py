"""Scratch (mcts7): the pre-registered paired measurement of ``mcts`` against the paper's
policies (protocol in ``formulations/results/mcts7-protocol.md``), and paired comparisons of ``mcts`` settings;
a thin user of ``_paired.py`` (per-hunt costs cached in /tmp/mcts7/cache).

    .venv/bin/python formulations/results/scripts/mcts7_paired.py protocol tpp100 100-109 30
    .venv/bin/python formulations/results/scripts/mcts7_paired.py compare tpp100 0-3 12 \\
        mcts '{"root_rollout": 4}'

``protocol``: every paper policy (``_paired.PAPER``; a refusal is printed), ``salesman-replan``
and ``mcts`` with the benchmark's settings (``bench_anytime.anytime_policies``) on
``sample_arrangements(inst, N, seed)`` for each seed; per policy the mean over all hunts; the
best paper policy = the paper policy of least mean over all hunts; ``mcts`` minus it, per hunt,
95% interval (``sh_opt.stats.paired_difference``) as a fraction of its mean; the same per seed.
``compare``: a setting against the default ``mcts`` and ``salesman`` on the same hunts.
Not part of the package (an analysis script).
"""
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _paired import PAPER, ci, inst_of, pct, run  # noqa: E402

CACHE = Path("/tmp/mcts7/cache")


def seeds_of(txt: str) -> list[int]:
    """``"100-109"`` or ``"0,1,3"``."""
    if "-" in txt:
        a, b = txt.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in txt.split(",")]


def default_mcts(fam: str) -> dict:
    from bench_anytime import anytime_policies

    inst = inst_of(fam)
    return anytime_policies(len(inst.support - {inst.start}))["mcts"]


def pooled(fam, seeds, n, name, params):
    res = [run(CACHE, fam, s, n, name, params) for s in seeds]
    if any("refused" in r for r in res):
        return None, res
    return np.concatenate([r["costs"] for r in res]), res


def ms_of(res) -> float:
    return 1e3 * sum(sum(r["dec_s"]) for r in res) / sum(sum(r["visits"]) for r in res)


def protocol(fam: str, seeds: list[int], n: int) -> None:
    inst = inst_of(fam)
    mc_params = default_mcts(fam)
    rows = {}
    for name, params in [(p, {}) for p in PAPER] + [("salesman-replan", {}),
                                                     ("mcts", mc_params)]:
        costs, res = pooled(fam, seeds, n, name, params)
        if costs is None:
            print(f"{fam} {name}: refused ({next(r for r in res if 'refused' in r)['refused']})")
            continue
        rows[name] = (costs, res)
    best = min((p for p in PAPER if p in rows), key=lambda p: rows[p][0].mean())
    bc = rows[best][0]
    print(f"{fam} ({inst.name}, {len(inst.support - {inst.start})} support), seeds {seeds[0]}-"
          f"{seeds[-1]} x {n} = {len(bc)} hunts; best paper policy: {best} {bc.mean():.1f}")
    print("| policy | mean | vs best paper, paired 95% | ms/decision | CPU s |")
    print("|---|---:|---|---:|---:|")
    for name, (costs, res) in rows.items():
        vs = "—" if name == best else pct(ci(costs, bc))
        cpu = sum(r["cpu"] for r in res)
        print(f"| {name} | {costs.mean():.1f} | {vs} | {ms_of(res):.1f} | {cpu:.0f} |")
    mc = rows["mcts"][0]
    d = ci(mc, bc)
    print(f"mcts vs {best}: {pct(d)}; target (whole interval below -5%): "
          f"{'MET' if d[2] < -0.05 else 'NOT MET'}; hunts with mcts < best: "
          f"{int(np.sum(mc < bc))}/{len(mc)}")
    print("per seed: " + "; ".join(
        f"{s}: {pct(ci(rows['mcts'][1][i]['costs'], rows[best][1][i]['costs']))}"
        for i, s in enumerate(seeds)))


def compare(fam, seeds, n, name, params) -> None:
    base = default_mcts(fam)
    if name == "mcts":
        params = {**base, **params}
    c, res = pooled(fam, seeds, n, name, params)
    cs, _ = pooled(fam, seeds, n, "salesman", {})
    cd, _ = pooled(fam, seeds, n, "mcts", base)
    print(f"{fam} seeds={seeds} x {n} {name} {params}: {c.mean():.1f} vs salesman "
          f"{cs.mean():.1f} {pct(ci(c, cs))}; vs mcts-default {cd.mean():.1f} "
          f"{pct(ci(c, cd, cd.mean()))}; {ms_of(res):.0f} ms/dec", flush=True)


if __name__ == "__main__":
    mode, fam, seeds, n = sys.argv[1], sys.argv[2], seeds_of(sys.argv[3]), int(sys.argv[4])
    if mode == "protocol":
        protocol(fam, seeds, n)
    else:
        compare(fam, seeds, n, sys.argv[5], json.loads(sys.argv[6]) if len(sys.argv) > 6
                else {})
