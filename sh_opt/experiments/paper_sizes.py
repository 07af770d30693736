"""``paper-sizes``: the paper's increasing-complexity study (graph sizes 3 to 10).

The paper: for each size, 100 trials (a generated graph and distribution model) of 100 hunts
each and algorithm; the mean travel distance per size with 95% CIs, two-sample t-tests, and
the run time on a log scale; exhaustive Bayesian search stopped at 8 nodes (more than 5 s per
path beyond; about 8 days estimated for the 80,000 hunts at 9 nodes).

Here: the same generator rules (:func:`sh_opt.generate`), the same sizes and trial counts; per
trial the *exact* expected cost of every policy by default (the limit of the paper's 100-hunt
mean; ``method="monte-carlo"`` runs the paper's 100 simulated hunts instead), paired t-tests
over the trials, and a first-decision timing of the literal exhaustive search (permutations x
arrangements, ``bayes-open-loop-brute``) against its Held-Karp form on instances whose every
non-start node may hold every object, to show where the exhaustive search stops scaling.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np
import pandas as pd

from .. import analysis
from ..batch.runner import common_instances
from ..belief import Belief
from ..formats import write
from ..generate import generate
from ..hunt import policy_rng, prepare_policy
from ..policies.base import get
from ._common import (
    ExperimentResult,
    RunOptions,
    Timer,
    markdown_table,
    out_dir,
    paper_policies,
    wide,
    write_table,
    write_text,
)
from ._findings import paper_sizes_findings

__all__ = ["run", "PARAMS", "QUICK_PARAMS", "instance_seed", "exhaustive_scaling"]

PARAMS = {"sizes": tuple(range(3, 11)), "trials": 100, "hunts": 100, "brute_max": 7}
QUICK_PARAMS = {"sizes": (3, 4, 5, 6), "trials": 5, "hunts": 30, "brute_max": 5}


def instance_seed(seed: int, n: int, trial: int) -> int:
    """Generator seed of trial ``trial`` at size ``n`` (independent streams per size/trial)."""
    return int(np.random.SeedSequence([seed, n, trial]).generate_state(1)[0])


def make_instances(folder: Path, sizes, trials: int, seed: int) -> list[Path]:
    """Write the paper-rule instances ``paper-nNN-tTTT.json``; return their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for n in sizes:
        for t in range(trials):
            path = folder / f"paper-n{n:02d}-t{t:03d}.json"
            write(generate(n, seed=instance_seed(seed, n, t), name=path.stem), path)
            paths.append(path)
    return paths


def exhaustive_scaling(sizes, seed: int = 0, repeats: int = 3) -> pd.DataFrame:
    """First-decision time of the literal exhaustive search against the Held-Karp DP.

    Instances: ``n`` nodes, 4 objects, each possible at every node except the start (support
    ``n - 1``, ``(n - 1)^4`` arrangements), so the brute force meets ``(n - 1)!`` orders.
    Times are medians of ``repeats`` runs (one run where the brute force takes over 1 s).
    """
    rows = []
    for n in sizes:
        inst = generate(n, min_locations=n - 1, max_locations=n - 1, exclude_start=True,
                        seed=instance_seed(seed, n, 10_000))
        belief = Belief.prior(inst).observe_mask(inst.start, 0)
        times = {}
        for name in ("bayes-open-loop-brute", "bayes-open-loop"):
            policy = get(name)
            prepare_policy(policy, inst, policy_rng(seed, name))
            runs = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                policy.choose(belief)
                runs.append(time.perf_counter() - t0)
                if runs[-1] > 1.0:
                    break
            times[name] = statistics.median(runs)
        rows.append({
            "n_nodes": n, "support_size": len(inst.support),
            "arrangements": inst.n_arrangements,
            "brute_force_s": times["bayes-open-loop-brute"],
            "held_karp_s": times["bayes-open-loop"],
            "speed_up": times["bayes-open-loop-brute"] / times["bayes-open-loop"],
        })
    return pd.DataFrame(rows).set_index("n_nodes")


def run(out, options: RunOptions | None = None) -> ExperimentResult:
    """Run the study and write ``results.parquet``, ``tables/``, ``figures/`` and
    ``summary.md`` under ``out``."""
    from ..batch.runner import run_batch

    options = options or RunOptions()
    timer = Timer()
    out = out_dir(out)
    params = QUICK_PARAMS if options.quick else PARAMS
    policies = paper_policies()
    paths = make_instances(out / "instances", params["sizes"], params["trials"], options.seed)
    batch = run_batch(paths, policies,
                      options.batch_config(out / "results.parquet", n_hunts=params["hunts"]))
    sweep_s = timer.elapsed
    # every comparison over the instances on which every policy has a row (a failed or skipped
    # policy would otherwise make the means of different policies cover different instances)
    df = common_instances(batch.frame, policies)
    tables = {
        "distance_by_size": analysis.size_table(df, "expected_cost"),
        "ratio_to_offline_by_size": analysis.size_table(df, "ratio_to_offline"),
        "gap_to_optimum_by_size": analysis.size_table(df, "gap_to_optimum"),
        "decision_time_by_size": analysis.size_table(df, "decision_time_s"),
        "runtime_by_size": analysis.size_table(df, "runtime_s"),
        "paired_tests_by_size": analysis.paired_tests(df, by="n_nodes"),
        "exhaustive_scaling": exhaustive_scaling(
            [n for n in params["sizes"] if n <= params["brute_max"]], options.seed
        ),
    }
    for name, table in tables.items():
        write_table(table, out, name)
    figures = _figures(df, policies, tables["exhaustive_scaling"], out / "figures")
    text = _summary(df, tables, params, policies, options, sweep_s, batch.failures)
    summary = write_text(out / "summary.md", text)
    return ExperimentResult("paper-sizes", out, summary, tables, figures, batch.failures,
                            timer.elapsed)


def _figures(df, policies, scaling: pd.DataFrame, folder: Path) -> list[Path]:
    """Distance and decision time against size (with the exhaustive search's first-decision
    times overlaid), and the per-instance wall time of each policy."""
    folder.mkdir(exist_ok=True)
    paths = [folder / f"{n}.png" for n in ("distance_vs_size", "runtime_vs_size",
                                            "solve_time_vs_size")]
    analysis.save(analysis.plot_cost_vs_size(df, policies=policies), paths[0])
    ax = analysis.plot_time_vs_size(df, policies=policies)
    if len(scaling):
        ax.plot(scaling.index, scaling["brute_force_s"], "k--", marker="s",
                label="exhaustive, literal (first decision, full support)")
        ax.plot(scaling.index, scaling["held_karp_s"], "k:", marker="^",
                label="exhaustive, Held-Karp (same instances)")
        ax.legend(fontsize="x-small", loc="upper left")
    analysis.save(ax, paths[1])
    ax = analysis.plot_time_vs_size(df, policies=policies, value="runtime_s")
    ax.set_title("Wall time per instance (prepare, solve, evaluate exactly)")
    analysis.save(ax, paths[2])
    return paths


def _summary(df, tables, params, policies, options, sweep_s, failures) -> str:
    sizes = params["sizes"]
    methods = ", ".join(sorted(set(df["method"])))
    lines = [
        "# paper-sizes: travel distance and run time against graph size",
        "",
        f"Sizes {sizes[0]}..{sizes[-1]}, {params['trials']} trials per size (paper-rule "
        f"instances, `sh_opt.generate`), method `{options.method}` (rows computed: {methods}; "
        f"a Monte-Carlo row is the mean of {params['hunts']} hunts), seed {options.seed}, "
        f"policies: {', '.join(policies)}. {len(df)} rows over the {df.attrs['n_instances']} "
        f"instances on which every policy has a row ({df.attrs['n_left_out']} left out); "
        f"the batch took {sweep_s:.1f} s "
        f"with {options.jobs} job(s){' (quick)' if options.quick else ''}.",
        "",
        "## Mean expected travel distance per size (mean over trials)",
        "",
        markdown_table(wide(tables["distance_by_size"], "mean", policies)),
        "",
        "## Mean ratio to the offline optimum per size",
        "",
        markdown_table(wide(tables["ratio_to_offline_by_size"], "mean", policies)),
        "",
    ]
    lines += paper_sizes_findings(df, tables, sizes, sweep_s)
    lines += [
        "",
        "## Exhaustive search: first decision, literal brute force vs Held-Karp DP",
        "",
        "Instances with every non-start node possible for each of 4 objects.",
        "",
        markdown_table(tables["exhaustive_scaling"]),
        "",
        "Figures: `figures/distance_vs_size.png`, `figures/runtime_vs_size.png` (decision time, "
        "log scale, with the exhaustive search's first decisions), "
        "`figures/solve_time_vs_size.png`. Tables: `tables/*.csv`. Rows: `results.parquet` "
        "(schema of `sh_opt.batch.schema`).",
    ]
    if failures:
        lines += ["", f"**{len(failures)} failure(s)**:", ""]
        lines += [f"- {m}" for m in failures[:20]]
    return "\n".join(lines) + "\n"
