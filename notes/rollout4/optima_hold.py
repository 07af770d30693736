import sys
from pathlib import Path
sys.path.insert(0, "/work/wt-rollout4/benchmarks")
from bench_rollout import kx3, optimum
cache = Path("/work/wt-rollout4/formulations/results/table-rollout-optima-holdout.json")
for k in (8, 7):
    for s in range(12, 18):
        inst = kx3(k, s)
        print(inst.name, optimum(inst, cache, 300.0), flush=True)
