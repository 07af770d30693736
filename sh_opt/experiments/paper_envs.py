"""``paper-envs``: the paper's ten 8-node environments, ratio to the offline optimum.

The paper: 10 random 8-node environments, 100 hunts in each; per algorithm the ratio of its
average travel distance to that of the offline optimum, with 95% CIs; paired two-sample
t-tests (DQN against Prob-Prox, p = 0.006; DQN+Map against Bayesian, p > 0.05). Here: the
same for the other algorithms (and the Bayes-optimal policy, which the paper did not have):
the ratios, their CIs over the ten environments, and paired tests; the two DQN variants are
trained per environment and compared only with ``dqn=True`` (extra ``sh_opt[dqn]``).
"""

from __future__ import annotations

from pathlib import PurePosixPath

import pandas as pd

from .. import analysis
from ..batch.runner import common_instances
from ..formats import write
from ..generate import generate
from ._common import (
    ExperimentResult,
    RunOptions,
    Timer,
    fmt,
    fmt_p,
    markdown_table,
    out_dir,
    paper_policies,
    write_table,
    write_text,
)
from ._findings import BAYES, OPT, PP, PROB, PROX, pair
from .paper_sizes import instance_seed

__all__ = ["run", "PARAMS", "QUICK_PARAMS"]

PARAMS = {"n_nodes": 8, "environments": 10, "hunts": 100, "dqn": {}}
QUICK_PARAMS = {"n_nodes": 8, "environments": 3, "hunts": 30,
                "dqn": {"epochs": 2, "steps_per_epoch": 300, "test_episodes": 10}}
DQNS = ("dqn", "dqn-nomap")  # the paper's DQN+Map and DQN


def _dqn_policies(budget: dict) -> list:
    """The two DQN variants with the given training budget (empty: the paper's)."""
    from ..policies.base import available, get

    known = set(available(include_reference=True))
    missing = [d for d in DQNS if d not in known]
    if missing:
        raise ValueError(f"the DQN policies {missing} are not registered in this installation")
    return [get(name, **budget) for name in DQNS]


def run(out, options: RunOptions | None = None) -> ExperimentResult:
    """Run the study and write ``results.parquet``, ``tables/``, ``figures/ratio_to_offline.png``
    and ``summary.md`` under ``out``."""
    from ..batch.runner import run_batch

    options = options or RunOptions()
    timer = Timer()
    out = out_dir(out)
    params = QUICK_PARAMS if options.quick else PARAMS
    policies: list = paper_policies()
    if options.dqn:
        policies += _dqn_policies(params["dqn"])
    folder = out / "instances"
    folder.mkdir(exist_ok=True)
    paths = []
    for e in range(params["environments"]):
        path = folder / f"env-{e:02d}.json"
        seed = instance_seed(options.seed, params["n_nodes"], 1_000_000 + e)
        write(generate(params["n_nodes"], seed=seed, name=path.stem), path)
        paths.append(path)
    batch = run_batch(paths, policies,
                      options.batch_config(out / "results.parquet", n_hunts=params["hunts"]))
    policies = [p if isinstance(p, str) else p.name for p in policies]
    df = common_instances(batch.frame, policies)  # comparable means (see paper_sizes)
    per_env = df.pivot(index="instance", columns="policy", values="ratio_to_offline")
    per_env = per_env[[p for p in policies if p in per_env.columns]]
    per_env.index = pd.Index([PurePosixPath(i).stem for i in per_env.index], name="environment")
    ratio = analysis.gap_table(df.assign(family="all"), "ratio_to_offline", by="family")
    ratio = ratio.droplevel("family")
    tests = analysis.paired_tests(df, value="ratio_to_offline")
    tables = {"ratio_per_environment": per_env, "ratio_to_offline": ratio, "paired_tests": tests}
    for name, table in tables.items():
        write_table(table, out, name)
    (out / "figures").mkdir(exist_ok=True)
    fig = out / "figures" / "ratio_to_offline.png"
    analysis.save(analysis.plot_ratio_to_offline(df, policies=policies), fig)
    text = _summary(df, tables, params, policies, options, timer.elapsed, batch.failures)
    summary = write_text(out / "summary.md", text)
    return ExperimentResult("paper-envs", out, summary, tables, [fig], batch.failures,
                            timer.elapsed)


def _summary(df, tables, params, policies, options, wall, failures) -> str:
    ratio, tests = tables["ratio_to_offline"], tables["paired_tests"]
    heur = [p for p in (PP, PROX, PROB) if p in ratio.index]
    best = min(heur, key=lambda p: ratio.loc[p, "mean"]) if heur else None
    lines = [
        "# paper-envs: ten 8-node environments, ratio to the offline optimum",
        "",
        f"{params['environments']} environments of {params['n_nodes']} nodes (paper rules), "
        f"method `{options.method}` (rows: {', '.join(sorted(set(df['method'])))}; a "
        f"Monte-Carlo row is the mean of {params['hunts']} hunts), seed {options.seed}; "
        f"{wall:.1f} s; compared over the {df.attrs['n_instances']} environments on which every "
        f"policy has a row ({df.attrs['n_left_out']} left out).",
        "",
        "## Ratio of the expected travel distance to the offline optimum (95% CI over the "
        "environments)",
        "",
        markdown_table(ratio[["n", "mean", "ci95_low", "ci95_high", "max"]]),
        "",
        "## Per environment",
        "",
        markdown_table(tables["ratio_per_environment"]),
        "",
        "## The paper's findings beside ours",
        "",
    ]
    lines += _dqn_findings(ratio, tests, heur, options)
    lines += ["What the paper's comparison rests on:", ""]
    if best is not None:
        lines.append(f"- *Prob-Prox is the next best heuristic*: our best heuristic is `{best}` "
                     f"(mean ratio {fmt(ratio.loc[best, 'mean'])}): "
                     f"{'agrees' if best == PP else 'differs'}.")
    for a, b in ((BAYES, PP), (OPT, BAYES), (PP, PROX), (PROX, PROB)):
        if a in ratio.index and b in ratio.index:
            d, p = pair(tests.assign(group="all"), "all", a, b)
            sig = "significant" if p == p and p < 0.05 else "not significant"
            lines.append(f"- `{a}` vs `{b}`: mean ratio difference {fmt(d)}, paired t-test "
                         f"p = {fmt_p(p)} ({sig} at 5%).")
    lines += ["", "Figure: `figures/ratio_to_offline.png`. All paired tests: "
              "`tables/paired_tests.csv`."]
    if failures:
        lines += ["", f"**{len(failures)} failure(s)**:", ""] + [f"- {m}" for m in failures[:20]]
    return "\n".join(lines) + "\n"



def _dqn_findings(ratio, tests, heur, options) -> list[str]:
    """The paper's three DQN statements against our trained networks (or why there are none)."""
    if not options.dqn:
        return ["The DQN variants were not trained in this run (`--dqn` trains them: `dqn` = "
                "the paper's DQN+Map, `dqn-nomap` = DQN), so the paper's statements about them "
                "(DQN beats every heuristic; DQN vs Prob-Prox p = 0.006; DQN+Map vs Bayesian "
                "p > 0.05) are not re-run here.", ""]
    t = tests.assign(group="all")
    out = []
    nomap, withmap = "dqn-nomap", "dqn"
    if nomap in ratio.index and heur:
        beats = all(ratio.loc[nomap, "mean"] < ratio.loc[h, "mean"] for h in heur)
        out.append(f'- *"the DQN algorithm can outperform all other heuristics, even without '
                   f'knowing the edge costs"*: `dqn-nomap` mean ratio '
                   f"{fmt(ratio.loc[nomap, 'mean'])} vs heuristics "
                   + ", ".join(f"{h} {fmt(ratio.loc[h, 'mean'])}" for h in heur)
                   + f": {'agrees' if beats else 'differs'}.")
        d, p = pair(t, "all", nomap, PP)
        out.append(f'- *"the difference between DQN and the next best heuristic, Prob-Prox, is '
                   f'statistically significant with p = 0.006"*: ours p = {fmt_p(p)} (mean '
                   f"ratio difference {fmt(d)}).")
    if withmap in ratio.index and BAYES in ratio.index:
        d, p = pair(t, "all", withmap, BAYES)
        same = not (p == p and p < 0.05)
        out.append(f'- *"DQN+Map performs as well as Bayesian search, with no statistical '
                   f'difference (p > 0.05)"*: `dqn` vs `bayes-open-loop` p = {fmt_p(p)} (mean '
                   f"ratio difference {fmt(d)}): {'agrees' if same else 'differs'}.")
    budget = "quick (tiny) training budget" if options.quick else "the paper's training budget"
    return out + ["", f"DQN trained per environment with {budget}.", ""]
