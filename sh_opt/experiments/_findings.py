"""Our numbers beside the paper's reported findings, as Markdown (used by the summaries).

The paper's statements are quoted from its evaluation section; each table row says what we
measured and whether it agrees. Significance is at the 5% level of a paired t-test over the
trials (the paper used two-sample t-tests over hunts); with exact expected costs per trial the
only noise left is the variation between trials.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ._common import fmt, fmt_p, markdown_table

__all__ = ["paper_sizes_findings", "pair", "verdict"]

OFF, OPT, BAYES, PP, PROX, PROB, TSP = (
    "offline-optimal", "optimal", "bayes-open-loop", "prob-prox", "proximity", "probability",
    "salesman",
)


def pair(tests: pd.DataFrame, group, a: str, b: str) -> tuple[float, float]:
    """(mean of a - b, p-value) of the paired test of ``a`` and ``b`` in ``group``."""
    t = tests[tests["group"] == group]
    hit = t[(t.policy_a == a) & (t.policy_b == b)]
    if len(hit):
        return float(hit.iloc[0].mean_diff), float(hit.iloc[0].p_value)
    hit = t[(t.policy_a == b) & (t.policy_b == a)]
    if len(hit):
        return -float(hit.iloc[0].mean_diff), float(hit.iloc[0].p_value)
    return math.nan, math.nan


def verdict(expected: str | None, p: float) -> str:
    """``agrees`` / ``differs`` against the paper's ``significant``/``not significant``."""
    if expected is None:
        return "(paper silent)"
    ours = "significant" if (not math.isnan(p) and p < 0.05) else "not significant"
    return "agrees" if ours == expected else "differs"


def _means(df: pd.DataFrame, n: int) -> pd.Series:
    return df[df.n_nodes == n].groupby("policy")["expected_cost"].mean()


def paper_sizes_findings(df, tables, sizes, sweep_s: float) -> list[str]:
    """The comparison section of the ``paper-sizes`` summary."""
    tests = tables["paired_tests_by_size"]
    have = set(df["policy"])
    lines = ["## The paper's findings beside ours", ""]

    # 1. bounded by salesman and the offline optimum
    rows = []
    for n in sizes:
        m = _means(df, n)
        low = OFF in m and all(m[OFF] <= v * (1 + 1e-12) for v in m)
        above = [p for p in m.index if TSP in m and p != TSP and m[p] > m[TSP]]
        rows.append({"n_nodes": n, "offline optimum lowest": low,
                     "policies above salesman": ", ".join(above) or "none"})
    lines += ['1. *"The results are bounded by the Traveling Salesman and Offline Optimal '
              'searches."*', "", markdown_table(pd.DataFrame(rows), index=False), ""]

    # 2. proximity ~ probability, both beaten by prob-prox; 3. all beaten by Bayesian
    rows = []
    for n in sizes:
        m = _means(df, n)
        d, p = pair(tests, n, PROX, PROB)
        d2, p2 = pair(tests, n, PP, PROX)
        d3, p3 = pair(tests, n, PP, PROB)
        d4, p4 = pair(tests, n, BAYES, PP)
        rows.append({
            "n_nodes": n,
            "proximity - probability": d, "p": fmt_p(p),
            "prob-prox - proximity": d2, "p ": fmt_p(p2),
            "prob-prox - probability": d3, "p  ": fmt_p(p3),
            "bayes - prob-prox": d4, "p   ": fmt_p(p4),
            "bayes best heuristic": bool(BAYES in m and all(
                m[BAYES] <= m[h] * (1 + 1e-12) for h in (PP, PROX, PROB) if h in m)),
        })
    lines += ['2. *"The Probability-based and Proximity-based heuristics performed almost '
              'identically, and were outperformed by the Probability-Proximity algorithm. They '
              'are all outperformed by the exhaustive Bayesian search."* Mean paired '
              'differences of expected distance (negative = first is shorter) and p-values:',
              "", markdown_table(pd.DataFrame(rows), index=False), ""]

    # 4. the significance statements
    rows = []
    for n in sizes:
        exp_off = "not significant" if n < 5 else ("significant" if n > 5 else None)
        exp_bp = "not significant" if n < 5 else ("significant" if n > 6 else None)
        _, p1 = pair(tests, n, OFF, BAYES)
        _, p2 = pair(tests, n, OFF, PP)
        _, p3 = pair(tests, n, BAYES, PP)
        rows.append({"n_nodes": n,
                     "offline vs bayes p": fmt_p(p1), "paper": exp_off or "-",
                     "verdict": verdict(exp_off, p1),
                     "offline vs prob-prox p": fmt_p(p2), "paper ": exp_off or "-",
                     "verdict ": verdict(exp_off, p2),
                     "bayes vs prob-prox p": fmt_p(p3), "paper  ": exp_bp or "-",
                     "verdict  ": verdict(exp_bp, p3)})
    effect = []
    for n in sizes:
        m = _means(df, n)
        if all(p in m for p in (OFF, BAYES, PP)):
            effect.append(f"{n}: bayes {100 * (m[BAYES] / m[OFF] - 1):.1f}% and prob-prox "
                          f"{100 * (m[PP] / m[OFF] - 1):.1f}% above offline")
    lines += ['3. *"No statistically significant differences between Offline Optimal, '
              'Exhaustive Bayesian and Probability-Proximity for environments smaller than 5 '
              'nodes; for larger than 5, significant between Offline Optimal and both; for '
              'larger than 6, significant between Exhaustive Bayesian and '
              'Probability-Proximity."*', "", markdown_table(pd.DataFrame(rows), index=False),
              "", "Our tests pair the policies on each trial's exact expected cost, so only the "
              "variation between trials is left as noise; the paper's two-sample tests over "
              "sampled hunts carry the hunt-to-hunt variation too, and detect less. The "
              "effects themselves, by size (mean distances): " + "; ".join(effect) + ".", ""]

    # 5. run time
    dt = tables["decision_time_by_size"]
    rows = []
    for n in sizes:
        row = {"n_nodes": n}
        for p in (BAYES, OPT, PP):
            if (n, p) in dt.index:
                row[f"{p} mean decision s"] = dt.loc[(n, p), "mean"]
                row[f"{p} max decision s"] = dt.loc[(n, p), "max"]
        st = tables["runtime_by_size"]
        if (n, OPT) in st.index:
            row["optimal mean solve s"] = st.loc[(n, OPT), "mean"]
        rows.append(row)
    lines += ['4. *"For maps larger than 8 nodes ... the time to calculate the path becomes '
              'greater than 5 seconds"; "we estimate it would take approximately 8 days to run '
              '80000 experiments on a 9 node graph."* Ours, per decision:', "",
              markdown_table(pd.DataFrame(rows), index=False), "",
              _scaling_sentence(tables["exhaustive_scaling"], dt, sizes, sweep_s), ""]

    # 6. the Bayes-optimal policy
    if OPT in have and BAYES in have:
        rows = []
        for n in sizes:
            g = df[(df.n_nodes == n) & (df.policy == BAYES)]
            gaps = g["gap_to_optimum"].to_numpy(float)
            gaps = gaps[np.isfinite(gaps)]
            d, p = pair(tests, n, BAYES, OPT)
            rows.append({"n_nodes": n, "trials solved": len(gaps),
                         "bayes gap to optimum, mean": gaps.mean() if len(gaps) else math.nan,
                         "max": gaps.max() if len(gaps) else math.nan,
                         "trials with gap > 0": int((gaps > 0).sum()),
                         "bayes - optimal": d, "p": fmt_p(p)})
        lines += ['5. *"an exhaustive Bayesian search algorithm that is optimal in expectation"* '
                  "(conclusion). It re-plans an open-loop order at each step, so it is not the "
                  "Bayes-optimal closed-loop policy; its gap to the proved optimum:", "",
                  markdown_table(pd.DataFrame(rows), index=False), ""]
    return lines


def _scaling_sentence(scal: pd.DataFrame, dt: pd.DataFrame, sizes, sweep_s: float) -> str:
    """Where the literal exhaustive search passes the paper's 5 s, from the measured times."""
    brute = scal["brute_force_s"]
    text = "The literal exhaustive search (permutations x arrangements, full-support instances, "
    text += "table below) needs " + ", ".join(f"{fmt(v)} s at {n}" for n, v in brute.items())
    text += " nodes for its first decision. "
    over = [n for n, v in brute.items() if v > 5.0]
    if over:
        text += f"It passes the paper's 5 s at {over[0]} nodes. "
    elif len(brute) >= 2 and brute.iloc[-2] > 0:
        factor = brute.iloc[-1] / brute.iloc[-2]
        n, v = int(brute.index[-1]), float(brute.iloc[-1])
        steps = 0
        while v <= 5.0 and factor > 1 and steps < 20:
            v, n, steps = v * factor, n + 1, steps + 1
        text += (f"Its last measured growth, x{factor:.3g} per node, extrapolates past 5 s at "
                 f"{n} nodes (not measured). ")
    big = max(sizes)
    if (big, BAYES) in dt.index:
        text += (f"The Held-Karp form (`bayes-open-loop`) takes at most "
                 f"{fmt(dt.loc[(big, BAYES), 'max'])} s per decision at {big} nodes. ")
    return text + f"This whole sweep (every size, trial and policy) took {sweep_s:.1f} s."
