import sys, json; sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
import numpy as np
from mcts5_scratch_paired import run
from sh_opt.stats import paired_difference
def ci(a, b):
    d, lo, hi, _, _ = paired_difference(np.asarray(a), np.asarray(b))
    r = np.mean(b)
    return d / r, lo / r, hi / r
fam = sys.argv[1]; seeds = [int(s) for s in sys.argv[2].split(",")]; hunts = int(sys.argv[3]); params = json.loads(sys.argv[4])
base = {"n_simulations": 200 if fam != "tpp250" else 100}
v = np.concatenate([run(fam, s, hunts, "mcts", {**base, **params})["costs"] for s in seeds])
d = np.concatenate([run(fam, s, hunts, "mcts", base)["costs"] for s in seeds])
sal = np.concatenate([run(fam, s, hunts, "salesman", {})["costs"] for s in seeds])
f = lambda x: "%+.2f%% [%+.2f%%, %+.2f%%]" % tuple(100 * y for y in x)
print(fam, seeds, params, f"variant {v.mean():.1f} vs salesman {sal.mean():.1f} {f(ci(v, sal))}; default {d.mean():.1f} {f(ci(d, sal))}; variant vs default {f(ci(v, d))}")
