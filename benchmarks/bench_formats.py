"""Benchmark: reading and writing instances in JSON and ``.dat``.

    .venv/bin/python benchmarks/bench_formats.py [--runs 5]

In memory (no disk): for the paper's lab and generated instances of growing size, the time of
``loads`` (JSON: parse, schema check, build; ``.dat``: parse with line numbers, build) and
``dumps`` per format, and as a baseline, measured in the same run, plain ``json.loads`` of
the same JSON text (the floor any JSON reader pays). Printed: the median of the runs, in
milliseconds, and the file size.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from sh_opt import Instance, generate, read
from sh_opt.formats import dat_format, json_format

ROOT = Path(__file__).resolve().parents[1]


def as_matrix(inst: Instance) -> Instance:
    data = inst.to_dict()
    data["nodes"] = list(inst.nodes)
    data["costs"] = {"type": "matrix", "matrix": inst.direct.tolist()}
    return Instance.from_dict(data)


def cases() -> list[tuple[str, Instance]]:
    return [
        ("lab (8, matrix)", read(ROOT / "instances" / "paper" / "lab.json")),
        ("basic (5, matrix)", read(ROOT / "instances" / "paper" / "basic.json")),
        ("generated 100 (euclidean)", generate(100, 50, seed=0)),
        ("generated 300 (matrix)", as_matrix(generate(300, 50, seed=0))),
        ("generated 1000 (euclidean)", generate(1000, 50, seed=0)),
    ]


def median_ms(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    rows = []
    for name, inst in cases():
        jtext = json_format.dumps(inst)
        dtext = dat_format.dumps(inst)
        assert json_format.loads(jtext) == inst and dat_format.loads(dtext) == inst
        rows.append((
            name,
            median_ms(lambda t=jtext: json.loads(t), args.runs),
            median_ms(lambda t=jtext: json_format.validate(json.loads(t)), args.runs),
            median_ms(lambda t=jtext: json_format.loads(t), args.runs),
            median_ms(lambda i=inst: json_format.dumps(i), args.runs),
            median_ms(lambda t=dtext: dat_format.loads(t), args.runs),
            median_ms(lambda i=inst: dat_format.dumps(i), args.runs),
            len(jtext) / 1e3, len(dtext) / 1e3,
        ))
    head = ("instance", "json.loads", "+schema", "JSON read", "JSON write", ".dat read",
            ".dat write", "JSON kB", ".dat kB")
    print(f"median of {args.runs} runs, milliseconds (in memory)")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print(f"| {r[0]} | " + " | ".join(f"{v:.1f}" for v in r[1:]) + " |")


if __name__ == "__main__":
    main()
