"""Batch solving: many instances x many policies, resumable, isolated per task, on local
worker processes or Dask.

>>> from sh_opt.batch import COLUMNS
>>> COLUMNS[:3]
('instance', 'instance_hash', 'n_nodes')
"""

from .config import MAX_HUNTS, BatchConfig
from .executors import EXECUTORS, DaskExecutor, Executor, LocalExecutor, TaskCrash, make_executor
from .runner import (
    BatchInterrupted,
    BatchResult,
    common_instances,
    expand_inputs,
    policy_names,
    policy_specs,
    run_batch,
    solve_many,
)
from .schema import COLUMNS, DTYPES, KEY
from .store import JournalError, ResultStore, SettingsMismatch, read_results
from .task import Settings, Task, TaskResult, instance_hash, run_task, task_seed

__all__ = [
    "BatchConfig",
    "BatchInterrupted",
    "BatchResult",
    "COLUMNS",
    "DTYPES",
    "DaskExecutor",
    "EXECUTORS",
    "Executor",
    "JournalError",
    "KEY",
    "LocalExecutor",
    "MAX_HUNTS",
    "ResultStore",
    "Settings",
    "SettingsMismatch",
    "Task",
    "TaskCrash",
    "TaskResult",
    "common_instances",
    "expand_inputs",
    "instance_hash",
    "make_executor",
    "policy_names",
    "policy_specs",
    "read_results",
    "run_batch",
    "run_task",
    "solve_many",
    "task_seed",
]
