"""Benchmark: the hunt service on loopback — proofs per second, CPU per proof, download latency.

    .venv/bin/python benchmarks/bench_service.py [--runs 3] [--robots 8] [--proofs 50]
        [--no-keep-alive] [--servers N] [--download-rate 50] [--db URL]

Each run starts ``sh-opt serve`` (a real uvicorn subprocess, SQLite in a fresh temporary
folder, WAL + ``synchronous=FULL``: every acknowledged proof is fsync'd, file and row; or
``--db``), makes one hunt per robot, then:

* **proofs/s** (phase A): ``--robots`` robot processes (forked, each with
  :class:`sh_opt.client.Client`, which keeps one HTTP connection open, or a new one per
  request with ``--no-keep-alive``) upload ``--proofs`` synthetic PNG proofs each — full
  authenticated multipart uploads, each answered only once its file and row are durable —
  all at once; throughput = proofs / wall time from the first start to the last answer;
* **server CPU per proof**: the server process's user + system time during phase A over its
  proofs (``1000 / ms`` is what one free core would give); **robot CPU per proof**: the
  robots' own process time over the same proofs (the client side, which shares these 2 cores);
* **download p50/p99 idle**: 200 sequential ``GET /api/hunts/{id}`` (the lab instance) on the
  idle server;
* **download p50/p99 while the robots upload** (phase B): the robots upload ``3 x --proofs``
  more while one more client downloads the hunt ``--download-rate`` times a second (a fixed
  load, so a faster download does not mean more downloads); the proofs/s of phase B too;
* **baseline** in the same run: ``GET /health`` (no database, no auth) — the floor of one
  HTTP round trip through uvicorn and FastAPI — sequential p50, and its throughput with the
  same number of concurrent processes.

Every stored proof is counted at the end (none lost or duplicated). ``--servers N`` starts N
server processes on the same data and spreads the robots over them. Printed: the median over
the runs of each number, each run's value, the targets (>= 200 proofs/s, p99 < 50 ms) and the
machine's load (``uptime``) before and after.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAB = json.loads((ROOT / "sh_opt" / "service" / "data" / "lab.json").read_text())


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(data: Path, serve_args: list[str]) -> tuple[subprocess.Popen, str]:
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "sh_opt", "serve", "--data", str(data),
                             "--port", str(port), "--log-level", "warning", *serve_args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url + "/health", timeout=2):
                return proc, url
        except OSError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("server did not start")


def token(data: Path, name: str, role: str, serve_args: list[str]) -> str:
    from sh_opt.service import accounts
    from sh_opt.service.config import Settings
    from sh_opt.service.db import Database, migrate

    db_url = serve_args[1] if serve_args[:1] == ["--db"] else None
    db = Database(Settings(data_dir=data, db_url=db_url).url)
    migrate(db)
    with db.session() as s:
        _, tok = accounts.add_token(s, name, role)
    db.dispose()
    return tok


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process and its threads (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def percentile(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    k = min(len(xs) - 1, max(0, int(round(q / 100 * (len(xs) - 1)))))
    return xs[k]


def latencies(fn, n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(1000 * (time.perf_counter() - t0))
    return out


def _robot(args: tuple) -> tuple[float, float, int, float]:
    from sh_opt.client import Client, synthetic_png

    url, tok, hunt, n, t_start, kind, phase, keep_alive = args
    client = Client(url, tok, retries=3, keep_alive=keep_alive)
    while time.time() < t_start:
        time.sleep(0.001)
    cpu0 = time.process_time()
    t0 = time.time()
    done = 0
    for j in range(n):
        if kind == "health":
            client.get("/health")
        else:
            client.upload_proof(hunt, "plant", "gc_2", synthetic_png(f"{hunt}-{phase}-{j}-{t0}"),
                                key=f"{hunt}-{phase}-{j}")
        done += 1
    return t0, time.time(), done, time.process_time() - cpu0


def _pool_args(url: str | list[str], robots: list[tuple[str, int]], n: int, kind: str,
               phase: str, keep_alive: bool) -> tuple[float, list[tuple]]:
    t_start = time.time() + 1.0
    urls = [url] * len(robots) if isinstance(url, str) else url
    return t_start, [(u, tok, hunt, n, t_start, kind, phase, keep_alive)
                     for u, (tok, hunt) in zip(urls, robots, strict=True)]


def _rate(res: list[tuple[float, float, int, float]]) -> float:
    return sum(r[2] for r in res) / (max(r[1] for r in res) - min(r[0] for r in res))


def concurrent(url: str, robots: list[tuple[str, int]], n: int, kind: str,
               keep_alive: bool) -> float:
    """Requests per second of ``len(robots)`` processes doing ``n`` requests each at once."""
    ctx = mp.get_context("fork")
    _, args = _pool_args(url, robots, n, kind, "h", keep_alive)
    with ctx.Pool(len(robots)) as pool:
        return _rate(pool.map(_robot, args))


def one_run(n_robots: int, n_proofs: int, keep_alive: bool, serve_args: list[str],
            n_servers: int = 1, download_rate: float = 50.0) -> dict[str, float]:
    from sh_opt.client import Client

    tmp = Path(tempfile.mkdtemp(prefix="bench-service-"))
    data = tmp / "data"
    data.mkdir()
    admin_tok = token(data, "admin", "admin", serve_args)
    robots_tok = [token(data, f"robot{i}", "robot", serve_args) for i in range(n_robots)]
    servers = [start_server(data, serve_args) for _ in range(n_servers)]
    proc, url = servers[0]
    try:
        admin = Client(url, admin_tok)
        env = admin.post("/api/environments", LAB)["id"]
        robots = []
        for i, tok in enumerate(robots_tok):
            h = admin.post("/api/hunts", {"environment": env, "objects": ["plant", "bear",
                                          "umbrella", "ball"], "robot": f"robot{i}"})["id"]
            robots.append((tok, h))
        # robot i talks to server i mod n (as behind a proxy spreading connections)
        urls = [servers[i % n_servers][1] for i in range(n_robots)]
        r0 = Client(url, robots[0][0], keep_alive=keep_alive)
        hunt0 = robots[0][1]
        for _ in range(20):  # warm up (first requests compile/caches)
            r0.hunt(hunt0)
            r0.get("/health")
        health = latencies(lambda: r0.get("/health"), 200)
        idle = latencies(lambda: r0.hunt(hunt0), 200)
        health_rps = concurrent(url, robots, n_proofs, "health", keep_alive)
        ctx = mp.get_context("fork")
        # phase A: the robots upload, nothing else
        cpu0 = sum(cpu_seconds(p.pid) for p, _ in servers)
        _, args = _pool_args(urls, robots, n_proofs, "proof", "a", keep_alive)
        with ctx.Pool(n_robots) as pool:
            out_a = pool.map(_robot, args)
        server_cpu = (1000 * (sum(cpu_seconds(p.pid) for p, _ in servers) - cpu0)
                      / (n_robots * n_proofs))
        robot_cpu = 1000 * sum(r[3] for r in out_a) / (n_robots * n_proofs)
        # phase B: three times as many uploads while one more client downloads the hunt at a
        # fixed rate (enough downloads for a p99)
        t_start, args = _pool_args(urls, robots, 3 * n_proofs, "proof", "b", keep_alive)
        with ctx.Pool(n_robots) as pool:
            res = pool.map_async(_robot, args)
            while time.time() < t_start:
                time.sleep(0.001)
            busy = []
            t_next = time.perf_counter()
            while not res.ready():  # a download every 1/rate s (a fixed load, not a loop)
                busy += latencies(lambda: r0.hunt(hunt0), 1)
                t_next += 1.0 / download_rate
                time.sleep(max(0.0, t_next - time.perf_counter()))
            out_b = res.get()
        stored = sum(len(admin.get(f"/api/hunts/{h}/proofs")) for _, h in robots)
        assert stored == 4 * n_robots * n_proofs, (stored, 4 * n_robots * n_proofs)
        return {
            "proofs_per_s": _rate(out_a), "server_cpu_ms_per_proof": server_cpu,
            "robot_cpu_ms_per_proof": robot_cpu, "busy_proofs_per_s": _rate(out_b),
            "download_p50_ms": percentile(idle, 50), "download_p99_ms": percentile(idle, 99),
            "busy_download_p50_ms": percentile(busy, 50),
            "busy_download_p99_ms": percentile(busy, 99), "busy_downloads": len(busy),
            "health_p50_ms": percentile(health, 50), "health_per_s": health_rps,
        }
    finally:
        for p, _ in servers:
            p.send_signal(signal.SIGTERM)
        for p, _ in servers:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--proofs", type=int, default=50, help="proofs per robot per phase")
    ap.add_argument("--no-keep-alive", action="store_true",
                    help="a new HTTP connection per request (the client keeps one by default)")
    ap.add_argument("--db", default=None, help="database URL instead of SQLite "
                    "(e.g. postgresql://user@host/db; each run empties nothing: use a new db)")
    ap.add_argument("--servers", type=int, default=1,
                    help="server processes on the same data (robots spread over them)")
    ap.add_argument("--download-rate", type=float, default=50.0,
                    help="downloads per second while the robots upload (default 50)")
    args = ap.parse_args()
    serve_args = ["--db", args.db] if args.db else []
    load_before = os.getloadavg()
    runs = [one_run(args.robots, args.proofs, not args.no_keep_alive, serve_args, args.servers,
                    args.download_rate) for _ in range(args.runs)]
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    where = "PostgreSQL" if args.db else "SQLite (WAL, synchronous=FULL)"
    conn = "new connection per request" if args.no_keep_alive else "keep-alive connections"
    procs = f", {args.servers} server processes" if args.servers > 1 else ""
    print(f"hunt service, {where}{procs}, {args.robots} robot processes x {args.proofs} "
          f"proofs, {conn}, median of {args.runs} runs")
    print(f"load average before: {load_before[0]:.2f}; after: {uptime}")
    print()
    print(f"| {'measure':<46} | {'median':>8} | {'runs':<24} | target |")
    print(f"|{'-' * 48}|{'-' * 10}|{'-' * 26}|--------|")
    n = args.robots
    rows = [
        (f"proofs/s, {n} robots uploading at once", "proofs_per_s", ">= 200"),
        ("server CPU per proof (ms)", "server_cpu_ms_per_proof", ""),
        ("robot CPU per proof (ms, client side)", "robot_cpu_ms_per_proof", ""),
        ("hunt download p50, idle (ms)", "download_p50_ms", ""),
        ("hunt download p99, idle (ms)", "download_p99_ms", "< 50"),
        (f"hunt download p50, while {n} robots upload (ms)", "busy_download_p50_ms", ""),
        (f"hunt download p99, while {n} robots upload (ms)", "busy_download_p99_ms", "< 50"),
        ("downloads measured during the uploads", "busy_downloads", ""),
        (f"proofs/s with those downloads ({args.download_rate:g}/s)", "busy_proofs_per_s",
         ""),
        ("baseline: GET /health p50 (ms)", "health_p50_ms", ""),
        (f"baseline: GET /health/s, {n} processes", "health_per_s", ""),
    ]
    for label, key, target in rows:
        each = ", ".join(f"{r[key]:.1f}" for r in runs)
        print(f"| {label:<46} | {med[key]:>8.1f} | {each:<24} | {target:<6} |")


if __name__ == "__main__":
    main()
