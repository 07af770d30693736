"""Exact cost of table-rollout settings on hunts; prints gaps against cached optima.

    .venv/bin/python formulations/results/scripts/evalset.py '{}' all53          # the 53 hunts
    .venv/bin/python formulations/results/scripts/evalset.py '{}' 7:12-17,8:12-17 # the holdout

Each line: instance, gap, seconds, and the exact expected cost (``repr``, so two runs can be
compared digit for digit) and the optimum.
"""

import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
from bench_rollout import instances, kx3

import sh_opt
from sh_opt.batch.task import instance_hash
from sh_opt.policies import get

settings = json.loads(sys.argv[1])
which = sys.argv[2]  # "all53" | "k:seeds" e.g. 8:0-11
opt = {}
for f in [
    str(Path(__file__).resolve().parents[1] / "table-rollout-optima53.json"),
    str(Path(__file__).resolve().parents[1] / "table-rollout-optima-holdout.json"),
]:
    if Path(f).exists():
        opt.update(json.loads(Path(f).read_text()))
if which.startswith("small"):
    insts = instances(["paper10", "kx3"], 6, (4, 5))
    which = which[5:].lstrip(",")
else:
    insts = []
if which == "":
    pass
elif which == "all53":
    insts = instances(["paper10", "kx3"], 6, (4, 5)) + [
        (f"{k}x3", kx3(k, s)) for k in (6, 7, 8) for s in range(12)
    ]
else:
    for part in which.split(","):
        k, r = part.split(":")
        a, b = r.split("-")
        insts += [(f"{k}x3", kx3(int(k), s)) for s in range(int(a), int(b) + 1)]
worst = -1e9
over = []
for fam, inst in insts:
    h = instance_hash(inst)
    if h not in opt:
        print(inst.name, "no optimum")
        continue
    o = opt[h]["expected_cost"]
    t = time.time()
    v = sh_opt.evaluate(inst, get("table-rollout", **settings)).expected_cost
    g = 100 * (v / o - 1)
    worst = max(worst, g)
    if g > 1.0:
        over.append(inst.name)
    print(f"{inst.name} {g:+.3f}% ({time.time() - t:.0f}s) expected_cost {v!r} optimum {o!r}",
          flush=True)
print(f"SUMMARY {settings} {which}: worst {worst:+.3f}%, over 1%: {over}")
