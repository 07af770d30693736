"""Rebuild every file under ``instances/`` byte for byte.

Usage::

    python instances/build.py            # write the files
    python instances/build.py --check    # exit 1 if any file differs from what would be built

The paper instances are converted from the paper simulator's data files, read from
``$SH_OPT_ABSIM_DIR`` or else ``../shared/data/absim`` next to the repository (see
``instances/README.md``); without them only the generated suite is built or checked.
The generated suite depends only on :func:`sh_opt.generate` and the seeds listed here.
"""

from __future__ import annotations

import argparse
import itertools
import os
import re
import sys
from pathlib import Path

from sh_opt import Instance, generate, read
from sh_opt.formats.json_format import dumps

HERE = Path(__file__).resolve().parent
UPSTREAM = "utexas-bwi/scavenger_hunt, folder bwi_scavenger/ (commit bebffb2, June 2021)"

#: Generated suite: (file stem, generate() keyword arguments), seeds recorded in the metadata.
PAPER_SIZES = range(3, 11)
PAPER_SEEDS = range(5)
HARD_SEEDS = range(3)
HARD = {"hard-6x3": dict(n_nodes=19, n_objects=6), "hard-8x3": dict(n_nodes=25, n_objects=8)}

#: robot_experiments.txt letters -> object names of exp_incomplete_graph.dat (checked below).
LETTERS = {"A": "pottedplant", "B": "bear", "C": "umbrella", "D": "ball"}
#: the same objects under their exp.dat names (same distributions, checked below).
EXP_NAMES = {"plant": "pottedplant", "suitcase": "bear", "person": "umbrella", "ball": "ball"}


def absim_dir() -> Path:
    """Folder of the paper simulator's data files."""
    env = os.environ.get("SH_OPT_ABSIM_DIR")
    return Path(env) if env else HERE.parent.parent / "shared" / "data" / "absim"


def as_matrix(inst: Instance, name: str, source: str, note: str) -> Instance:
    """The complete graph of a ``.dat`` file stored as a cost matrix, with its provenance."""
    data = inst.to_dict()
    data.update(name=name, costs={"type": "matrix", "matrix": inst.direct.tolist()})
    data["metadata"] = {"source": f"{source} from {UPSTREAM}", "built_by": "instances/build.py",
                        "note": note}
    return Instance.from_dict(data)


def robot_arrangements(text: str, inst: Instance) -> list[dict]:
    """The ten arrangements of ``robot_experiments.txt``, checked against the supports."""
    out = []
    for name, body in re.findall(r"^(Exp\d+)\s*\n([^\n]+)", text, flags=re.M):
        placement = dict(re.findall(r"([A-D]):\s*(\w+)", body))
        if sorted(placement) != sorted(LETTERS):
            raise ValueError(f"{name}: expected letters A-D, got {body!r}")
        out.append({"name": name, "placement": {LETTERS[k]: v for k, v in placement.items()}})
    if len(out) != 10:
        raise ValueError(f"expected 10 arrangements, found {len(out)}")
    consistent = [
        perm for perm in itertools.permutations(o.name for o in inst.objects)
        if all(inst.node_index[a["placement"][LETTERS[k]]]
               in inst.objects[inst.object_index[obj]].support
               for a in out for k, obj in zip(sorted(LETTERS), perm, strict=True))
    ]
    if tuple(LETTERS[k] for k in sorted(LETTERS)) not in consistent:
        raise ValueError("the letter mapping puts an object outside its support")
    return out


def check_exp_names(exp: Instance, incomplete: Instance) -> None:
    """exp.dat's objects have exactly the distributions of their exp_incomplete_graph names."""
    def prior(inst: Instance, name: str) -> dict:
        o = inst.objects[inst.object_index[name]]
        return {tuple(inst.nodes[n] for n in p.nodes): p.prob for p in o.placements}

    for exp_name, name in EXP_NAMES.items():
        if prior(exp, exp_name) != prior(incomplete, name):
            raise ValueError(f"exp.dat {exp_name!r} and {name!r} have different priors")


def paper_files(src: Path) -> dict[str, str]:
    """The converted paper instances (relative path -> file text)."""
    lab = as_matrix(read(src / "bwi.dat"), "lab", "bwi.dat",
                    "the lab as the simulator's complete graph; start fc")
    basic = as_matrix(read(src / "basic.dat"), "basic", "basic.dat",
                      "a small generated 5-node instance of the simulator")
    exp = as_matrix(read(src / "exp.dat"), "exp", "exp.dat",
                    "the lab as used for the robot runs (complete graph, later format variant)")
    inc = read(src / "exp_incomplete_graph.dat")
    check_exp_names(exp, inc)
    data = inc.to_dict()
    data["name"] = "lab_incomplete"
    data["arrangements"] = robot_arrangements(
        (src / "robot_experiments.txt").read_text("utf-8"), inc)
    data["metadata"] = {
        "source": f"exp_incomplete_graph.dat and robot_experiments.txt from {UPSTREAM}",
        "built_by": "instances/build.py",
        "note": "the real lab map: edge lengths are the robot's odometer readings, other "
                "distances are shortest paths; arrangements Exp0..Exp9 are the robot runs",
        "letters": {k: f"{v} (robot_experiments.txt: {w})" for (k, v), w in
                    zip(LETTERS.items(), ("Plant", "Suitcase", "Person", "Ball"), strict=True)},
    }
    inc = Instance.from_dict(data)
    return {f"paper/{i.name}.json": dumps(i) for i in (lab, inc, basic, exp)}


def generated_files() -> dict[str, str]:
    """The generated suite (relative path -> file text)."""
    out = {}
    for n, s in itertools.product(PAPER_SIZES, PAPER_SEEDS):
        name = f"paper-n{n:02d}-s{s}"
        out[f"generated/{name}.json"] = dumps(generate(n, seed=s, name=name))
    for stem, kw in HARD.items():
        for s in HARD_SEEDS:
            name = f"{stem}-s{s}"
            inst = generate(**kw, min_locations=3, max_locations=3, seed=s, name=name,
                            exclude_start=True, disjoint=True)
            out[f"generated/{name}.json"] = dumps(inst)
    return out


def build() -> tuple[dict[str, str], bool]:
    """Every file's text, and whether the paper sources were found."""
    files = generated_files()
    src = absim_dir()
    found = (src / "bwi.dat").is_file()
    if found:
        files.update(paper_files(src))
    return files, found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    files, found = build()
    if not found:
        print(f"paper sources not found in {absim_dir()}; paper/ skipped", file=sys.stderr)
    bad = []
    for rel, text in sorted(files.items()):
        path = HERE / rel
        if args.check:
            if not path.is_file() or path.read_bytes() != text.encode("utf-8"):
                bad.append(rel)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(text.encode("utf-8"))
    if bad:
        print("differ from the build: " + ", ".join(bad), file=sys.stderr)
        return 1
    print(f"{len(files)} files {'checked' if args.check else 'written'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
