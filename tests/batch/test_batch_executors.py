"""Executors: the same seed gives the same rows in this process, in a process pool and on a
real Dask cluster (timings aside)."""

from __future__ import annotations

import pandas as pd
import pytest
from _batch_frames import TIMING, frame

import sh_opt
from sh_opt.batch import LocalExecutor, make_executor

POLICIES = ["proximity", "prob-prox", "offline-optimal"]


def _square(x: int) -> int:
    return x * x


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    """Six paper-rule instances of 5 and 6 nodes as files."""
    folder = tmp_path_factory.mktemp("suite")
    for i in range(6):
        sh_opt.write(sh_opt.generate(5 + i % 2, seed=100 + i), folder / f"s{i}.json")
    return folder


@pytest.fixture(scope="module")
def local_rows(suite):
    """The reference: Monte-Carlo rows computed in this process, one task after the other."""
    return frame(suite, POLICIES, method="monte-carlo", hunts=300, seed=9)


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a.drop(columns=TIMING), b.drop(columns=TIMING))


def test_local_executor_yields_every_task_once():
    """In-process and pooled runs map the function over every task, each index once."""
    for jobs in (1, 2):
        with LocalExecutor(jobs) as ex:
            got = dict(ex.map_unordered(_square, [1, 2, 3, 4]))
        assert got == {0: 1, 1: 4, 2: 9, 3: 16}


def test_unknown_executor_and_bad_jobs_are_refused():
    """An unknown executor name, jobs < 1 and a scheduler for the local executor fail clearly."""
    with pytest.raises(ValueError, match="unknown executor 'spark'"):
        make_executor("spark")
    with pytest.raises(ValueError, match="jobs must be a positive integer, got 0"):
        make_executor("local", jobs=0)
    with pytest.raises(ValueError, match="--scheduler needs --executor dask"):
        make_executor("local", scheduler="tcp://x:1")


def test_a_process_pool_gives_the_rows_of_the_in_process_run(suite, local_rows):
    """jobs=2 finishes tasks in any order; the frame is the same, row for row."""
    pooled = frame(suite, POLICIES, method="monte-carlo", hunts=300, seed=9, jobs=2)
    _same(pooled, local_rows)


def test_a_dask_cluster_gives_the_rows_of_the_local_run(suite, local_rows, tmp_path):
    """A real Dask LocalCluster, reached by its scheduler address, computes the same rows, and
    its results file resumes like a local one."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        out = tmp_path / "dask.parquet"
        kw = dict(method="monte-carlo", hunts=300, seed=9, executor="dask",
                  scheduler=cluster.scheduler_address, out=out)
        remote = frame(suite, POLICIES, **kw)
        _same(remote, local_rows)
        again = frame(suite, POLICIES, **kw)  # everything is stored: nothing recomputed
        pd.testing.assert_frame_equal(again, remote)


def test_cli_dask_executor_starts_its_own_cluster(suite, local_rows, tmp_path):
    """``sh-opt solve --executor dask`` without an address starts (and stops) a LocalCluster
    of worker processes; the rows equal the local ones."""
    pytest.importorskip("distributed")
    from sh_opt.batch import read_results
    from sh_opt.cli import main

    out = tmp_path / "r.csv"
    code = main(["batch", str(suite), *[a for p in POLICIES for a in ("--policy", p)],
                 "--method", "monte-carlo", "--hunts", "300", "--seed", "9",
                 "--executor", "dask", "--jobs", "1", "--out", str(out), "--no-progress"])
    assert code == 0
    _same(read_results(out), local_rows)


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie that nobody reaps counts as ended)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_pool_workers_end_when_the_run_is_killed(tmp_path):
    """``kill -9`` of the process that owns the pool: its idle-waiting workers exit by
    themselves within seconds instead of staying behind."""
    import os
    import signal
    import subprocess
    import sys
    import time

    if not os.path.isdir("/proc"):
        pytest.skip("needs /proc")
    script = tmp_path / "pool.py"
    script.write_text(
        "import os, time\n"
        "from sh_opt.batch import LocalExecutor\n"
        "def work(i):\n"
        "    os.write(1, f'{os.getpid()}\\n'.encode())  # one write: atomic on a pipe\n"
        "    time.sleep(120)\n"
        "with LocalExecutor(2) as ex:\n"
        "    list(ex.map_unordered(work, [0, 1]))\n"
    )
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    workers = [int(proc.stdout.readline()) for _ in range(2)]
    try:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(map(_alive, workers)):
            time.sleep(0.1)
        assert not any(map(_alive, workers))
    finally:
        for pid in filter(_alive, workers):
            os.kill(pid, signal.SIGKILL)
