"""Summaries and paired tests, checked against numbers worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import sh_opt
from sh_opt.simulate import COLUMNS
from sh_opt.stats import PAIRED_COLUMNS, SUMMARY_COLUMNS, mean_ci, paired_tests, summarize

T975_DF2 = 4.302652729749462  # Student t, 97.5% quantile, 2 degrees of freedom (tables: 4.303)
T975_DF3 = 3.1824463052837078  # 3 degrees of freedom (tables: 3.182)


def frame(costs: dict[str, list[float]]) -> pd.DataFrame:
    """A simulator-shaped table with the given per-hunt costs."""
    rows = []
    for pol, cs in costs.items():
        for h, c in enumerate(cs):
            rows.append(("inst", pol, "direct", h, h, c, 1, 0.0))
    return pd.DataFrame(rows, columns=list(COLUMNS))


def test_mean_ci_by_hand():
    """[1, 2, 3]: mean 2, std 1, sem 1/sqrt(3), half-width 4.3027/sqrt(3) = 2.4841."""
    mean, std, sem, lo, hi = mean_ci(np.array([1.0, 2.0, 3.0]))
    assert (mean, std) == (2.0, 1.0)
    assert sem == pytest.approx(1 / math.sqrt(3))
    assert lo == pytest.approx(2 - T975_DF2 / math.sqrt(3))
    assert hi == pytest.approx(2 + 2.4841377117503303)


def test_mean_ci_of_one_value_has_no_spread():
    """A single hunt gives its value as the mean and NaN for the rest."""
    mean, std, sem, lo, hi = mean_ci(np.array([4.0]))
    assert mean == 4.0 and all(math.isnan(v) for v in (std, sem, lo, hi))


def test_mean_ci_of_a_constant_sample_is_a_point():
    """No spread, no width."""
    assert mean_ci(np.array([2.5, 2.5, 2.5]))[2:] == (0.0, 2.5, 2.5)


def test_summary_has_one_row_per_policy_in_order():
    """Columns in the documented order, policies as they first appear, values by hand."""
    s = summarize(frame({"b": [1.0, 2.0, 3.0], "a": [5.0, 5.0, 8.0]}))
    assert tuple(s.columns) == SUMMARY_COLUMNS
    assert s.policy.tolist() == ["b", "a"]
    assert s.n_hunts.tolist() == [3, 3]
    assert s["mean"].tolist() == [2.0, 6.0]
    assert s["std"].tolist() == pytest.approx([1.0, math.sqrt(3.0)])


def test_paired_test_by_hand():
    """a = [1, 2, 3, 4], b = [2, 2, 4, 6]: d = [-1, 0, -1, -2], mean -1, sd sqrt(2/3),
    t = -1 / (sqrt(2/3) / 2) = -2.4495 on 3 degrees of freedom, two-sided p = 0.0917."""
    pt = paired_tests(frame({"a": [1, 2, 3, 4], "b": [2, 2, 4, 6]}))
    assert tuple(pt.columns) == PAIRED_COLUMNS
    r = pt.iloc[0]
    assert (r.policy_a, r.policy_b, r.n_pairs) == ("a", "b", 4)
    assert r.mean_diff == -1.0
    half = T975_DF3 * math.sqrt(2 / 3) / 2
    assert r.ci95_low == pytest.approx(-1 - half) and r.ci95_high == pytest.approx(-1 + half)
    assert r.t_stat == pytest.approx(-math.sqrt(6))
    assert r.p_value == pytest.approx(0.09172111331157186, rel=1e-9)


def test_paired_test_is_undefined_when_policies_agree_on_every_hunt():
    """Identical costs: mean difference 0 and NaN statistics, not a spurious p-value."""
    r = paired_tests(frame({"a": [1.0, 2.0], "b": [1.0, 2.0]})).iloc[0]
    assert r.mean_diff == 0.0 and math.isnan(r.t_stat) and math.isnan(r.p_value)


def test_every_pair_is_tested_once():
    """Three policies give the pairs (a, b), (a, c), (b, c)."""
    pt = paired_tests(frame({"a": [1, 2, 4], "b": [2, 3, 3], "c": [0, 1, 1]}))
    assert list(zip(pt.policy_a, pt.policy_b, strict=True)) == [("a", "b"), ("a", "c"),
                                                                ("b", "c")]


def test_policies_on_different_hunts_cannot_be_paired():
    """Rows that are not common arrangements are refused."""
    df = frame({"a": [1.0, 2.0, 3.0], "b": [1.0, 2.0, 3.0]})
    df.loc[df.policy == "b", "arrangement"] = [2, 1, 0]
    with pytest.raises(ValueError, match="met different arrangements"):
        paired_tests(df)


def test_paired_test_detects_a_real_difference_on_common_arrangements(box):
    """box4: proximity (4.2) beats probability (5.8); paired on 2,000 common hunts the mean
    difference -1.6 lies in its interval and p is tiny."""
    df = sh_opt.simulate(box, ["proximity", "probability"], n_hunts=2000, seed=8)
    r = paired_tests(df).iloc[0]
    assert r.ci95_low <= -1.6 <= r.ci95_high
    assert r.p_value < 1e-6


def test_mean_ci_of_huge_costs_does_not_overflow():
    """Costs near 1e306: the squares of the spread would overflow; the power-of-two rescaling
    gives exactly the scaled-up moments of the scaled-down sample."""
    x = np.array([1.0, 2.0, 4.0, 8.0])
    small = mean_ci(x)
    big = mean_ci(x * 2.0**1000)
    assert all(math.isfinite(v) for v in big)
    assert big == pytest.approx(tuple(v * 2.0**1000 for v in small), rel=1e-15)
