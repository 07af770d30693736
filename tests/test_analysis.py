"""sh_opt.analysis: families, gap tables, paired tests and figures on hand-made results."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from sh_opt import analysis
from sh_opt.batch.schema import COLUMNS, to_frame


def results(rows):
    """A schema frame from (instance, policy, n_nodes, cost, offline, status) tuples."""
    out = []
    for inst, pol, n, cost, offline, status in rows:
        r = {c: np.nan for c in COLUMNS}
        r.update(instance=inst, policy=pol, n_nodes=n, support_size=n, n_objects=2,
                 method="exact", expected_cost=cost, ci95_low=cost, ci95_high=cost,
                 lower_bound=offline, ratio_to_offline=cost / offline,
                 gap_to_lower_bound=cost / offline - 1, decision_time_s=1e-4 * n,
                 runtime_s=1e-3, status=status, seed=0, sh_opt_version="t",
                 instance_hash=f"h-{inst}", n_hunts=0)
        out.append(r)
    return to_frame(out)


@pytest.fixture
def df():
    """Two families (a-*, b-*) of three instances; policy q costs 1 more than p everywhere
    except one instance, where q failed."""
    rows = []
    for fam, n in (("a", 4), ("b", 6)):
        for i, base in enumerate((10.0, 12.0, 14.0)):
            inst = f"suite/{fam}-s{i}.json"
            rows.append((inst, "p", n, base, base / 1.25, "feasible"))
            q_fails = fam == "b" and i == 2
            rows.append((inst, "q", n, math.nan if q_fails else base + 1 + 0.5 * i, base / 1.25,
                         "failed" if q_fails else "feasible"))
    return results(rows)


def test_family_of_strips_folders_extensions_and_seed_suffixes():
    """The family is the stem without its trailing seed or number."""
    assert analysis.family_of("x/y/paper-n08-s12.json") == "paper-n08"
    assert analysis.family_of("hard-6x3-s0.json") == "hard-6x3"
    assert analysis.family_of("lab_incomplete.json") == "lab_incomplete"
    assert analysis.family_of("trial7") == "trial7"


def test_gap_table_gives_mean_ci_and_counts_per_family_and_policy(df):
    """Family a, policy q: ratios (11, 13.5, 16) / (8, 9.6, 11.2); its t-interval by hand."""
    table = analysis.gap_table(df, "ratio_to_offline")
    assert list(table.columns) == list(analysis.GAP_COLUMNS)
    assert table.index.tolist() == [("a", "p"), ("a", "q"), ("b", "p"), ("b", "q")]
    x = np.array([11 / 8, 13.5 / 9.6, 16 / 11.2])
    half = stats.t.ppf(0.975, 2) * x.std(ddof=1) / math.sqrt(3)
    row = table.loc[("a", "q")]
    assert row["n"] == 3 and row["failed"] == 0
    assert row["mean"] == pytest.approx(x.mean())
    assert (row["ci95_low"], row["ci95_high"]) == pytest.approx((x.mean() - half, x.mean() + half))
    assert row["max"] == pytest.approx(x.max())
    assert table.loc[("b", "q"), "n"] == 2 and table.loc[("b", "q"), "failed"] == 1
    assert table.loc[("a", "p"), "mean"] == pytest.approx(1.25)


def test_size_table_groups_by_number_of_nodes(df):
    """Rows per n_nodes and policy; the mean of p's costs is 12 at both sizes."""
    table = analysis.size_table(df)
    assert table.loc[(4, "p"), "mean"] == pytest.approx(12.0)
    assert table.loc[(6, "q"), "n"] == 2


def test_paired_tests_pair_policies_on_the_same_instance(df):
    """q - p is 1, 1.5, 2 on family a: the t-test of scipy on those pairs; the failed row is
    dropped from family b's pairs."""
    tests = analysis.paired_tests(df, by="family")
    assert list(tests.columns) == list(analysis.PAIRED_COLUMNS)
    a = tests[tests.group == "a"].iloc[0]
    assert (a.policy_a, a.policy_b, a.n_pairs) == ("p", "q", 3)
    ref = stats.ttest_rel([10, 12, 14], [11, 13.5, 16])
    assert a.mean_diff == pytest.approx(-1.5)
    assert (a.t_stat, a.p_value) == pytest.approx((ref.statistic, ref.pvalue))
    assert bool(a.significant) == (ref.pvalue < 0.05)
    assert tests[tests.group == "b"].iloc[0].n_pairs == 2


def test_paired_tests_of_identical_policies_are_undefined_not_significant(df):
    """Equal values everywhere: no t statistic, not significant."""
    same = pd.concat([df[df.policy == "p"], df[df.policy == "p"].assign(policy="p2")])
    t = analysis.paired_tests(same, baseline="p").iloc[0]
    assert (t.policy_a, t.policy_b, t.group) == ("p2", "p", "all")
    assert math.isnan(t.t_stat) and not t.significant and t.mean_diff == 0


@pytest.mark.parametrize(
    "plot", [analysis.plot_ratio_to_offline, analysis.plot_cost_vs_size, analysis.plot_time_vs_size]
)
def test_each_plot_draws_on_the_given_axes_and_returns_them(df, plot, tmp_path):
    """With an ax the function draws there and returns it; without, it makes a figure that
    save() writes as a PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    assert plot(df, ax=ax) is ax
    assert ax.has_data()
    own = plot(df)
    assert own is not ax and own.has_data()
    analysis.save(own, tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_time_plot_uses_a_log_scale_and_ratio_plot_shows_ci_bars(df):
    """The run-time axis is logarithmic; the ratio bars carry error bars from the t-CI."""
    assert analysis.plot_time_vs_size(df).get_yscale() == "log"
    ax = analysis.plot_ratio_to_offline(df)
    heights = [round(b.get_height(), 6) for b in ax.patches]
    q = np.array([11 / 8, 13.5 / 9.6, 16 / 11.2, 11 / 8, 13.5 / 9.6])  # b-s2 failed
    assert heights == [1.25, round(q.mean(), 6)]
    assert len(ax.collections) == 1  # the error bars


def test_load_concatenates_result_files(df, tmp_path):
    """Two files (csv and parquet) load as one schema frame."""
    df.iloc[:4].to_csv(tmp_path / "a.csv", index=False)
    df.iloc[4:].to_parquet(tmp_path / "b.parquet", index=False)
    both = analysis.load([tmp_path / "a.csv", tmp_path / "b.parquet"])
    pd.testing.assert_frame_equal(both, df)
