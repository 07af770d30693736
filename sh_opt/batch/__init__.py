"""Batch solving: many instances x many policies, resumable, on local processes or Dask.

>>> from sh_opt.batch import COLUMNS
>>> COLUMNS[:3]
('instance', 'n_nodes', 'support_size')
"""

from .executors import EXECUTORS, DaskExecutor, Executor, LocalExecutor, make_executor
from .runner import (
    BatchResult,
    expand_inputs,
    policy_names,
    policy_specs,
    run_batch,
    solve_many,
)
from .schema import COLUMNS, DTYPES, KEY
from .store import ResultStore, SettingsMismatch, read_results
from .task import Settings, Task, TaskResult, run_task, task_seed

__all__ = [
    "BatchResult",
    "COLUMNS",
    "DTYPES",
    "DaskExecutor",
    "EXECUTORS",
    "Executor",
    "KEY",
    "LocalExecutor",
    "ResultStore",
    "Settings",
    "SettingsMismatch",
    "Task",
    "TaskResult",
    "expand_inputs",
    "make_executor",
    "policy_names",
    "policy_specs",
    "read_results",
    "run_batch",
    "run_task",
    "solve_many",
    "task_seed",
]
