"""Rebuild the converted TPPLIB suite in this folder byte for byte (see README.md).

Usage::

    .venv/bin/python instances/tpplib/build.py [--src DIR]            # write the files
    .venv/bin/python instances/tpplib/build.py [--src DIR] --check    # exit 1 if any differs

``--src`` defaults to ``$SH_OPT_SHARED/tpplib``, else ``../shared/tpplib`` beside the
repository (as ``tests/_paths.py``). Each hunt records its source by file name and SHA-256
only (no folder of the machine it was built on), so the build is the same everywhere.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from sh_opt.formats.json_format import dumps
from sh_opt.tpp import read_tpp, to_hunt

HERE = Path(__file__).resolve().parent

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


def default_src() -> Path:
    """The folder of the TPPLIB files."""
    shared = os.environ.get("SH_OPT_SHARED")
    return Path(shared) / "tpplib" if shared else HERE.parents[2] / "shared" / "tpplib"


def build(src: Path) -> dict[str, str]:
    """Every file of the suite: file name -> text."""
    out = {}
    for stem, rule, kw in SUITE:
        hunt = to_hunt(read_tpp(src / f"{stem}.tpp"), rule, **kw)
        out[f"{hunt.name}.json"] = dumps(hunt)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--src", type=Path, default=None, help="folder of the .tpp files")
    ap.add_argument("--check", action="store_true", help="compare, do not write")
    args = ap.parse_args(argv)
    src = args.src or default_src()
    if not src.is_dir():
        print(f"TPPLIB sources not found in {src}; give --src", file=sys.stderr)
        return 2
    files = build(src)
    bad = []
    for name, text in sorted(files.items()):
        path = HERE / name
        if args.check:
            if not path.is_file() or path.read_bytes() != text.encode("utf-8"):
                bad.append(name)
        else:
            path.write_bytes(text.encode("utf-8"))
    extra = sorted(p.name for p in HERE.glob("*.json") if p.name not in files)
    if extra:
        print("not built by this script: " + ", ".join(extra), file=sys.stderr)
    if bad:
        print("differ from the build: " + ", ".join(bad), file=sys.stderr)
    if bad or extra:
        return 1
    print(f"{len(files)} files {'checked' if args.check else 'written'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
