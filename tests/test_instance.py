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
               if p.parent.name != "tpplib"}  # tpplib/: own build.py, tests/tpp/test_tpp_convert.py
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


# ---------------------------------------------------------------------- immutable values
import math  # noqa: E402
import pickle  # noqa: E402

from sh_opt import Instance, InstanceError, evaluate, generate  # noqa: E402
from sh_opt.placements import is_frozen  # noqa: E402


def _exposed_arrays(inst: Instance) -> dict[str, np.ndarray]:
    t = inst.tables
    out = {"direct": inst.direct, "cost": inst.cost, "next_hop": inst.next_hop,
           "closure.pred": inst._closure[1], "tables.obj": t.obj, "tables.prob": t.prob,
           "tables.inc_pl": t.inc_pl, "tables.inc_node": t.inc_node,
           "tables.pair_obj": t.pair_obj, "tables.pair_node": t.pair_node,
           "tables.entry_pair": t.entry_pair, "tables.first": t.first}
    out.update({f"tables.node_placements[{i}]": a for i, a in enumerate(t.node_placements)})
    if inst.coords is not None:
        out["coords"] = inst.coords
    return out


@pytest.mark.parametrize("source", ["matrix", "euclidean", "edges"])
def test_no_exposed_array_can_be_made_writable(source):
    """Every array an instance exposes is backed by immutable bytes: setflags(write=True)
    raises on it and on its views (it succeeded on Instance.cost before)."""
    inst = {"matrix": lambda: read(INSTANCES / "paper" / "lab.json"),
            "euclidean": lambda: generate(6, seed=2),
            "edges": lambda: read(INSTANCES / "paper" / "lab_incomplete.json")}[source]()
    for name, arr in _exposed_arrays(inst).items():
        assert is_frozen(arr), name
        for view in (arr, arr.T, arr[...], arr.view()):
            with pytest.raises(ValueError, match="cannot set WRITEABLE flag"):
                view.setflags(write=True)
        with pytest.raises(ValueError):
            arr[(0,) * arr.ndim] = 1


def test_the_constructor_copies_the_callers_arrays():
    """The caller's arrays stay writable and theirs; editing them changes neither the costs,
    nor evaluate, nor to_dict (issue 8: an in-place edit moved evaluate from 332.53 to 2.94
    while to_dict kept the old costs)."""
    lab = read(INSTANCES / "paper" / "lab.json")
    before = evaluate(lab, "proximity").expected_cost
    direct = np.array(lab.direct)  # a writable copy, as a user would build one
    coords = np.array([[0.0, float(i)] for i in range(lab.n_nodes)])
    inst = Instance(lab.name, lab.nodes, lab.start, lab.objects, "matrix", direct, coords)
    assert direct.flags.writeable and inst.direct is not direct
    direct[:] = 0.01
    coords[:] = 7.0
    assert np.array_equal(inst.direct, lab.direct) and inst.coords[1, 1] == 1.0
    assert evaluate(inst, "proximity").expected_cost == pytest.approx(before)
    assert inst.to_dict()["costs"]["matrix"] == lab.direct.tolist()


def test_pickled_and_copied_instances_stay_frozen():
    """Unpickling makes fresh arrays: they are frozen again."""
    inst = generate(5, seed=1)
    back = pickle.loads(pickle.dumps(inst))
    assert back == inst
    for name, arr in _exposed_arrays(back).items():
        assert is_frozen(arr), name


def test_metadata_is_a_read_only_copy():
    """The caller's metadata dict is copied deeply; the instance's is read-only."""
    meta = {"source": {"file": "a.json"}}
    inst = Instance.from_matrix([[0, 1], [1, 0]], {"m": {"1": 1.0}}).replace(metadata=meta)
    meta["source"]["file"] = "changed"
    assert inst.metadata["source"]["file"] == "a.json"
    with pytest.raises(TypeError):
        inst.metadata["x"] = 1  # type: ignore[index]


# ---------------------------------------------------------------------- numeric limits
def test_costs_whose_sums_could_overflow_are_refused_naming_the_entry():
    """max cost x n^2 <= 1e300: 1e306 (an OverflowError traceback in evaluate before) is
    refused at build time with the entry; 1e290 on 3 nodes is fine."""
    big = [[0, 1e306, 1], [1e306, 0, 1], [1, 1, 0]]
    with pytest.raises(InstanceError, match=r"costs.matrix\[0\]\[1\]: cost 1e\+306 is too "
                                            r"large: with 3 nodes a cost must be at most"):
        Instance.from_matrix(big, {"m": {"1": 1.0}})
    with pytest.raises(InstanceError, match=r"costs.edges\[0\] \('a' - 'b'\): cost 1e\+306"):
        Instance.from_edges([("a", "b", 1e306)], {"m": {"b": 1.0}}, start="a")
    ok = Instance.from_matrix([[0, 1e290], [1e290, 0]], {"m": {"1": 1.0}})
    assert math.isfinite(evaluate(ok, "proximity").expected_cost)
    direct = np.array([[0.0, 1e306], [1e306, 0.0]])
    with pytest.raises(InstanceError, match=r"direct: from '0' to '1': cost 1e\+306 is too"):
        Instance("x", ("0", "1"), 0, ok.objects, "matrix", direct)


def test_an_integer_too_large_for_a_float_is_a_clear_error_not_an_overflow():
    """JSON integers of 400 digits: 'not finite', not OverflowError."""
    with pytest.raises(InstanceError, match=r"costs.matrix\[0\]\[1\]: cost ~10\^399 is not finite"):
        Instance.from_dict({"nodes": ["a", "b"], "start": "a",
                            "costs": {"type": "matrix", "matrix": [[0, 10**399], [1, 0]]},
                            "objects": [{"name": "m", "placements": [{"nodes": ["b"],
                                                                      "p": 1}]}]})


def test_more_nodes_than_the_limit_are_refused_before_any_allocation():
    """10^9 nodes: refused at once (MAX_NODES), from generate() and from a node list."""
    import time

    from sh_opt.instance import MAX_NODES

    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"n_nodes must be at most 5000, got 1000000000"):
        generate(10**9)
    with pytest.raises(InstanceError, match=rf"{MAX_NODES + 1} nodes is more than the "
                                            f"{MAX_NODES}"):
        Instance.from_dict({"nodes": [str(i) for i in range(MAX_NODES + 1)], "start": "0",
                            "costs": {"type": "euclidean"}, "objects": []})
    assert time.perf_counter() - t0 < 2.0


# ---------------------------------------------------------------------- directed maps
def test_directed_edges_are_one_way_and_round_trip():
    """costs.directed: a -> b -> c -> a costs 1, 2, 5: c to b goes round through a (6)."""
    data = {"nodes": ["a", "b", "c"], "start": "a",
            "costs": {"type": "edges", "directed": True,
                      "edges": [["a", "b", 1], ["b", "c", 2], ["c", "a", 5]]},
            "objects": [{"name": "m", "placements": [{"nodes": ["c"], "p": 1}]}]}
    inst = Instance.from_dict(data)
    assert inst.is_directed
    assert inst.cost.tolist() == [[0, 1, 3], [7, 0, 2], [5, 6, 0]]
    assert inst.route(2, 1) == [2, 0, 1]
    assert inst.to_dict()["costs"] == {"type": "edges", "directed": True,
                                       "edges": [["a", "b", 1.0], ["b", "c", 2.0],
                                                 ["c", "a", 5.0]]}
    assert Instance.from_dict(inst.to_dict()) == inst
    with pytest.raises(InstanceError, match=r"costs.directed: expected true or false"):
        Instance.from_dict({**data, "costs": {**data["costs"], "directed": "yes"}})
