import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
from bench_rollout import kx3, optimum

cache = Path(__file__).resolve().parents[1] / "table-rollout-optima-holdout.json"
for k in (8, 7):
    for s in range(12, 18):
        inst = kx3(k, s)
        print(inst.name, optimum(inst, cache, 300.0), flush=True)
