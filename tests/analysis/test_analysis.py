"""sh_opt.analysis: families, gap tables, paired tests and figures on hand-made results."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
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
    assert bool(a.significant) == (a.p_adjusted < 0.05)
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


# ------------------------------------------------------------ corrections and effect sizes
def test_holm_and_bh_adjust_by_hand():
    """Holm: sorted p times (m, m-1, ...), running max; BH: p * m / rank, running min from
    the largest."""
    from sh_opt.stats import adjust_pvalues

    p = [0.04, 0.001, 0.03, np.nan, 0.2]
    holm = adjust_pvalues(p, "holm")
    assert holm[1] == pytest.approx(0.004)
    assert holm[2] == pytest.approx(0.09) and holm[0] == pytest.approx(0.09)  # max(3*.03, 2*.04)
    assert holm[4] == pytest.approx(0.2) and math.isnan(holm[3])
    bh = adjust_pvalues(p, "bh")
    assert bh.round(6)[[1, 2, 0, 4]].tolist() == [0.004, 0.053333, 0.053333, 0.2]
    with pytest.raises(ValueError, match="unknown correction 'bonf'"):
        adjust_pvalues(p, "bonf")


@given(st.lists(st.floats(0, 1), min_size=1, max_size=30))
def test_corrections_never_lower_a_p_value_and_keep_its_rank(p):
    """Both corrections give p <= adjusted <= 1, BH never above Holm, order preserved."""
    from sh_opt.stats import adjust_pvalues

    raw = np.array(p)
    holm, bh = adjust_pvalues(raw, "holm"), adjust_pvalues(raw, "bh")
    assert np.all(holm >= raw - 1e-12) and np.all(holm <= 1) and np.all(bh >= raw - 1e-12)
    assert np.all(bh <= holm + 1e-12)
    order = np.argsort(raw, kind="stable")
    assert np.all(np.diff(holm[order]) >= -1e-12) and np.all(np.diff(bh[order]) >= -1e-12)


def test_paired_tests_report_cohens_dz_and_correct_over_every_test(df):
    """Family a: differences p - q = -1, -1.5, -2: d_z = mean / sd = -1.5 / 0.5 = -3; the
    Holm adjustment runs over both groups' tests together."""
    tests = analysis.paired_tests(df, by="family")
    a = tests[tests.group == "a"].iloc[0]
    assert a.effect_size == pytest.approx(-3.0)
    raw = tests.p_value.to_numpy()
    np.testing.assert_allclose(tests.p_adjusted, np.minimum(1, np.maximum.accumulate(
        np.sort(raw) * [2, 1]))[np.argsort(np.argsort(raw))])
    none = analysis.paired_tests(df, by="family", correction="none")
    np.testing.assert_allclose(none.p_adjusted, none.p_value)


def test_unknown_policy_names_and_columns_raise_instead_of_giving_empty_results(df):
    """A typo is an error naming it and what the results have."""
    with pytest.raises(ValueError, match=r"unknown policy 'prob-porx'.*have: p, q"):
        analysis.paired_tests(df, policies=["p", "prob-porx"])
    with pytest.raises(ValueError, match="unknown policy 'z'"):
        analysis.paired_tests(df, baseline="z")
    with pytest.raises(ValueError, match="unknown policy 'z'"):
        analysis.plot_cost_vs_size(df, policies=["z"])
    with pytest.raises(ValueError, match="unknown column 'gap'"):
        analysis.gap_table(df, "gap")


def test_gap_table_names_policy_once_even_when_asked_for(df):
    """by=['n_nodes', 'policy'] gives the levels (n_nodes, policy), not policy twice."""
    table = analysis.gap_table(df, "expected_cost", by=["n_nodes", "policy"])
    assert table.index.names == ["n_nodes", "policy"]
    assert table.index.tolist() == [(4, "p"), (4, "q"), (6, "p"), (6, "q")]


# ------------------------------------------------------------------------- figures
def _errorbar_low(ax):
    """Lowest y of every error-bar segment drawn on ax."""
    lows = [seg[:, 1].min() for c in ax.collections for seg in c.get_segments()]
    return min(lows)


def test_error_bars_of_a_non_negative_quantity_never_go_below_zero():
    """Costs 0.1, 0.1, 5: the t interval of the mean reaches below 0; it is clipped."""
    rows = [(f"s/a-s{i}.json", "p", 4, c, 1.0, "feasible") for i, c in enumerate((0.1, 0.1, 5))]
    small = results(rows)
    low = stats.t.interval(0.95, 2, loc=np.mean([0.1, 0.1, 5]), scale=stats.sem([0.1, 0.1, 5]))[0]
    assert low < 0  # the unclipped interval would reach below zero
    ax = analysis.plot_cost_vs_size(small)
    assert _errorbar_low(ax) == pytest.approx(0.0)
    ax = analysis.plot_time_vs_size(small)  # bootstrap on the log axis: inside the data
    assert _errorbar_low(ax) > 0


def test_size_axes_get_integer_ticks_and_titles_follow_the_plotted_column(df):
    """Sizes 4 and 6: no tick at 5.5; a gap figure is titled and labelled as a gap, in %."""
    ax = analysis.plot_cost_vs_size(df, value="gap_to_lower_bound")
    ax.figure.canvas.draw()
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks)
    assert "gap to the lower bound" in ax.get_title().lower()
    assert ax.get_ylabel() == "gap to the lower bound [%]"
    line = ax.get_lines()[0]
    assert line.get_ydata()[0] == pytest.approx(25.0)  # p's gap 0.25, shown in percent


def test_a_policy_has_one_colour_in_every_figure(df):
    """p's bar, p's line and p's profile step share policy_color('p'), whatever else is drawn."""
    from matplotlib.colors import to_hex

    want = analysis.policy_color("p")
    bars = analysis.plot_ratio_to_offline(df).patches
    assert to_hex(bars[0].get_facecolor()) == want
    alone = analysis.plot_cost_vs_size(df, policies=["p"]).get_lines()[0]
    assert to_hex(alone.get_color()) == want
    prof = analysis.plot_performance_profile(df, policies=["q", "p"]).get_lines()
    assert to_hex(prof[1].get_color()) == want and prof[1].get_label() == "p"
    assert analysis.policy_color("q") != want


# --------------------------------------------------------------- performance profiles
def test_performance_profile_by_hand(df):
    """p is best on all six instances (q costs more, or failed: ratio inf)."""
    r = analysis.performance_ratios(df)
    assert r["p"].tolist() == [1.0] * 6
    q = r["q"].to_numpy()
    assert np.isinf(q).sum() == 1
    finite = sorted(q[np.isfinite(q)])
    assert finite[0] == pytest.approx(11 / 10)
    prof = analysis.performance_profile(df, taus=[1.0, 1.1, 1.2, 100.0])
    assert prof["p"].tolist() == [1.0] * 4
    # q within 1.1 of p only on a-s0 and b-s0 (11/10); never on the failed b-s2
    assert prof["q"].tolist() == pytest.approx([0, 2 / 6, 5 / 6, 5 / 6])


def test_performance_profile_counts_ties_as_best_for_both():
    """Equal values (also both 0) give ratio 1 to both policies."""
    frame = pd.DataFrame({"instance": ["a", "a", "b", "b"], "policy": ["x", "y"] * 2,
                          "expected_cost": [0.0, 0.0, 3.0, 3.0], "status": "feasible"})
    assert analysis.performance_profile(frame, taus=[1.0]).iloc[0].tolist() == [1.0, 1.0]


# ------------------------------------------------------------------------------ maps
def test_map_figure_draws_priors_start_and_route():
    """The lab-like corridor: node colours are the priors, the route follows the map."""
    import sh_opt

    inst = sh_opt.Instance.from_edges(
        [("a", "b", 1.0), ("b", "c", 1.0), ("c", "d", 1.0)], {"mug": {"c": 0.3, "d": 0.7}},
        start="a")
    rec = sh_opt.run_hunt(inst, _prepared("proximity", inst), (1,))
    ax = analysis.plot_map(inst, obj="mug", route=rec)
    scat = [c for c in ax.collections if c.get_array() is not None][0]
    np.testing.assert_allclose(scat.get_array(), [0, 0, 0.3, 0.7])
    assert "route" in [line.get_label() for line in ax.get_lines()]
    with pytest.raises(ValueError, match="unknown object 'cup'"):
        analysis.plot_map(inst, obj="cup")
    with pytest.raises(ValueError, match="unknown node 'zz'"):
        analysis.plot_map(inst, route=["a", "zz"])


def test_map_layout_uses_coordinates_when_the_instance_has_them():
    """From coordinates the layout is the coordinates themselves."""
    import sh_opt

    inst = sh_opt.Instance.from_coords({"0": (0, 0), "1": (3, 4), "2": (6, 0)}, {"m": {"1": 1.0}})
    np.testing.assert_allclose(analysis.layout(inst), [[0, 0], [3, 4], [6, 0]])


def _prepared(name, inst):
    from sh_opt.policies import get

    pol = get(name)
    pol.prepare(inst)
    return pol
