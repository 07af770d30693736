"""Rebuild the converted TPPLIB suite in this folder (see README.md).

    .venv/bin/python instances/tpplib/build.py [--src DIR]

``--src`` defaults to ``../shared/tpplib`` beside the repository (as ``tests/_paths.py``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import sh_opt
from sh_opt.tpp import read_tpp, to_hunt

HERE = Path(__file__).parent

#: (source file stem, rule, keyword arguments); the default rule is softmax, beta 1, 3 markets.
SUITE = [
    *[(f"EEuclideo.50.50.{i}", "softmax", {}) for i in range(1, 6)],
    ("EEuclideo.50.100.1", "softmax", {}),
    *[(f"CapEuclideo.50.50.{lam}.1", "softmax", {}) for lam in (1, 5, 9, 95, 99)],
    ("CapEuclideo.50.50.95.2", "softmax", {}),
    ("CapEuclideo.50.50.99.2", "softmax", {}),
    ("EEuclideo.100.50.1", "softmax", {}),
    ("EEuclideo.100.100.1", "softmax", {}),
    ("EEuclideo.50.50.1", "uniform", {"markets": None}),
    ("EEuclideo.50.50.1", "inverse-price", {"markets": 5}),
    ("EEuclideo.50.50.1", "softmax", {"beta": 0.3, "markets": None}),
    ("EEuclideo.50.50.1", "dirichlet", {"markets": 3, "seed": 0}),
    ("EEuclideo.50.50.1", "softmax", {"products": 10, "seed": 0}),
    ("EEuclideo.100.100.1", "softmax", {"products": 20, "seed": 0}),
    ("CapEuclideo.50.50.5.1", "quantity", {"markets": 3}),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--src", default=str(HERE.resolve().parents[2] / "shared" / "tpplib"))
    args = ap.parse_args()
    for stem, rule, kw in SUITE:
        hunt = to_hunt(read_tpp(Path(args.src) / f"{stem}.tpp"), rule, **kw)
        out = HERE / f"{hunt.name}.json"
        sh_opt.write(hunt, out)
        print(f"{out.name}: {hunt.n_nodes} nodes, {hunt.n_objects} objects, "
              f"support {len(hunt.support)}")


if __name__ == "__main__":
    main()
