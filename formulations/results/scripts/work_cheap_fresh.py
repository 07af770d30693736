"""Fresh holdout: table-rollout with work_cheap 40 against 60, and the Bayes optimum.

    .venv/bin/python formulations/results/scripts/work_cheap_fresh.py   # ~6 min at low load

7 x 3 and 8 x 3 seeds 18-23 (never used before the fifth release): each hunt's exact expected
cost with both settings, whether they are equal, and ``sh_opt.solve``'s result (120 s, 8 GB).
Log: ``formulations/results/table-rollout-work-cheap-fresh.log`` (run with 60 as the default).
"""
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
from bench_rollout import kx3

import sh_opt
from sh_opt.policies import get

for k in (7, 8):
    for s in range(18, 24):
        inst = kx3(k, s)
        t = time.time()
        a = sh_opt.evaluate(inst, get("table-rollout", work_cheap=60)).expected_cost
        b = sh_opt.evaluate(inst, get("table-rollout", work_cheap=40)).expected_cost
        r = sh_opt.solve(inst, time_limit=120, max_memory_bytes=8 << 30)
        print(f"{inst.name} default {a!r} work_cheap40 {b!r} same {a == b} solve {r.status} "
              f"cost {r.expected_cost!r} lb {r.lower_bound!r} gap_default "
              f"{100*(a/r.lower_bound-1):+.3f}% ({time.time()-t:.0f}s)", flush=True)
