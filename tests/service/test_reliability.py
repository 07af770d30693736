"""Reliability with a real server subprocess on loopback (issue 12, item 8), both databases.

Bounded: 8 robots x 20 uploads, every wait has a timeout.
"""

from __future__ import annotations

import hashlib
import threading
import time

from sh_opt.client import Client, ClientError, synthetic_png

from ._svc import LAB, LiveServer, make_token_db

N_ROBOTS = 8
N_UPLOADS = 20


def _setup(server, n_robots: int, uniq: str = "") -> tuple[Client, list[tuple[Client, int]]]:
    admin = Client(server.url, make_token_db(server, uniq + "admin", "admin"))
    env = admin.post("/api/environments", LAB)["id"]
    robots = []
    for i in range(n_robots):
        c = Client(server.url, make_token_db(server, f"{uniq}robot{i}", "robot"), retries=8)
        hunt = admin.post("/api/hunts", {"environment": env, "objects": [
            "plant", "bear", "umbrella", "ball"], "robot": f"{uniq}robot{i}"})["id"]
        robots.append((c, hunt))
    return admin, robots


def test_eight_robots_uploading_at_once_lose_and_duplicate_nothing(live_server, uniq):
    """8 robot threads upload 20 proofs each at once, every 4th sent twice with the same
    Idempotency-Key (a lost answer retried): the server has exactly 160 proofs, each
    acknowledged id once, the retries answered with the first proof."""
    admin, robots = _setup(live_server, N_ROBOTS, uniq)
    acked: dict[int, list[dict]] = {h: [] for _, h in robots}
    errors: list[BaseException] = []
    barrier = threading.Barrier(N_ROBOTS)
    objects = ["plant", "bear", "umbrella", "ball"]

    def robot(client: Client, hunt: int) -> None:
        try:
            barrier.wait(timeout=30)
            for j in range(N_UPLOADS):
                key = f"h{hunt}-u{j}"
                img = synthetic_png(key)
                p = client.upload_proof(hunt, objects[j % 4], "gc_1", img, key=key)
                if j % 4 == 0:
                    again = client.upload_proof(hunt, objects[j % 4], "gc_1", img, key=key)
                    assert again["id"] == p["id"], (again, p)
                assert p["image_sha256"] == hashlib.sha256(img).hexdigest()
                acked[hunt].append(p)
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=robot, args=r, daemon=True) for r in robots]
    t0 = time.monotonic()
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=90)
    assert not any(t.is_alive() for t in threads), "robots still running after 90 s"
    assert not errors, errors
    elapsed = time.monotonic() - t0
    all_ids = []
    for _, hunt in robots:
        stored = admin.get(f"/api/hunts/{hunt}/proofs")
        assert [p["id"] for p in stored] == [p["id"] for p in acked[hunt]]
        assert len(stored) == N_UPLOADS
        all_ids += [p["id"] for p in stored]
    assert len(all_ids) == len(set(all_ids)) == N_ROBOTS * N_UPLOADS
    assert elapsed < 90


def test_sigkill_loses_no_acknowledged_proof(tmp_path, db_url):
    """4 robots upload as fast as they can; the server is killed with SIGKILL mid-stream and
    restarted on the same data: every proof it acknowledged is there, with its picture."""
    server = LiveServer(tmp_path / "data", db_url).start()
    try:
        admin, robots = _setup(server, 4)
        acked: list[tuple[int, dict, bytes]] = []
        in_flight: dict[int, tuple[str, bytes] | None] = {}
        lock = threading.Lock()
        stop = threading.Event()

        def robot(client: Client, hunt: int) -> None:
            client.retries = 0
            j = 0
            while not stop.is_set():
                img = synthetic_png(f"{hunt}-{j}")
                in_flight[hunt] = (f"{hunt}-{j}", img)
                try:
                    p = client.upload_proof(hunt, "plant", "gc_2", img, key=f"{hunt}-{j}")
                except ClientError:
                    return  # the server is gone
                with lock:
                    acked.append((hunt, p, img))
                in_flight[hunt] = None
                j += 1

        threads = [threading.Thread(target=robot, args=r, daemon=True) for r in robots]
        for t in threads:
            t.start()
        deadline = time.monotonic() + 30
        while len(acked) < 40 and time.monotonic() < deadline:
            time.sleep(0.01)
        server.kill()  # mid-stream: uploads are in flight
        stop.set()
        for t in threads:
            t.join(timeout=30)
        assert len(acked) >= 40
        server.start()
        for hunt, p, img in acked:
            got = admin.proof(p["id"])
            assert (got["hunt"], got["object"], got["node"], got["image_sha256"]) == (
                hunt, "plant", "gc_2", hashlib.sha256(img).hexdigest())
        sha = acked[-1][1]["image_sha256"]
        path = tmp_path / "data" / "proofs" / f"{sha}.png"
        assert hashlib.sha256(path.read_bytes()).hexdigest() == sha
        # the upload each robot had in flight is retried with its key after the restart:
        # stored once whether or not the killed server had committed it
        for client, hunt in robots:
            client.url = server.url
            pending = in_flight.get(hunt)
            if pending is not None:
                key, img = pending
                first = client.upload_proof(hunt, "plant", "gc_2", img, key=key)
                assert client.upload_proof(hunt, "plant", "gc_2", img, key=key)["id"] == first["id"]
            stored = admin.get(f"/api/hunts/{hunt}/proofs")
            shas = [p["image_sha256"] for p in stored]
            assert len(shas) == len(set(shas))  # one picture per key: no duplicate
            n_acked = sum(h == hunt for h, _, _ in acked)
            assert len(stored) == n_acked + (pending is not None)
    finally:
        server.stop()


def test_migrations_from_an_empty_database_match_the_models(tmp_path, db_url):
    """Upgrade an empty database to head: Alembic's comparison with the models finds no
    difference; downgrade to base and upgrade again works."""
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext

    from sh_opt.service.config import Settings
    from sh_opt.service.db import Database, migrate
    from sh_opt.service.models import Base

    url = Settings(data_dir=tmp_path, db_url=db_url).url
    if db_url is not None:  # a fresh database without the template's tables
        import psycopg

        base, name = db_url.rsplit("/", 1)
        with psycopg.connect(f"{base}/postgres", autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}_empty" TEMPLATE template0')
        url = Settings(data_dir=tmp_path, db_url=f"{base}/{name}_empty").url
    db = Database(url)
    try:
        with db.engine.connect() as conn:
            assert MigrationContext.configure(conn).get_current_revision() is None
        migrate(db)
        with db.engine.connect() as conn:
            ctx = MigrationContext.configure(conn)
            assert ctx.get_current_revision() == "0001"
            assert compare_metadata(ctx, Base.metadata) == []
        from alembic import command
        from alembic.config import Config

        from sh_opt.service.db import MIGRATIONS

        cfg = Config()
        cfg.set_main_option("script_location", str(MIGRATIONS))
        with db.engine.begin() as conn:
            cfg.attributes["connection"] = conn
            command.downgrade(cfg, "base")
        with db.engine.connect() as conn:
            assert MigrationContext.configure(conn).get_current_revision() is None
        migrate(db)
        with db.engine.connect() as conn:
            assert MigrationContext.configure(conn).get_current_revision() == "0001"
    finally:
        db.dispose()
