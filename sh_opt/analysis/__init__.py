"""Analysis of batch results in pandas: gap tables, paired tests and the paper's figures.

>>> import sh_opt
>>> from sh_opt import analysis
>>> inst = sh_opt.Instance.from_matrix([[0, 1, 10], [1, 0, 10], [10, 10, 0]],
...                                    {"mug": {"1": 0.2, "2": 0.8}}, name="near-far-1")
>>> df = sh_opt.run_batch([inst], ["proximity", "offline-optimal"]).frame
>>> analysis.gap_table(df, "ratio_to_offline")["mean"].round(4).tolist()
[1.0976, 1.0]
"""

from ._style import policy_color, quantity
from .figures import plot_cost_vs_size, plot_ratio_to_offline, plot_time_vs_size, save
from .maps import layout, plot_map
from .profiles import performance_profile, performance_ratios, plot_performance_profile
from .tables import (
    GAP_COLUMNS,
    PAIRED_COLUMNS,
    family_of,
    gap_table,
    load,
    paired_tests,
    size_table,
    with_family,
)

__all__ = [
    "GAP_COLUMNS",
    "PAIRED_COLUMNS",
    "family_of",
    "gap_table",
    "layout",
    "load",
    "paired_tests",
    "performance_profile",
    "performance_ratios",
    "plot_map",
    "plot_performance_profile",
    "policy_color",
    "quantity",
    "plot_cost_vs_size",
    "plot_ratio_to_offline",
    "plot_time_vs_size",
    "save",
    "size_table",
    "with_family",
]
