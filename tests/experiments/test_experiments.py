"""The paper's experiments (quick parameters): files written, numbers consistent with the rows,
the robot's real arrangements, and the CLI."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import sh_opt
from sh_opt.analysis import load
from sh_opt.cli import main
from sh_opt.experiments import EXPERIMENTS, run
from sh_opt.experiments._common import paper_policies
from sh_opt.experiments.paper_sizes import QUICK_PARAMS, exhaustive_scaling, instance_seed
from sh_opt.experiments.robot_lab import find_lab

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def sizes(tmp_path_factory):
    """paper-sizes --quick, run once for the module."""
    out = tmp_path_factory.mktemp("sizes")
    return run("paper-sizes", out, quick=True)


def test_paper_sizes_writes_rows_tables_figures_and_summary(sizes):
    """One row per size x trial x policy; every table and figure is there; the summary quotes
    the paper and carries our numbers."""
    out = sizes.out
    df = load(out / "results.parquet")
    n_inst = len(QUICK_PARAMS["sizes"]) * QUICK_PARAMS["trials"]
    assert len(df) == n_inst * len(paper_policies())
    assert not sizes.failures and (df.status != "failed").all()
    for name in sizes.tables:
        assert (out / "tables" / f"{name}.csv").exists()
    for fig in ("distance_vs_size", "runtime_vs_size"):
        assert (out / "figures" / f"{fig}.png").read_bytes()[:8] == PNG
    text = sizes.summary.read_text()
    assert "bounded by the Traveling Salesman and Offline Optimal" in text
    assert "8 days" in text and "smaller than 5" in text


def test_paper_sizes_tables_are_computed_from_the_rows(sizes):
    """The distance table's means are the rows' means per size and policy; the offline
    optimum's ratio is 1 and no policy is below it."""
    df = load(sizes.out / "results.parquet")
    table = sizes.tables["distance_by_size"]
    for (n, policy), mean in table["mean"].items():
        rows = df[(df.n_nodes == n) & (df.policy == policy)]
        assert mean == pytest.approx(rows.expected_cost.mean())
    assert np.allclose(df[df.policy == "offline-optimal"].ratio_to_offline, 1.0)
    assert (df.ratio_to_offline >= 1 - 1e-9).all()


def test_paper_sizes_instances_come_from_the_seeded_generator(sizes):
    """Each instance file is generate(n, seed=instance_seed(0, n, t)) under its name."""
    path = sizes.out / "instances" / "paper-n05-t002.json"
    expect = sh_opt.generate(5, seed=instance_seed(0, 5, 2), name="paper-n05-t002")
    assert sh_opt.read(path) == expect


def test_a_rerun_of_an_experiment_resumes_and_gives_the_same_rows(sizes):
    """Running into the same folder again recomputes nothing and keeps every number."""
    before = load(sizes.out / "results.parquet")
    again = run("paper-sizes", sizes.out, quick=True)
    pd.testing.assert_frame_equal(load(again.out / "results.parquet"), before)


def test_exhaustive_scaling_compares_brute_force_and_dp_on_full_support():
    """Support n - 1 and (n - 1)^4 arrangements; the speed-up is the ratio of the two times."""
    table = exhaustive_scaling([3, 4], repeats=1)
    assert table.support_size.tolist() == [2, 3]
    assert table.arrangements.tolist() == [16, 81]
    assert np.allclose(table.speed_up, table.brute_force_s / table.held_karp_s)


def test_paper_envs_gives_ratios_per_environment(tmp_path):
    """Three 8-node environments (quick); per-environment ratios are the rows' ratios."""
    res = run("paper-envs", tmp_path, quick=True)
    df = load(tmp_path / "results.parquet")
    per_env = res.tables["ratio_per_environment"]
    assert per_env.shape == (3, len(paper_policies()))
    assert (df.n_nodes == 8).all()
    row = df[(df.instance.str.endswith("env-01.json")) & (df.policy == "prob-prox")]
    assert per_env.loc["env-01", "prob-prox"] == pytest.approx(row.ratio_to_offline.iloc[0])
    assert (tmp_path / "figures" / "ratio_to_offline.png").read_bytes()[:8] == PNG
    assert "DQN" in res.summary.read_text()


def test_robot_lab_replays_the_ten_real_arrangements_on_the_real_map(tmp_path):
    """Exp1 (ball at gc_middle, umbrella at gc_3, plant and bear at the whiteboard): the
    offline optimum walks fc-gc_3-fc-gc_middle-gc_0-whiteboard = 2 x 5.4261 + 23.6398 +
    8.7444 + 11.1192 m; the table holds simulate's costs on the stored arrangements."""
    res = run("robot-lab", tmp_path)
    runs = res.tables["robot_runs"]
    assert runs.index.tolist() == [f"Exp{i}" for i in range(10)]
    assert runs.loc["Exp1", "offline-optimal"] == pytest.approx(2 * 5.4261 + 23.6398 + 8.7444
                                                                + 11.1192)
    inst = sh_opt.read(find_lab())
    sim = sh_opt.simulate(inst, ["prob-prox"], arrangements="stored", movement="walk")
    assert runs["prob-prox"].tolist() == pytest.approx(sim.cost.tolist())
    paths = res.tables["robot_paths"]
    exp1 = paths[(paths.arrangement == "Exp1") & (paths.policy == "offline-optimal")]
    assert exp1.path.iloc[0] == "fc > gc_3 > fc > gc_middle > gc_0 > whiteboard"
    assert "104.63" in res.summary.read_text()


def test_cli_experiment_prints_the_summary_and_rejects_unknown_names(tmp_path, capsys):
    """``sh-opt experiment robot-lab --out DIR --quick`` exits 0 and prints the summary; an
    unknown experiment is a usage error."""
    assert main(["experiment", "robot-lab", "--out", str(tmp_path), "--quick",
                 "--no-progress"]) == 0
    assert "# robot-lab" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["experiment", "nope", "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert sorted(EXPERIMENTS) == ["paper-envs", "paper-sizes", "robot-lab"]


def test_paper_envs_with_dqn_trains_both_variants_per_environment(tmp_path, monkeypatch):
    """--dqn adds the paper's DQN (dqn-nomap) and DQN+Map (dqn) rows, each trained on its
    environment, and the summary sets them against the paper's three DQN statements."""
    pytest.importorskip("torch")
    from sh_opt.experiments import paper_envs

    monkeypatch.setitem(paper_envs.QUICK_PARAMS, "environments", 1)
    monkeypatch.setitem(paper_envs.QUICK_PARAMS, "dqn",
                        {"epochs": 1, "steps_per_epoch": 100, "test_episodes": 5})
    res = run("paper-envs", tmp_path, quick=True, dqn=True)
    df = load(tmp_path / "results.parquet")
    assert {"dqn", "dqn-nomap"} <= set(df.policy)
    dqn = df[df.policy.isin(["dqn", "dqn-nomap"])]
    assert (dqn.method == "exact").all() and (dqn.ratio_to_offline >= 1 - 1e-9).all()
    text = res.summary.read_text()
    assert "p = 0.006" in text and "DQN+Map performs as well as Bayesian" in text


@pytest.mark.parametrize("where", ["afile", "afile/sub"])
def test_cli_experiment_out_through_a_file_is_one_clear_line(tmp_path, capsys, where):
    """--out naming a file (or a folder under a file): exit 2, one line saying which path is
    a file, no traceback, nothing written (it said "[Errno 17] File exists: ...")."""
    (tmp_path / "afile").write_text("x")
    assert main(["experiment", "robot-lab", "--quick", "--no-progress", "--out",
                 str(tmp_path / where)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"sh-opt: error: --out {tmp_path / where}: {tmp_path / 'afile'} is a file, "
                   "not a folder")
    assert [p.name for p in tmp_path.iterdir()] == ["afile"]
