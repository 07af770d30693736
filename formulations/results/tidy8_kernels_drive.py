"""Old vs new table-rollout kernels in the same run (tidy8): ``benchmarks/bench_rollout.py``
alternately on two source trees (``PYTHONPATH``), median of the runs; the benchmark itself
keeps numba's compile time out (one untimed decision or hunt first).

    git archive fe15d3f sh_opt | tar -x -C /tmp/old-tree     # the tree before the merge
    PYTHONPATH=/tmp/old-tree .venv/bin/python benchmarks/bench_rollout.py --part profile \
        --families kx3 --ks 6 --seeds 1                     # compiles the old tree's cache
    flock /work/notes/bench.lock .venv/bin/python formulations/results/tidy8_kernels_drive.py \
        7 /tmp/old-tree .

Argument 1: repetitions (each runs the parts on both trees, in alternating order);
2: the old tree; 3: the new tree (a checkout with ``.venv``); 4 (optional): the parts,
comma-separated (default ``profile,time``).
"""
import os
import re
import statistics as st
import subprocess
import sys

REPS = int(sys.argv[1]) if len(sys.argv) > 1 else 3
OLD = os.path.abspath(sys.argv[2]) if len(sys.argv) > 2 else "/tmp/tidy8-old"
NEW_TREE = os.path.abspath(sys.argv[3]) if len(sys.argv) > 3 else "/work/wt-tidy8"
BENCH = os.path.join(NEW_TREE, "benchmarks", "bench_rollout.py")
PY = os.path.join(NEW_TREE, ".venv", "bin", "python")
TREES = {"old": OLD, "new": NEW_TREE}
PARTS = {
    "profile": ["--part", "profile", "--families", "kx3", "--ks", "6", "7", "8", "--seeds", "2"],
    "time": ["--part", "time", "--families", "kx3", "--ks", "6", "7", "8", "--seeds", "2",
             "--hunts", "8", "--only-table-rollout"],
}
if len(sys.argv) > 4:
    PARTS = {p: PARTS[p] for p in sys.argv[4].split(",")}


def run(tree: str, args: list[str]) -> str:
    env = dict(os.environ, PYTHONPATH=TREES[tree])
    return subprocess.run([PY, BENCH, *args], env=env, capture_output=True, text=True,
                          check=True).stdout


def cells(line: str) -> list[str]:
    return [c.strip() for c in line.split("|")[1:-1]]


def main() -> None:
    print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    res: dict[tuple[str, str], list] = {(p, t): [] for p in PARTS for t in TREES}
    for rep in range(REPS):
        for part, args in PARTS.items():
            for tree in (("old", "new") if rep % 2 == 0 else ("new", "old")):
                rows = [cells(x) for x in run(tree, args).splitlines()
                        if x.startswith("| kx3") or re.match(r"\| \d+x3 \|", x)]
                if part == "profile":  # instance, support, CPU ms, decision, memo entries
                    total = sum(float(r[2]) for r in rows)
                    facts = [(r[0], r[3], r[4]) for r in rows]
                else:  # family, policy, decisions, median wall, p95, max, median CPU, ...
                    total = sum(float(r[6]) for r in rows)
                    facts = [(r[0], r[2]) for r in rows]
                res[(part, tree)].append((total, facts))
                print(f"rep {rep} {part} {tree}: {total:.3f}", flush=True)
    print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    for part in PARTS:
        old = [r[0] for r in res[(part, "old")]]
        new = [r[0] for r in res[(part, "new")]]
        runs = res[(part, "old")] + res[(part, "new")]
        same = all(r[1] == runs[0][1] for r in runs)
        print(f"{part}: old median {st.median(old):.3f} {sorted(old)}")
        print(f"{part}: new median {st.median(new):.3f} {sorted(new)}")
        print(f"{part}: new/old {st.median(new) / st.median(old):.3f}; the same decisions, "
              f"memo sizes and decision counts in every run: {same}")


if __name__ == "__main__":
    main()
