import os, sys, time, runpy
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from sh_opt.tpp import _bnb
orig = _bnb._Tree.process
stats = []
def process(self, parent_lb, depth, changes, how, saved):
    i0, w0, t0 = self.iters[0], self.warm, time.perf_counter()
    out = orig(self, parent_lb, depth, changes, how, saved)
    stats.append((saved is not None, self.warm - w0, self.iters[0] - i0, time.perf_counter() - t0, out.kind))
    return out
_bnb._Tree.process = process
import atexit
def report():
    import numpy as np
    for name, sel in (("no saved", lambda s: not s[0]), ("saved, restored", lambda s: s[0] and s[1]),
                      ("saved, refused", lambda s: s[0] and not s[1])):
        rows = [s for s in stats if sel(s)]
        if rows:
            it = np.array([r[2] for r in rows]); tt = np.array([r[3] for r in rows])
            print(f"STAT {name}: n={len(rows)} iters mean={it.mean():.0f} median={np.median(it):.0f} time mean={tt.mean():.3f}", flush=True)
atexit.register(report)
sys.argv = ["exp.py"] + sys.argv[1:]
runpy.run_path(str(Path(__file__).with_name("tpp9_exp.py")), run_name="__main__")
