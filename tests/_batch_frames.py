"""What the batch test files share: a batch run as a data frame, and its timing columns."""

from __future__ import annotations

import pandas as pd

from sh_opt.batch import run_batch

#: The columns that hold times: they differ between two otherwise identical runs.
TIMING = ["decision_time_s", "runtime_s", "bound_time_s"]


def frame(paths, policies="all", **kw) -> pd.DataFrame:
    """``run_batch(...).frame`` with the failure and skip messages in ``attrs``."""
    res = run_batch(paths, policies, **kw)
    res.frame.attrs["failures"] = list(res.failures)
    res.frame.attrs["skipped"] = list(res.skipped)
    return res.frame
