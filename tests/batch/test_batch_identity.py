"""Result identity by content: stale rows replaced, other spellings found, damaged journals
named with a way out, read-only outputs refused (issue 8.1 and 8.7)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

import sh_opt
from sh_opt.batch import JournalError, instance_hash, read_results, run_batch
from sh_opt.cli import main

TIMING = ["decision_time_s", "runtime_s", "bound_time_s"]


def write_suite(folder, n=3, size=5, start_seed=0):
    """Paper-rule instances as JSON files; returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n):
        path = folder / f"g{i}.json"
        sh_opt.write(sh_opt.generate(size, seed=start_seed + i, name=f"g{i}"), path)
        paths.append(path)
    return paths


def test_the_hash_is_of_the_content_not_the_name_or_the_path(tmp_path):
    """The same instance written twice (another folder, another name) hashes the same; a
    changed cost does not."""
    inst = sh_opt.generate(5, seed=1)
    a, b = tmp_path / "a.json", tmp_path / "sub" / "b.json"
    b.parent.mkdir()
    sh_opt.write(inst, a)
    sh_opt.write(inst.replace(name="other"), b)
    assert instance_hash(sh_opt.read(a)) == instance_hash(sh_opt.read(b)) == instance_hash(inst)
    other = sh_opt.generate(5, seed=2)
    assert instance_hash(other) != instance_hash(inst)


def _rows_on_disk(out):
    """Rows in the results file and the journal, as a crash left them."""
    rows = []
    if out.exists():
        rows += read_results(out).to_dict("records")
    journal = out.parent / f".{out.name}.journal"
    if journal.exists():
        for line in journal.read_text().splitlines():
            try:
                rows += json.loads(line)["rows"]
            except json.JSONDecodeError:
                pass
    return rows


def test_kill_replace_a_file_and_rerun_recomputes_it_and_replaces_its_stale_rows(tmp_path):
    """The issue's scenario: kill -9 a batch with prob-prox and optimal, replace a finished
    instance file by another instance of the same name, run the same command: the replaced
    file gets the new content's numbers (equal to a fresh run on it), its old rows are gone,
    stderr says so, and the printed count is the file's."""
    suite = tmp_path / "suite"
    write_suite(suite, n=24, size=6)  # enough rows that the kill lands mid-run under load
    out = tmp_path / "r.parquet"
    cmd = [sys.executable, "-m", "sh_opt", "batch", str(suite), "--policy", "prob-prox",
           "--policy", "optimal", "--method", "monte-carlo", "--hunts", "1000",
           "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None and len(_rows_on_disk(out)) < 4:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = _rows_on_disk(out)
    assert 4 <= len(done) < 48, "the kill must land mid-run"
    victim = done[0]["instance"]
    old_hash = done[0]["instance_hash"]
    new = sh_opt.generate(6, seed=999, name="replacement")
    sh_opt.write(new, victim)

    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{victim}: its content changed since it was stored" in again.stderr
    df = read_results(out)
    assert len(df) == 48 and not df.duplicated(["instance_hash", "policy", "seed"]).any()
    assert old_hash not in set(df.instance_hash)
    mine = df[df.instance == victim].set_index("policy")
    assert set(mine.instance_hash) == {instance_hash(new)}
    fresh = run_batch([new], ["prob-prox", "optimal"], method="monte-carlo", n_hunts=1000)
    fresh = fresh.frame.set_index("policy")
    for col in ("expected_cost", "optimum", "lower_bound"):
        assert mine[col].to_dict() == pytest.approx(fresh[col].to_dict())
    assert again.stdout.strip().endswith(f"48 rows in {out}")


def test_relative_then_absolute_path_on_the_same_out_is_found_not_recomputed(
        tmp_path, monkeypatch, capsys):
    """The issue's scenario: `batch suite` then `batch /abs/suite` on the same --out: nothing
    is computed again, nothing is stored twice, and the printed count is the file's."""
    write_suite(tmp_path / "suite", n=3)
    monkeypatch.chdir(tmp_path)
    args = ["--policy", "proximity", "--policy", "prob-prox", "--out", "r.parquet",
            "--no-progress"]
    assert main(["batch", "suite", *args]) == 0
    first = read_results(tmp_path / "r.parquet")
    capsys.readouterr()
    assert main(["batch", str(tmp_path / "suite"), *args]) == 0
    captured = capsys.readouterr()
    assert "6 rows were already in r.parquet; computed 0 instance(s)" in captured.err
    assert "found in" in captured.err and "as suite/g0.json" in captured.err
    assert captured.out.strip().endswith("6 rows in r.parquet")
    df = read_results(tmp_path / "r.parquet")
    assert len(df) == 6
    pd.testing.assert_frame_equal(df, first)


def test_a_copy_in_another_folder_is_one_instance(tmp_path):
    """The same file in two folders of one run is computed and stored once (reported); a
    later run on the copy alone finds it."""
    paths = write_suite(tmp_path / "a", n=2)
    (tmp_path / "b").mkdir()
    shutil.copy(paths[0], tmp_path / "b" / "copy.json")
    out = tmp_path / "r.csv"
    res = run_batch([tmp_path / "a", tmp_path / "b"], ["proximity"], out=out)
    assert len(res.frame) == 2 and res.n_tasks == 2
    assert any("copy.json: same content as" in m for m in res.notes)
    again = run_batch([tmp_path / "b"], ["proximity"], out=out)
    assert again.n_tasks == 0 and again.n_resumed == 1 and again.n_stored == 2
    assert again.frame.instance.tolist() == [paths[0].as_posix()]  # the stored label


def test_the_numbers_follow_the_content_not_the_path(tmp_path):
    """Monte-Carlo rows of the same content under two paths (separate runs) are identical:
    the task's stream derives from the content hash."""
    inst = sh_opt.generate(6, seed=4)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    sh_opt.write(inst, a)
    sh_opt.write(inst.replace(name="renamed"), b)
    kw = dict(method="monte-carlo", n_hunts=200)
    ra = run_batch([a], ["proximity"], **kw).frame.drop(columns=TIMING + ["instance"])
    rb = run_batch([b], ["proximity"], **kw).frame.drop(columns=TIMING + ["instance"])
    pd.testing.assert_frame_equal(ra, rb)


def _stored(tmp_path):
    """A results file with rows, and its journal path."""
    paths = write_suite(tmp_path / "suite", n=2)
    out = tmp_path / "r.csv"
    run_batch(paths, ["proximity"], out=out)
    return paths, out, tmp_path / ".r.csv.journal"


def _a_row(paths, out):
    return {k: (None if isinstance(v, float) and v != v else v)
            for k, v in read_results(out).iloc[0].to_dict().items()}


@pytest.mark.parametrize("damage", ["not-json", "missing-keys", "wrong-type", "not-a-record",
                                    "unknown-status"])
def test_a_damaged_journal_is_named_with_a_way_out(tmp_path, capsys, damage):
    """Any damage but a torn last line: the error names the journal, the line and --restart
    (library: JournalError; CLI: exit 2, one line, no traceback); --restart starts afresh."""
    paths, out, journal = _stored(tmp_path)
    row = _a_row(paths, out)
    row["instance_hash"] = "another"
    good = json.dumps({"rows": [{k: (v.item() if hasattr(v, "item") else v)
                                 for k, v in row.items()}]})
    bad = {
        "not-json": '{"rows": [{"instance": ',
        "missing-keys": json.dumps({"rows": [{"instance": "x"}]}),
        "wrong-type": good.replace('"n_nodes": 5', '"n_nodes": "five"'),
        "not-a-record": "[1, 2]",
        "unknown-status": good.replace('"feasible"', '"time_limit"'),
    }[damage]
    journal.write_text(good + "\n" + bad + "\n")
    with pytest.raises(JournalError, match=r"\.r\.csv\.journal'?, line 2: .*--restart"):
        run_batch(paths, ["proximity"], out=out)
    code = main(["batch", *map(str, paths), "--policy", "proximity", "--out", str(out),
                 "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--restart" in err and "Traceback" not in err
    assert main(["batch", *map(str, paths), "--policy", "proximity", "--out", str(out),
                 "--no-progress", "--restart"]) == 0
    assert len(read_results(out)) == 2 and not journal.exists()


def test_a_torn_last_journal_line_is_dropped_and_reported(tmp_path):
    """A kill during the write of the last line leaves it without its newline: it is dropped
    (its task reruns), said in the notes, and the run completes."""
    paths, out, journal = _stored(tmp_path)
    journal.write_text('{"rows": [{"instance": "x", "pol')
    res = run_batch(paths, ["proximity"], out=out)
    assert any("torn last line" in m for m in res.notes)
    assert len(read_results(out)) == 2 and not journal.exists()


def test_a_read_only_results_file_is_refused_not_replaced(tmp_path, capsys):
    """--out at a read-only file: exit 2 naming it; the file is unchanged."""
    paths, out, _ = _stored(tmp_path)
    before = out.read_bytes()
    out.chmod(0o444)
    code = main(["batch", *map(str, paths), "--policy", "prob-prox", "--out", str(out),
                 "--no-progress"])
    assert code == 2 and "read-only" in capsys.readouterr().err
    assert out.read_bytes() == before


def test_rows_of_a_changed_file_whose_old_content_is_still_an_input_are_relabelled(tmp_path):
    """a.json and b.json hold the same content (stored once, as a.json); a.json then changes:
    the stored rows now belong to b.json (relabelled, not recomputed), a.json is computed."""
    inst = sh_opt.generate(5, seed=1)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    sh_opt.write(inst, a)
    sh_opt.write(inst, b)
    out = tmp_path / "r.csv"
    first = run_batch([a, b], ["proximity"], out=out)
    assert first.n_tasks == 1 and read_results(out).instance.tolist() == [a.as_posix()]
    sh_opt.write(sh_opt.generate(5, seed=2), a)
    again = run_batch([a, b], ["proximity"], out=out)
    assert again.n_tasks == 1 and again.n_resumed == 1
    df = read_results(out).set_index("instance")
    assert df.loc[b.as_posix(), "instance_hash"] == instance_hash(inst)
    assert df.loc[a.as_posix(), "instance_hash"] == instance_hash(sh_opt.read(a))
