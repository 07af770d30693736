"""``robot-lab``: the robot evaluation on the lab's real map with the ten real arrangements.

The paper: Prob-Prox, Exhaustive Bayesian and Offline Optimal ran on a real robot in the lab
(7 location nodes plus the start), on ten arrangements sampled from the prior and set up by
hand; the robot walked the map's shortest paths, observing as it went; "each reported result
is the average of ten trials"; Bayesian beat Prob-Prox and was beaten by Offline Optimal. In
the example trial shown, Bayesian took the same path as Offline Optimal, "approximately 60
meters", and Prob-Prox 104.63 meters.

Here: ``instances/paper/lab_incomplete.json`` (edge lengths are the robot's odometer
readings, shortest paths elsewhere) with its stored arrangements Exp0..Exp9, the ``walk``
movement model as the robot did, every policy on each real arrangement; the exact expectation
over the prior (``walk``, and ``direct`` with the proved optimum); and a search of every
arrangement for the paper's example (Bayesian = Offline Optimal, Prob-Prox much longer).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..formats import read
from ..hunt import policy_rng, prepare_policy, run_hunt
from ..instance import Instance
from ..policies.base import get
from ..simulate import simulate
from ..stats import mean_ci, paired_tests
from ._common import (
    ExperimentResult,
    RunOptions,
    Timer,
    bar_with_ci,
    fmt,
    fmt_p,
    markdown_table,
    out_dir,
    paper_policies,
    write_table,
    write_text,
)
from ._findings import BAYES, OFF, PP

__all__ = ["run", "find_lab", "PAPER_EXAMPLE"]

PAPER_EXAMPLE = {"bayes_and_offline_m": 60.0, "prob_prox_m": 104.63}
ROBOT_POLICIES = (PP, BAYES, OFF)


def find_lab() -> Path:
    """``instances/paper/lab_incomplete.json`` of this checkout (or of the working folder)."""
    for root in (Path(__file__).resolve().parents[2], Path.cwd()):
        path = root / "instances" / "paper" / "lab_incomplete.json"
        if path.exists():
            return path
    raise FileNotFoundError("instances/paper/lab_incomplete.json not found (run from the "
                            "repository, or pass the instance explicitly)")


def _example_search(inst: Instance) -> pd.DataFrame:
    """Every arrangement where Bayesian's walk is as short as the offline optimum's, sorted by
    closeness to the paper's example (about 60 m for both, 104.63 m for Prob-Prox)."""
    weighted = inst.all_arrangements()
    arrs = [a for a, _ in weighted]
    sim = simulate(inst, list(ROBOT_POLICIES), arrangements=arrs, movement="walk")
    wide = sim.pivot(index="hunt", columns="policy", values="cost")
    wide["prior_probability"] = [p for _, p in weighted]
    wide["arrangement"] = [_describe(inst, a) for a in arrs]
    same = wide[np.isclose(wide[BAYES], wide[OFF], rtol=1e-9)].copy()
    ex = PAPER_EXAMPLE
    same["distance_to_paper_example"] = (
        (same[OFF] - ex["bayes_and_offline_m"]).abs() + (same[PP] - ex["prob_prox_m"]).abs()
    )
    return same.sort_values("distance_to_paper_example").reset_index(drop=True)


def _describe(inst: Instance, arrangement) -> str:
    return ", ".join(
        f"{o.name}@{'+'.join(inst.nodes[n] for n in o.placements[j].nodes)}"
        for o, j in zip(inst.objects, arrangement, strict=True)
    )


def _paths(inst: Instance, policies, arrangements) -> pd.DataFrame:
    """Node sequences walked by each policy on each real arrangement (the reference loop)."""
    rows = []
    for name in policies:
        policy = get(name)
        prepare_policy(policy, inst, policy_rng(0, name))
        for arr in arrangements:
            rec = run_hunt(inst, policy, arr.placement, "walk")
            rows.append({"arrangement": arr.name, "policy": name, "cost_m": rec.cost,
                         "path": " > ".join(inst.nodes[n] for n in rec.path)})
    return pd.DataFrame(rows)


def run(out, options: RunOptions | None = None, instance: str | Path | None = None):
    """Run the robot study and write tables, ``figures/robot_distance.png`` and
    ``summary.md`` under ``out``."""
    from ..batch.runner import run_batch

    options = options or RunOptions()
    timer = Timer()
    out = out_dir(out)
    path = Path(instance) if instance is not None else find_lab()
    inst = read(path)
    policies = paper_policies()
    sim = simulate(inst, policies, arrangements="stored", movement="walk")
    names = [a.name for a in inst.arrangements]
    runs = sim.pivot(index="hunt", columns="policy", values="cost")[policies]
    runs.index = pd.Index(names, name="arrangement")
    stats_rows = []
    for p in policies:
        mean, _, _, lo, hi = mean_ci(runs[p].to_numpy(float))
        stats_rows.append({"policy": p, "mean_m": mean, "ci95_low": lo, "ci95_high": hi,
                           "min_m": runs[p].min(), "max_m": runs[p].max()})
    ten = pd.DataFrame(stats_rows).set_index("policy")
    tests = paired_tests(sim)
    prior = {}  # the optimum is the same under both movements (formulations/optimal.md)
    for movement in ("walk", "direct"):
        prior[movement] = run_batch(
            [path], policies,
            options.batch_config(out / f"results_{movement}.parquet", movement=movement),
        )
    example = _example_search(inst)
    tables = {
        "robot_runs": runs, "robot_runs_summary": ten, "robot_paired_tests": tests,
        "robot_paths": _paths(inst, [p for p in ROBOT_POLICIES if p in policies],
                              inst.arrangements),
        "prior_expectation_walk": prior["walk"].frame,
        "prior_expectation_direct": prior["direct"].frame,
        "example_search": example,
    }
    for name, table in tables.items():
        write_table(table, out, name)
    (out / "figures").mkdir(exist_ok=True)
    fig = out / "figures" / "robot_distance.png"
    ax = bar_with_ci(ten.index, ten["mean_m"], ten["mean_m"] - ten["ci95_low"],
                     ten["ci95_high"] - ten["mean_m"], "travel distance [m]",
                     "Ten real arrangements, walk movement (95% CI)")
    from ..analysis import save

    save(ax, fig)
    failures = prior["walk"].failures + prior["direct"].failures
    text = _summary(inst, path, tables, policies, timer.elapsed, failures)
    summary = write_text(out / "summary.md", text)
    return ExperimentResult("robot-lab", out, summary, tables, [fig], failures, timer.elapsed)


def _summary(inst, path, tables, policies, wall, failures) -> str:
    ten, runs, tests = tables["robot_runs_summary"], tables["robot_runs"], tables[
        "robot_paired_tests"]
    lines = [
        "# robot-lab: the lab's real map, the ten real arrangements, walk movement",
        "",
        f"Instance `{path.name}`: {inst.n_nodes} nodes ({len(inst.support)} possible locations "
        f"and the start `{inst.nodes[inst.start]}`), {inst.n_objects} objects, "
        f"{len(inst.arrangements)} stored arrangements; {wall:.1f} s.",
        "",
        "## Travel distance on each real arrangement [m]",
        "",
        markdown_table(runs),
        "",
        "## Mean of the ten runs [m] (95% CI)",
        "",
        markdown_table(ten),
        "",
        "## The paper's findings beside ours",
        "",
    ]
    if all(p in ten.index for p in ROBOT_POLICIES):
        m = ten["mean_m"]
        order_ok = m[OFF] <= m[BAYES] <= m[PP]
        lines.append(
            f'- *"Exhaustive Bayesian search outperformed the Probability-Proximity algorithm '
            f'and was outperformed by Offline Optimal"* (average of ten trials): ours '
            f"{fmt(m[OFF])} m (offline) <= {fmt(m[BAYES])} m (bayes-open-loop) <= "
            f"{fmt(m[PP])} m (prob-prox): {'agrees' if order_ok else 'differs'}."
        )
        for a, b in ((BAYES, PP), (OFF, BAYES)):
            t = tests[((tests.policy_a == a) & (tests.policy_b == b))
                      | ((tests.policy_a == b) & (tests.policy_b == a))]
            if len(t):
                lines.append(f"  Paired t-test over the ten runs, `{a}` vs `{b}`: "
                             f"p = {fmt_p(float(t.iloc[0].p_value))}.")
    same = runs[np.isclose(runs[BAYES], runs[OFF], rtol=1e-9)] if BAYES in runs else runs[:0]
    ex = tables["example_search"]
    text = (f'- *"Exhaustive Bayesian produced the same path as the Offline Optimal algorithm, '
            f'approximately 60 meters; the Probability-Proximity path was 104.63 meters"*: '
            f"on the real arrangements, Bayesian's walk equals the offline optimum's on "
            f"{', '.join(same.index) or 'none'}")
    if len(same):
        text += (f" ({fmt(same[OFF].iloc[0])} m; Prob-Prox there "
                 f"{', '.join(fmt(v) for v in same[PP])} m)")
    text += (f". The longest Prob-Prox run is {fmt(runs[PP].max())} m "
             f"({runs[PP].idxmax()}: Bayesian {fmt(runs.loc[runs[PP].idxmax(), BAYES])} m, "
             f"offline {fmt(runs.loc[runs[PP].idxmax(), OFF])} m).")
    lines.append(text)
    if len(ex):
        best = ex.iloc[0]
        lines.append(
            f"  Over all {inst.n_arrangements} arrangements, {len(ex)} give Bayesian the "
            f"offline optimum's length; the closest to the paper's example is "
            f"`{best['arrangement']}`: both {fmt(best[OFF])} m, Prob-Prox {fmt(best[PP])} m. "
            "The paper's metres are the robot's real paths (odometry, detours), so only the "
            "pattern, not the decimals, can be compared."
        )
    walk, direct = tables["prior_expectation_walk"], tables["prior_expectation_direct"]
    cols = ["policy", "method", "expected_cost", "ratio_to_offline", "gap_to_optimum",
            "status"]
    methods = ", ".join(sorted(set(walk["method"]) | set(direct["method"])))
    lines += ["", f"## Expected distance over the prior ({methods})", "", "Walk movement:", "",
              markdown_table(walk[cols], index=False), "",
              "Direct movement (the exact solver's optimum is for this model):", "",
              markdown_table(direct[cols], index=False), "",
              "Walked paths: `tables/robot_paths.csv`; arrangement search: "
              "`tables/example_search.csv`; figure: `figures/robot_distance.png`."]
    if failures:
        lines += ["", f"**{len(failures)} failure(s)**:", ""] + [f"- {m}" for m in failures]
    return "\n".join(lines) + "\n"
