"""The format registry's readers and writers: JSON and the paper simulator's ``.dat``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt import FormatError, Instance, generate, read, write
from sh_opt.formats import formats
from sh_opt.formats import json_format as jf
from sh_opt.formats.dat_format import dumps, dumps_exp, loads

DATA = Path(__file__).parents[1] / "data"
from _paths import ABSIM  # noqa: E402

ABSIM_DATS = sorted(ABSIM.glob("*.dat")) if ABSIM.is_dir() else []
needs_absim = pytest.mark.skipif(not ABSIM_DATS, reason=f"paper data not found in {ABSIM}")


def test_dat_reader_builds_the_hand_written_world():
    """tiny.dat: nodes in order of appearance, the '*' start, a/b fractions, a two-node
    placement, the edge costs and the metric closure through a, and [arr] as one arrangement."""
    inst = read(DATA / "tiny.dat")
    assert inst.name == "tiny"
    assert inst.nodes == ("s", "a", "b", "c")
    assert inst.start == 0
    assert inst.cost_kind == "edges"
    mug, key = inst.objects
    assert (mug.name, key.name) == ("mug", "key")
    assert [(p.nodes, p.prob) for p in mug.placements] == [((1,), 0.25), ((2, 3), 0.75)]
    assert [(p.nodes, p.prob) for p in key.placements] == [((3,), 1.0)]
    assert inst.cost[0, 2] == 3.5  # s -> a -> b
    assert inst.cost[2, 3] == 7.5  # b -> a -> s -> c
    assert inst.route(2, 3) == [2, 1, 0, 3]
    assert [(a.name, a.placement) for a in inst.arrangements] == [("arr", (1, 0))]


def test_arrangement_prefers_the_placement_with_exactly_its_nodes():
    """Placements {b} and {b, c}: '[arr] m b' is {b}, 'm c' is {b, c} (the only one holding c),
    and 'm b c' is {b, c}."""
    world = "[map]\na* b 1\nb c 1\n[distr]\nm b 1/2 b c 1/2\n[arr]\nm {}\n"
    assert [loads(world.format(w)).arrangements[0].placement for w in ("b", "c", "b c")] == [
        (0,), (1,), (1,)
    ]


def test_exp_variant_round_trips_objects_named_like_ids():
    """Objects named 'i1' and 'x' are written as ids i0 and i1; reading maps id i1 to 'x'
    (it was read as the name 'i1', and 'x' lost its [distr] line)."""
    inst = Instance.from_matrix([[0, 1, 1], [1, 0, 1], [1, 1, 0]],
                                {"i1": {"a": 1.0}, "x": {"b": 1.0}}, nodes=["s", "a", "b"])
    assert loads(dumps_exp(inst)) == inst


def test_exp_variant_reads_like_the_original_variant():
    """tiny_exp.dat ('!' edges, [start], [obj] ids, [hunt] without 'sock') gives tiny.dat's
    instance: ids become names and the object not hunted is dropped."""
    a = read(DATA / "tiny.dat")
    b = read(DATA / "tiny_exp.dat")
    assert b.name == "tiny_exp"
    assert b.replace(name="tiny") == a


def test_comments_blank_lines_and_windows_line_ends_are_ignored():
    """'#' lines, blank lines, indentation and CRLF line ends do not change the instance."""
    plain = loads("[map]\na* b 2\n[distr]\nm b 1\n")
    noisy = loads("# head\r\n\r\n  [map]\r\n # c\r\n  a* b 2 \r\n[distr]\r\nm b 1\r\n")
    assert plain == noisy


@pytest.mark.parametrize("suffix", [".dat", ".json"])
def test_a_leading_byte_order_mark_is_ignored(tmp_path, suffix):
    """A file saved with a UTF-8 BOM (Windows editors) reads as the same file without it."""
    inst = loads("[map]\na* b 2\n[distr]\nm b 1\n")
    plain = tmp_path / f"plain{suffix}"
    write(inst, plain)
    bom = tmp_path / f"bom{suffix}"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    assert read(bom) == read(plain)


@needs_absim
@pytest.mark.parametrize("path", ABSIM_DATS, ids=lambda p: p.name)
def test_every_paper_file_round_trips_through_both_formats(path, tmp_path):
    """read -> write -> read gives an equal instance, through .dat (both variants) and JSON."""
    inst = read(path)
    for fmt, name in (("dat", "x.dat"), ("dat-exp", "x.dat"), ("json", "x.json")):
        out = tmp_path / name
        write(inst, out, fmt)
        again = read(out)
        assert again == inst, fmt
        write(again, out, fmt)
        assert read(out) == inst


@needs_absim
def test_paper_files_have_the_documented_content():
    """bwi.dat: 8 nodes, start fc, 4 objects, complete graph (28 edges); exp.dat names its
    objects through [obj]; exp_incomplete_graph.dat has 16 edges and shortest paths."""
    bwi = read(ABSIM / "bwi.dat")
    assert (bwi.n_nodes, bwi.nodes[bwi.start], bwi.n_objects) == (8, "fc", 4)
    assert len(bwi.edge_list()) == 28
    exp = read(ABSIM / "exp.dat")
    assert [o.name for o in exp.objects] == ["ball", "person", "plant", "suitcase"]
    inc = read(ABSIM / "exp_incomplete_graph.dat")
    assert len(inc.edge_list()) == 16
    k, m = inc.node_index["kitchen"], inc.node_index["gc_middle"]
    assert inc.cost[k, m] == pytest.approx(19.2753 + 9.0939)  # kitchen -> gc_1 -> gc_middle


def test_dat_writer_keeps_name_metadata_node_order_and_cost_kind():
    """What .dat cannot say travels in '#@' directives: a matrix instance whose node order is
    not the order of first appearance, with metadata and display coordinates, round-trips."""
    inst = Instance.from_dict({
        "name": "odd order",
        "nodes": [{"name": n, "x": float(i), "y": 0.0} for i, n in enumerate("zyx")],
        "start": "y",
        "costs": {"type": "matrix", "matrix": [[0, 1, 2], [1, 0, 3], [2, 3, 0]]},
        "objects": [{"name": "o", "placements": [{"nodes": ["x"], "p": 1.0}]}],
        "metadata": {"seed": 3, "note": "x"},
    })
    text = dumps(inst)
    assert '#@name "odd order"' in text
    assert "#@costs matrix" in text
    assert loads(text) == inst
    assert loads(dumps_exp(inst)) == inst


def test_dat_writer_keeps_euclidean_coordinates():
    """A generated (Euclidean) instance written to .dat reads back equal, coordinates and all."""
    inst = generate(6, seed=4)
    assert loads(dumps(inst)) == inst


def test_dat_reader_rejects_edges_that_contradict_the_coordinates():
    """With '#@costs euclidean', an edge whose cost is not the distance is an error at its line."""
    text = dumps(generate(3, seed=0)).replace("[map]\n", "[map]\nl1 l2 1.0\n", 1)
    with pytest.raises(FormatError, match=r"<string>:\d+: edge 'l1' - 'l2' has cost 1.0"):
        loads(text)


def _two_nodes(second: str = "b", matrix=((0, 1), (1, 0)), arrangements: int = 1) -> dict:
    return {
        "nodes": ["a", second], "start": "a",
        "costs": {"type": "matrix", "matrix": [list(r) for r in matrix]},
        "objects": [{"name": "m", "placements": [{"nodes": [second], "p": 1.0}]}],
        "arrangements": [{"name": f"a{i}", "placement": {"m": second}}
                         for i in range(arrangements)],
    }


_ISOLATED = {
    "nodes": ["a", "b", "c"], "start": "a", "costs": {"type": "edges", "edges": [["a", "b", 1]]},
    "objects": [{"name": "m", "placements": [{"nodes": ["b"], "p": 1.0}]}],
}


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        (_two_nodes(arrangements=2), "2 arrangements; the .dat [arr] section holds one"),
        (_two_nodes("b c"), "node name 'b c' cannot be written"),
        (_two_nodes("0.5"), "node name '0.5' cannot be written"),
        (_two_nodes(matrix=((0, 1), (2, 0))),
         "costs are not symmetric ('a' -> 'b' is 1.0, back is 2.0)"),
        (_ISOLATED, "node 'c' has no edge"),
    ],
    ids=["two-arrangements", "blank-in-name", "numeric-name", "asymmetric", "isolated-node"],
)
def test_dat_writer_refuses_what_the_format_cannot_hold(data, fragment):
    """Several arrangements, blanks or numbers as names, asymmetric costs, isolated nodes."""
    inst = Instance.from_dict(data)
    with pytest.raises(FormatError) as err:
        dumps(inst)
    assert fragment in str(err.value)


def test_registry_lists_json_dat_and_dat_exp():
    """The three formats are registered; dat-exp is chosen by name only."""
    fm = formats()
    assert {"json", "dat", "dat-exp"} <= set(fm)
    assert fm["dat"].extensions == (".dat",)
    assert fm["dat-exp"].extensions == ()


def test_json_reader_checks_the_schema_before_building():
    """A misspelt top-level key is a schema violation naming the JSON path."""
    data = generate(3, seed=0).to_dict()
    data["arangements"] = []
    with pytest.raises(FormatError, match=r"^f.json: \$: schema violation: .*'arangements'"):
        jf.loads(json.dumps(data), "f.json")


def test_schema_accepts_every_shipped_instance():
    """Every JSON file under instances/ validates against the shipped schema."""
    files = sorted((Path(__file__).parents[2] / "instances").rglob("*.json"))
    assert len(files) >= 50
    for f in files:
        jf.validate(json.loads(f.read_text("utf-8")), str(f))


def test_schema_is_a_valid_draft_2020_12_schema():
    """The shipped schema itself passes the meta-schema and names draft 2020-12."""
    from jsonschema import Draft202012Validator

    s = jf.schema()
    assert s["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    Draft202012Validator.check_schema(s)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 7), k=st.integers(1, 4), lo=st.integers(1, 3), seed=st.integers(0, 10**6))
def test_generated_instances_round_trip_through_every_format(n, k, lo, seed):
    """Property: any generated instance survives JSON, .dat and dat-exp unchanged."""
    lo = min(lo, n)
    inst = generate(n, k, min_locations=lo, max_locations=min(3, n), seed=seed)
    assert jf.loads(jf.dumps(inst)) == inst
    if n > 1:  # a one-node world has no edge to list in .dat
        assert loads(dumps(inst)) == inst
        assert loads(dumps_exp(inst)) == inst
    assert np.array_equal(jf.loads(jf.dumps(inst)).cost, inst.cost)


# ---------------------------------------------------------------------- JSON strictness
def test_json_with_a_repeated_key_is_refused_naming_the_key_and_its_line(tmp_path):
    """json keeps the last of two equal keys; the reader refuses, with the key and line."""
    text = ('{"nodes": ["a", "b"], "start": "a",\n'
            ' "costs": {"type": "matrix", "matrix": [[0, 1], [1, 0]]},\n'
            ' "objects": [{"name": "m",\n'
            '   "placements": [{"nodes": ["b"], "p": 1, "p": 0.5}]}]}\n')
    p = tmp_path / "dup.json"
    p.write_text(text)
    with pytest.raises(FormatError) as info:
        read(p)
    assert info.value.line == 4
    assert str(info.value).startswith(f"{p}:4: invalid JSON: key 'p' appears twice in one "
                                      "object (the second at column 44)")
    top = text.replace('"start": "a",', '"start": "a", "start": "b",').replace(', "p": 0.5', "")
    with pytest.raises(FormatError, match=r":1: invalid JSON: key 'start' appears twice"):
        jf.loads(top, "top.json")


@pytest.mark.parametrize("constant", ["NaN", "Infinity", "-Infinity"])
def test_json_nan_and_infinity_are_not_json(constant):
    text = ('{"nodes": [{"name": "a", "x": X, "y": 0}, {"name": "b", "x": 1, "y": 0}], '
            '"start": "a", "costs": {"type": "euclidean"}, '
            '"objects": [{"name": "m", "placements": [{"nodes": ["b"], "p": 1}]}]}'
            ).replace("X", constant)
    with pytest.raises(FormatError, match=f"invalid JSON: {constant} is not a JSON number"):
        jf.loads(text, "x.json")


# ---------------------------------------------------------------------- networkx and GraphML
nx = pytest.importorskip("networkx")


def test_from_networkx_builds_the_metric_closure_of_a_weighted_map():
    """A 4-node path a-b-c-d with a shortcut a-c: costs are shortest paths, names str()."""
    g = nx.Graph()
    g.add_weighted_edges_from([(1, 2, 1.0), (2, 3, 1.0), (3, 4, 2.0), (1, 3, 5.0)])
    inst = Instance.from_networkx(g, start=1, objects={"mug": {4: 0.25, 3: 0.75}})
    assert inst.nodes == ("1", "2", "3", "4") and inst.nodes[inst.start] == "1"
    assert inst.cost_kind == "edges" and inst.cost[0, 3] == 4.0
    assert inst.route(0, 2) == [0, 1, 2]  # the shortcut a-c costs 5 > 2
    o = inst.objects[0]
    assert [(inst.nodes[p.nodes[0]], p.prob) for p in o.placements] == [("4", 0.25), ("3", 0.75)]


def test_from_networkx_honours_direction_weights_and_multi_node_placements():
    """DiGraph: one-way; weight=None: unit costs; a tuple of nodes: one placement seen from
    both; parallel edges: the cheapest; a missing weight: refused naming the edge."""
    d = nx.DiGraph()
    d.add_weighted_edges_from([("a", "b", 1), ("b", "c", 2), ("c", "a", 5)])
    inst = Instance.from_networkx(d, "a", {"m": {("b", "c"): 1.0}})
    assert inst.is_directed and inst.cost[2, 1] == 6.0 and inst.cost[1, 2] == 2.0
    assert inst.objects[0].placements[0].nodes == (1, 2)
    unit = Instance.from_networkx(d, "a", {"m": {"c": 1.0}}, weight=None)
    assert unit.cost[0, 2] == 2.0
    multi = nx.MultiGraph()
    multi.add_edge("a", "b", weight=3.0)
    multi.add_edge("a", "b", weight=2.0)
    assert Instance.from_networkx(multi, "a", {"m": {"b": 1.0}}).cost[0, 1] == 2.0
    g = nx.Graph()
    g.add_edge("a", "b")
    with pytest.raises(sh_opt.InstanceError, match=r"edge 'a' - 'b': has no 'weight' attribute"):
        Instance.from_networkx(g, "a", {"m": {"b": 1.0}})
    with pytest.raises(sh_opt.InstanceError, match=r"object 'm': unknown node 'z'"):
        Instance.from_networkx(g, "a", {"m": {"z": 1.0}}, weight=None)


@pytest.mark.parametrize("which", ["lab", "lab_incomplete", "generated", "multi", "directed"])
def test_to_networkx_and_graphml_round_trip_exactly(which, tmp_path):
    """from_networkx(to_networkx(i)) == i, and a .graphml file read back equals the instance
    (matrix, edges with arrangements, Euclidean, multi-node placements, a directed map)."""
    paper = Path(__file__).resolve().parents[2] / "instances" / "paper"
    inst = {
        "lab": lambda: read(paper / "lab.json"),
        "lab_incomplete": lambda: read(paper / "lab_incomplete.json"),
        "generated": lambda: generate(7, seed=4),
        "multi": lambda: read(DATA / "tiny.dat"),
        "directed": lambda: Instance.from_dict({
            "nodes": ["a", "b", "c"], "start": "a",
            "costs": {"type": "edges", "directed": True,
                      "edges": [["a", "b", 1.5], ["b", "c", 0.1 + 0.2], ["c", "a", 5]]},
            "objects": [{"name": "m", "placements": [{"nodes": ["c"], "p": 0.3},
                                                     {"nodes": ["b"], "p": 0.7}]}]}),
    }[which]()
    g = inst.to_networkx()
    assert g.is_directed() == inst.is_directed
    assert Instance.from_networkx(g) == inst
    write(inst, tmp_path / "map.graphml")
    assert read(tmp_path / "map.graphml") == inst


def test_graphml_of_a_hand_made_map_reads_per_node_priors(tmp_path):
    """A map drawn in another tool: node attributes p_<object>, graph attribute start."""
    g = nx.Graph(start="dock", name="floor2")
    g.add_node("dock", x=0.0, y=0.0)
    g.add_node("lab", x=3.0, y=4.0, p_mug=0.5)
    g.add_node("office", x=3.0, y=0.0, p_mug=0.5, p_key=1.0)
    g.add_weighted_edges_from([("dock", "lab", 5.0), ("lab", "office", 4.0)])
    nx.write_graphml(g, tmp_path / "floor2.graphml")
    inst = read(tmp_path / "floor2.graphml")
    assert inst.name == "floor2" and inst.nodes[inst.start] == "dock"
    assert [o.name for o in inst.objects] == ["mug", "key"]
    assert inst.cost[0, 2] == 9.0 and inst.coords is not None


def test_graphml_whose_node_priors_disagree_with_its_objects_is_refused(tmp_path):
    """An edit to p_<object> that the 'objects' attribute does not follow is not lost
    silently; broken XML is a FormatError with its line."""
    g = generate(4, seed=0).to_networkx()
    node = next(v for v in g.nodes if any(k.startswith("p_") for k in g.nodes[v]))
    key = next(k for k in g.nodes[node] if k.startswith("p_"))
    g.nodes[node][key] = 0.123
    for k in ("objects", "metadata"):
        g.graph[k] = json.dumps(g.graph[k])
    nx.write_graphml(g, tmp_path / "edited.graphml")
    with pytest.raises(sh_opt.InstanceError, match=rf"node '{node}' has {key}=0.123, but"):
        read(tmp_path / "edited.graphml")
    (tmp_path / "broken.graphml").write_text("<graphml>\n<graph>\n<node id='a'>\n</graphml>")
    with pytest.raises(FormatError, match=r"broken.graphml:4: invalid GraphML"):
        read(tmp_path / "broken.graphml")
