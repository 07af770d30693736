"""Shared part of the paired scratch scripts (mcts5_scratch_paired.py, mcts6_paired.py and
mcts7_paired.py): the benchmark's hunts by family name, per-hunt costs of a policy setting on
``sample_arrangements(inst, hunts, seed)`` cached as JSON, and the paired interval.

Not part of the package (an analysis helper). Families: ``big36``, ``big90`` (``kx3(12|30,
0)`` of ``bench_anytime.py``), ``tpp50``, ``tpp100``, ``tpp250`` (``bench_tpp_hunts.
make_hunt``), and ``tpp100-J`` for J in 2, 3, 5: the same 100 x 100 conversion of
``EEuclideo.100.100.J.tpp`` (``../shared/tpplib/bench/``) instead of file 1.

Every policy setting the scripts run is a function of the belief key, so the per-hunt costs
are deterministic: a cached entry is the cost a re-run gives (only the times differ).
"""
from __future__ import annotations

import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
import sh_opt  # noqa: E402
from sh_opt.errors import PolicyError  # noqa: E402
from sh_opt.policies import get  # noqa: E402
from sh_opt.simulate import sample_arrangements  # noqa: E402
from sh_opt.stats import paired_difference  # noqa: E402

_INST: dict = {}

#: Custom (scratch) policies by name: a script registers its classes here.
CUSTOM: dict = {}

#: The paper's policies (as ``bench_anytime.PAPER``); ``bayes-open-loop`` refuses beyond 20
#: candidates, so on the TPP hunts it is recorded as refused.
PAPER = ["proximity", "probability", "prob-prox", "salesman", "bayes-open-loop"]


def inst_of(fam: str) -> sh_opt.Instance:
    """The instance of a family name (see the module docstring)."""
    if fam in _INST:
        return _INST[fam]
    if fam in ("big36", "big90"):
        from bench_anytime import kx3

        _INST[fam] = kx3({"big36": 12, "big90": 30}[fam], 0)
    else:
        from bench_tpp_hunts import make_hunt

        head, _, j = fam.partition("-")
        n = int(head[3:])
        k = {50: 50, 100: 100, 250: 200}[n]
        file = f"EEuclideo.{n}.{k}.{j}.tpp" if j else None
        _INST[fam] = make_hunt(n, k, file)
    return _INST[fam]


def run(cache: Path, fam: str, seed: int, hunts: int, name: str, params: dict) -> dict:
    """Per-hunt costs of ``name(**params)`` on ``sample_arrangements(inst, hunts, seed)``,
    cached in ``cache``: {"costs", "dec_s", "visits", "cpu", "label"}; {"refused": reason}
    when the policy refuses the instance."""
    cache.mkdir(parents=True, exist_ok=True)
    label = json.dumps([fam, seed, hunts, name, params], sort_keys=True)
    f = cache / (hashlib.md5(label.encode()).hexdigest() + ".json")
    if f.exists():
        return json.loads(f.read_text())
    inst = inst_of(fam)
    arrs = sample_arrangements(inst, hunts, seed)
    pol = CUSTOM[name](**params) if name in CUSTOM else get(name, **params)
    t0 = time.process_time()
    try:
        pol.prepare(inst)
        df = sh_opt.simulate(inst, [pol], arrangements=arrs)
    except PolicyError as exc:
        out = {"label": label, "refused": str(exc)}
    else:
        out = {"label": label, "costs": df.cost.tolist(),
               "dec_s": df.decision_time_s.tolist(), "visits": df.visits.tolist(),
               "cpu": time.process_time() - t0}
    f.write_text(json.dumps(out))
    return out


def ci(a, b, ref: float | None = None) -> tuple[float, float, float]:
    """Paired mean difference ``a - b`` and its 95% interval (``sh_opt.stats.
    paired_difference``), as fractions of ``ref`` (default: the mean of ``b``)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d, lo, hi, _, _ = paired_difference(a, b)
    ref = float(np.mean(b)) if ref is None else ref
    return d / ref, lo / ref, hi / ref


def pct(t: tuple[float, float, float]) -> str:
    """``(d, lo, hi)`` as ``+x.xx% [+y.yy%, +z.zz%]``."""
    d, lo, hi = (100 * x for x in t)
    return f"{d:+.2f}% [{lo:+.2f}%, {hi:+.2f}%]"
