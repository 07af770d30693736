"""Per-task isolation (issue 8.2): a task that raises anything, runs out of its memory or
time, or whose worker dies, fails alone; the batch goes on and exits 1; impossible requests
are refused at once."""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import sh_opt
from sh_opt.batch import BatchConfig, read_results, run_batch
from sh_opt.batch.config import MAX_HUNTS, available_cores
from sh_opt.cli import main
from sh_opt.policies.heuristics import Proximity


class Trap(Proximity):
    """Proximity, except on the instance named ``victim``, where ``prepare`` does ``what``."""

    name = "trap"

    def __init__(self, what: str = "exit", victim: str = "bad") -> None:
        self.what = what
        self.victim = victim

    def prepare(self, instance, rng=None):
        super().prepare(instance, rng)
        if instance.name != self.victim:
            return
        if self.what == "exit":
            os._exit(3)
        if self.what == "sigkill":
            os.kill(os.getpid(), signal.SIGKILL)
        if self.what == "overflow":
            raise OverflowError("int too large to convert to float")
        if self.what == "memory":
            raise MemoryError
        if self.what == "allocate":  # beyond the address-space limit of the test below
            self.big_ = bytearray(3 << 30)
        if self.what == "sleep":
            time.sleep(60)


def suite():
    """Three instances; the middle one is the victim."""
    return [sh_opt.generate(5, seed=s, name=n) for s, n in ((1, "a"), (2, "bad"), (3, "c"))]


def _check(res, expected):
    """Rows for every instance; the victim's rows failed with ``expected`` in the message."""
    df = res.frame
    assert df.instance.tolist() == ["a", "a", "bad", "bad", "c", "c"]
    bad = df[df.instance == "bad"]
    assert (bad.status == "failed").all() and bad.expected_cost.isna().all()
    good = df[df.instance != "bad"]
    assert (good.status == "feasible").all() and good.expected_cost.notna().all()
    assert len(res.failures) == 1 and res.failures[0].startswith("bad: ")
    assert re.search(expected, res.failures[0]), res.failures[0]


@pytest.mark.parametrize(("what", "expected"), [
    ("exit", r"worker process died \(exit code 3\)"),
    ("sigkill", r"worker process died \(killed by SIGKILL"),
])
def test_a_worker_that_dies_fails_its_task_only(what, expected):
    """os._exit and a SIGKILL of the worker: that instance's rows are failed rows, the others
    are computed (the dead worker is replaced)."""
    res = run_batch(suite(), [Trap(what), "proximity"])
    _check(res, expected)


@pytest.mark.parametrize(("what", "expected"), [
    ("overflow", r"policy 'trap': OverflowError: int too large"),
    ("memory", r"policy 'trap': MemoryError"),
])
def test_any_exception_of_a_policy_is_a_failed_row(what, expected):
    """OverflowError and MemoryError (not ShOptError) are that policy's failed row; the other
    policy on the same instance is computed."""
    res = run_batch(suite(), [Trap(what), "proximity"])
    df = res.frame
    assert df[(df.instance == "bad") & (df.policy == "proximity")].status.tolist() == [
        "feasible"]
    assert df[(df.instance == "bad") & (df.policy == "trap")].status.tolist() == ["failed"]
    assert len(res.failures) == 1 and re.search(expected, res.failures[0]), res.failures


def _address_space() -> int:
    with open("/proc/self/status") as fh:
        return int(re.search(r"VmSize:\s+(\d+) kB", fh.read()).group(1)) * 1024


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc")
def test_the_task_memory_limit_turns_a_huge_allocation_into_a_failed_row():
    """A task may add task_memory to its worker's own address space (RLIMIT_AS = the worker's
    size + task_memory): 3 GiB asked for under a task memory of 1 GiB is a MemoryError in that
    task, however large the process the worker was forked from (this test session); the
    worker goes on."""
    assert _address_space() > 0
    res = run_batch(suite(), [Trap("allocate"), "proximity"], task_memory=1 << 30)
    df = res.frame
    assert df[df.policy == "trap"].status.tolist() == ["feasible", "failed", "feasible"]
    assert any("MemoryError" in m for m in res.failures)


def test_the_task_time_limit_stops_a_stuck_task():
    """A task past --task-time-limit has its worker killed; its rows fail, the rest go on."""
    t0 = time.perf_counter()
    res = run_batch(suite(), [Trap("sleep"), "proximity"], task_time_limit=1.0)
    assert time.perf_counter() - t0 < 30
    _check(res, r"task time limit of 1 s reached")


def test_two_jobs_keep_going_after_a_crash(tmp_path):
    """With --jobs 2 a dying worker is replaced as well; every other row is stored."""
    if available_cores() < 2:
        pytest.skip("needs 2 cores")
    out = tmp_path / "r.csv"
    res = run_batch(suite(), [Trap("exit"), "proximity"], jobs=2, out=out)
    _check(res, r"exit code 3")
    assert len(read_results(out)) == 6


def test_in_process_isolation_still_catches_every_exception():
    """isolation='none' (debugging): an exception is still that policy's failed row."""
    res = run_batch(suite(), [Trap("overflow"), "proximity"], isolation="none")
    assert res.frame.status.tolist().count("failed") == 1


def test_bad_files_of_any_kind_fail_alone(tmp_path, capsys):
    """A folder with a file that is not UTF-8, a .tpp with a 10^30 quantity (OverflowError
    when read) and one with a DIMENSION of 10^9 (MemoryError under a 2 GiB task memory)
    beside good ones: the good ones are computed, each bad one is reported by name, exit
    code 1, on every rerun."""
    from pathlib import Path

    tiny = (Path(__file__).parents[1] / "data" / "tpp" / "tiny.tpp").read_text()
    for i in range(2):
        sh_opt.write(sh_opt.generate(5, seed=i), tmp_path / f"g{i}.json")
    (tmp_path / "bad.json").write_bytes(b"\xff\xfe not utf-8")
    (tmp_path / "huge_quantity.tpp").write_text(
        tiny.replace("2 1  1 10 1\n", f"2 1  1 10 {10**30}\n"))
    (tmp_path / "huge_dimension.tpp").write_text(
        tiny.replace("DIMENSION : 4", f"DIMENSION : {10**9}"))
    out = tmp_path / "r.csv"
    for _ in range(2):
        code = main(["batch", str(tmp_path), "--policy", "proximity", "--out", str(out),
                     "--task-memory", "2G", "--no-progress"])
        err = capsys.readouterr().err
        assert code == 1
        for name in ("bad.json", "huge_quantity.tpp", "huge_dimension.tpp"):
            assert f"failed: {(tmp_path / name).as_posix()}" in err, err
        assert len(read_results(out)) == 2, err


def test_jobs_are_capped_at_the_cores_unless_forced(capsys):
    """--jobs beyond the cores available is a usage error naming the cores; forced, it is
    accepted."""
    cores = available_cores()
    with pytest.raises(ValueError, match=f"more than the {cores} cores available"):
        BatchConfig(jobs=cores + 1)
    assert BatchConfig(jobs=cores + 1, force_jobs=True).jobs == cores + 1
    assert main(["batch", "x.json", "--jobs", "1000", "--no-progress"]) == 2
    assert "--force-jobs" in capsys.readouterr().err


def test_impossible_hunt_counts_are_refused_at_once(tmp_path, capsys):
    """--hunts 10**12 is refused before anything is read or written (exit 2)."""
    sh_opt.write(sh_opt.generate(5, seed=1), tmp_path / "g.json")
    out = tmp_path / "r.csv"
    t0 = time.perf_counter()
    code = main(["batch", str(tmp_path / "g.json"), "--hunts", str(10**12), "--out", str(out),
                 "--no-progress"])
    assert code == 2 and time.perf_counter() - t0 < 5
    assert f"more than the {MAX_HUNTS:,} accepted" in capsys.readouterr().err
    assert not out.exists()


def test_a_killed_run_leaves_no_worker_behind(tmp_path):
    """kill -9 of `sh-opt batch` while its worker computes: the worker ends with it (it dies
    with its parent), so nothing holds the journal's lock and the rerun resumes at once."""
    if not os.path.isdir("/proc"):
        pytest.skip("needs /proc")
    for i in range(6):
        sh_opt.write(sh_opt.generate(7, seed=i), tmp_path / f"g{i}.json")
    out = tmp_path / "r.csv"
    cmd = [sys.executable, "-m", "sh_opt", "batch", str(tmp_path), "--policy", "prob-prox",
           "--method", "monte-carlo", "--hunts", "20000", "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while time.monotonic() < deadline and not workers:
        try:
            kids = open(f"/proc/{proc.pid}/task/{proc.pid}/children").read().split()
        except FileNotFoundError:
            kids = []
        workers = [int(k) for k in kids]
        time.sleep(0.05)
    assert workers, "the run started no worker"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    end = time.monotonic() + 10
    while time.monotonic() < end and any(os.path.exists(f"/proc/{w}") and
                                         _state(w) != "Z" for w in workers):
        time.sleep(0.05)
    assert not any(os.path.exists(f"/proc/{w}") and _state(w) != "Z" for w in workers)


def _state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return "gone"


def test_failed_rows_of_a_crashed_task_keep_the_schema():
    """The rows made for a task that never returned have the schema and NaN numbers."""
    from sh_opt.batch.schema import check

    res = run_batch(suite(), [Trap("exit")])
    check(res.frame)
    row = res.frame[res.frame.instance == "bad"].iloc[0]
    assert row.n_nodes == 5 and math.isnan(row.expected_cost) and row.status == "failed"
    assert np.isnan(res.frame.lower_bound[1])


def test_an_instance_beyond_the_solver_skips_the_optimal_row():
    """The solver refuses 13 objects visible at one node (a PolicyError): the optimal policy
    is skipped there (no row, not a failure); the other policies' rows are computed."""
    crowd = sh_opt.Instance.from_matrix([[0, 1], [1, 0]],
                                        {f"o{k}": {"1": 1.0} for k in range(13)}, name="crowd")
    res = run_batch([crowd], ["optimal", "proximity"])
    assert res.frame.policy.tolist() == ["proximity"] and not res.failures
    assert len(res.skipped) == 1 and "'optimal' skipped" in res.skipped[0]
    assert res.skipped[0].count("policy 'optimal'") == 1
