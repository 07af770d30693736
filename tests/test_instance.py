"""The shipped instances under ``instances/`` and their build script."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import LAB_EDGES, LAB_OBJECTS

from sh_opt import read

ROOT = Path(__file__).resolve().parents[1]
INSTANCES = ROOT / "instances"


def _build_module():
    spec = importlib.util.spec_from_file_location("instances_build", INSTANCES / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


BUILD = _build_module()
HAVE_SOURCES = (BUILD.absim_dir() / "bwi.dat").is_file()


def test_build_script_reproduces_every_file_byte_for_byte():
    """instances/build.py regenerates each shipped file exactly (the paper files only if the
    simulator's data are present), and builds no file that is not shipped."""
    files, found = BUILD.build()
    assert found == HAVE_SOURCES
    assert len(files) == (50 if found else 46)
    for rel, text in files.items():
        assert (INSTANCES / rel).read_bytes() == text.encode("utf-8"), rel
    shipped = {p.relative_to(INSTANCES).as_posix() for p in INSTANCES.rglob("*.json")
               if p.parent.name != "tpplib"}  # tpplib/: own build.py, tests/test_tpp_convert.py
    assert set(files) <= shipped
    if found:
        assert set(files) == shipped


def test_lab_is_the_complete_graph_of_bwi_dat_as_a_matrix():
    """lab.json: 8 nodes, start fc, a symmetric cost matrix with bwi.dat's 28 edge costs, and
    the four objects with the priors of bwi.dat."""
    lab = read(INSTANCES / "paper" / "lab.json")
    assert (lab.name, lab.cost_kind, lab.n_nodes, lab.nodes[lab.start]) == ("lab", "matrix", 8,
                                                                            "fc")
    assert np.array_equal(lab.direct, lab.direct.T)
    for a, b, c in LAB_EDGES:
        assert lab.direct[lab.node_index[a], lab.node_index[b]] == c
    prior = {o.name: {lab.nodes[p.nodes[0]]: p.prob for p in o.placements} for o in lab.objects}
    assert prior == LAB_OBJECTS
    assert not lab.is_metric_map  # fc-gc_1 is 3.1715: some direct edges are not shortest


def test_lab_incomplete_holds_the_robot_map_and_the_ten_runs():
    """lab_incomplete.json: 16 odometer edges, shortest paths for the rest, and Exp0..Exp9
    with A=pottedplant, B=bear, C=umbrella, D=ball (Exp0 and Exp5 checked by hand against
    robot_experiments.txt)."""
    inc = read(INSTANCES / "paper" / "lab_incomplete.json")
    assert inc.cost_kind == "edges" and len(inc.edge_list()) == 16
    ix = inc.node_index
    assert inc.cost[ix["kitchen"], ix["gc_middle"]] == pytest.approx(19.2753 + 9.0939)
    assert inc.route(ix["kitchen"], ix["gc_middle"]) == [ix["kitchen"], ix["gc_1"],
                                                          ix["gc_middle"]]
    assert [a.name for a in inc.arrangements] == [f"Exp{i}" for i in range(10)]

    def where(arr):
        return {o.name: inc.nodes[o.placements[j].nodes[0]]
                for o, j in zip(inc.objects, arr.placement, strict=True)}

    assert where(inc.arrangements[0]) == {"pottedplant": "whiteboard", "bear": "whiteboard",
                                          "umbrella": "gc_0", "ball": "kitchen"}
    assert where(inc.arrangements[5]) == {"pottedplant": "whiteboard", "bear": "gc_2",
                                          "umbrella": "gc_middle", "ball": "gc_middle"}


@pytest.mark.skipif(not HAVE_SOURCES, reason="paper data not found")
def test_letter_mapping_is_fixed_by_exp_dat_not_by_the_supports_alone():
    """The supports allow A and B to swap (both only at whiteboard and gc_2); exp.dat, whose
    plant and suitcase carry exactly the priors of pottedplant and bear, fixes the mapping."""
    src = BUILD.absim_dir()
    inc = read(src / "exp_incomplete_graph.dat")
    text = (src / "robot_experiments.txt").read_text("utf-8")
    runs = [dict(re.findall(r"([A-D]):\s*(\w+)", b))
            for b in re.findall(r"^Exp\d+\s*\n([^\n]+)", text, flags=re.M)]
    assert {r["A"] for r in runs} == {r["B"] for r in runs} == {"whiteboard", "gc_2"}
    BUILD.robot_arrangements(text, inc)  # raises if a letter leaves its object's support
    BUILD.check_exp_names(read(src / "exp.dat"), inc)  # raises if a prior differs


def test_generated_files_record_their_seed_and_rules():
    """Each generated file's metadata names its seed (also in the file name) and parameters;
    the hard families have supports of 18 and 24 nodes without the start."""
    files = sorted((INSTANCES / "generated").glob("*.json"))
    assert len(files) == 46
    for f in files:
        inst = read(f)
        meta = inst.metadata["generator"]
        assert f.stem.endswith(f"-s{meta['seed']}")
        if f.stem.startswith("paper-"):
            assert meta["params"]["n_nodes"] == int(f.stem[7:9])
            assert (meta["params"]["min_locations"], meta["params"]["max_locations"]) == (1, 3)
        else:
            k = meta["params"]["n_objects"]
            assert len(inst.support) == 3 * k and inst.start not in inst.support
            assert f.stem.startswith(f"hard-{k}x3-")


def test_readme_lists_every_shipped_file_family():
    """instances/README.md names each paper file and the generated families with their seeds."""
    text = (INSTANCES / "README.md").read_text("utf-8")
    for name in ("lab.json", "lab_incomplete.json", "basic.json", "exp.json", "paper-nNN-sS",
                 "hard-6x3", "hard-8x3", "build.py"):
        assert name in text, name
    assert json.dumps(list(BUILD.PAPER_SEEDS)) in text
