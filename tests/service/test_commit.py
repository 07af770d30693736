"""The group commit's linger: a batch waits (boundedly) only for announced uploads."""

from __future__ import annotations

import contextlib
import threading
import time

import pytest

from sh_opt.service.commit import GroupCommitter


class _Session:
    def begin_nested(self):
        return contextlib.nullcontext()


class _Db:
    """A database whose commits are counted, each holding the job results it committed."""

    def __init__(self) -> None:
        self.batches: list[int] = []
        self._open = 0

    @contextlib.contextmanager
    def session(self):
        yield _Session()
        self.batches.append(self._open)


def _job(db: _Db, value: int):
    def fn(_s):
        db._open += 1
        return value
    return fn


def _committer(db: _Db, linger_s: float) -> GroupCommitter:
    c = GroupCommitter(db, linger_s=linger_s)
    # count the jobs of each batch: the counter starts at 0 when a batch starts committing
    original = c._commit

    def commit(batch):
        db._open = 0
        original(batch)
    c._commit = commit
    return c


def test_an_announced_job_joins_the_batch_being_formed():
    db = _Db()
    c = _committer(db, linger_s=0.5)
    gate = threading.Event()

    def late():  # announced now, submitted 50 ms later (its picture being fsync'd)
        with c.incoming():
            gate.set()
            time.sleep(0.05)
        c.submit(_job(db, 2)).result(5)

    t = threading.Thread(target=late)
    t.start()
    gate.wait(5)
    assert c.submit(_job(db, 1)).result(5) == 1
    t.join(5)
    c.close()
    assert db.batches == [2]  # one commit for both


def test_without_announcements_a_lone_job_is_committed_at_once():
    db = _Db()
    c = _committer(db, linger_s=0.5)
    t0 = time.monotonic()
    assert c.submit(_job(db, 1)).result(5) == 1
    assert time.monotonic() - t0 < 0.25  # no linger: nothing was announced
    c.close()
    assert db.batches == [1]


def test_the_linger_is_bounded_when_an_announced_job_never_comes():
    db = _Db()
    c = _committer(db, linger_s=0.1)
    with c.incoming():  # announced, but submitted only after the first job's answer
        t0 = time.monotonic()
        assert c.submit(_job(db, 1)).result(5) == 1
        waited = time.monotonic() - t0
    assert 0.09 <= waited < 2.0
    c.close()
    assert db.batches == [1]


def test_linger_setting_is_checked():
    with pytest.raises(ValueError, match="linger_s"):
        GroupCommitter(_Db(), linger_s=-1)
