"""Bad instance files: one table of (file content -> exception type, message fragments).

Every message must name the file, and the line (``.dat``, invalid JSON) or the field / JSON
path (JSON), the object or node at fault and the offending value.
"""

from __future__ import annotations

import json
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sh_opt import FormatError, Instance, InstanceError, read
from sh_opt.formats.dat_format import loads
from sh_opt.formats.json_format import loads as json_loads

OK_MAP = "[map]\na* b 2\n"


def dat(body: str) -> str:
    """A .dat file: the two-node map ``a* - b`` followed by ``body``."""
    return OK_MAP + body


BASE: dict[str, Any] = {
    "nodes": ["a", "b"],
    "start": "a",
    "costs": {"type": "matrix", "matrix": [[0, 1], [1, 0]]},
    "objects": [{"name": "m", "placements": [{"nodes": ["b"], "p": 1}]}],
}


def js(**changes: Any) -> str:
    """A JSON file: :data:`BASE` with top-level keys replaced (``None`` removes a key)."""
    data = {**json.loads(json.dumps(BASE)), **changes}
    return json.dumps({k: v for k, v in data.items() if v is not None}, indent=1)


def obj(*placements: tuple[Any, Any], name: str = "m") -> dict:
    return {"name": name, "placements": [{"nodes": n, "p": p} for n, p in placements]}


# (id, suffix, content, exception type, line or None, fragments)
CASES = [
    # ------------------------------------------------------------------ .dat: probabilities
    ("dat-prob-above-1", ".dat", dat("[distr]\nm b 3/2\n"), InstanceError, 4,
     ["object 'm' placement 0", "probability '3/2' is outside (0, 1]"]),
    ("dat-prob-zero", ".dat", dat("[distr]\nm b 0 a 1\n"), InstanceError, 4,
     ["object 'm' placement 0", "probability '0' is outside (0, 1]"]),
    ("dat-prob-negative", ".dat", dat("[distr]\nm b -0.5 a 1\n"), InstanceError, 4,
     ["probability '-0.5' is outside (0, 1]"]),
    ("dat-prob-sum", ".dat", dat("[distr]\nk a 1\nm b 0.5 a 0.4\n"), InstanceError, 5,
     ["object 'm'", "probabilities sum to 0.9, expected 1"]),
    ("dat-fraction-sum", ".dat", dat("[distr]\nm b 1/3 a 1/3\n"), InstanceError, 4,
     ["object 'm'", "probabilities sum to 0.666666666667, expected 1"]),
    # 0.3 + 0.3 + 0.3 is 0.8999999999999999 in floats: printed readably
    ("dat-prob-sum-rounding", ".dat", "[map]\na* b 2\nb c 2\n[distr]\nm a 0.3 b 0.3 c 0.3\n",
     InstanceError, 5, ["object 'm'", "probabilities sum to 0.9, expected 1"]),
    ("dat-fraction-by-zero", ".dat", dat("[distr]\nm b 1/0\n"), InstanceError, 4,
     ["object 'm' placement 0", "probability '1/0' is not a number"]),
    # ------------------------------------------------------------------ .dat: costs
    ("dat-cost-negative", ".dat", "[map]\na* b -2\n[distr]\nm b 1\n", InstanceError, 2,
     ["costs.edges[0] ('a' - 'b')", "cost -2.0 is negative"]),
    ("dat-cost-nan", ".dat", "[map]\na* b 1\nb c nan\n[distr]\nm b 1\n", InstanceError, 3,
     ["costs.edges[1]", "cost nan is not finite"]),
    ("dat-cost-inf", ".dat", "[map]\na* b inf\n[distr]\nm b 1\n", InstanceError, 2,
     ["cost inf is not finite"]),
    ("dat-cost-text", ".dat", "[map]\na* b far\n[distr]\nm b 1\n", FormatError, 2,
     ["edge cost 'far' is not a number"]),
    # ------------------------------------------------------------------ .dat: nodes
    ("dat-unreachable", ".dat", "[map]\na* b 1\nc d 1\n[distr]\nm b 0.5 d 0.5\n",
     InstanceError, 5,
     ["'m'", "node 'd' has positive probability but cannot be reached from the start 'a'"]),
    ("dat-unknown-node-distr", ".dat", dat("[distr]\nm zz 1\n"), FormatError, 4,
     ["object 'm'", "unknown node 'zz'"]),
    ("dat-unknown-start", ".dat", "[map]\na b 1\n[start]\nq\n[distr]\nm b 1\n", FormatError, 4,
     ["start node 'q' is not a node of [map]"]),
    ("dat-unknown-node-arr", ".dat", dat("[distr]\nm b 1\n[arr]\nm q\n"), FormatError, 6,
     ["'m'", "unknown node 'q'"]),
    ("dat-repeated-edge", ".dat", dat("b a 3\n[distr]\nm b 1\n"), InstanceError, 3,
     ["costs.edges[1]", "repeated edge 'b' - 'a'"]),
    # ------------------------------------------------------------------ .dat: objects
    ("dat-duplicate-object", ".dat", dat("[distr]\nm b 1\nm a 1\n"), InstanceError, 5,
     ["duplicate object name 'm'"]),
    ("dat-duplicate-object-id", ".dat", dat("[obj]\ni0 m\ni0 k\n[distr]\ni0 b 1\n"),
     FormatError, 5, ["object id 'i0' declared twice (first at line 4)"]),
    ("dat-undeclared-object-id", ".dat", dat("[obj]\ni0 m\n[distr]\ni1 b 1\n"), FormatError, 6,
     ["object 'i1' is not declared in [obj]"]),
    ("dat-no-placement", ".dat", dat("[distr]\nm\n"), InstanceError, 4,
     ["object 'm'", "has no placement"]),
    ("dat-hunt-unknown", ".dat", dat("[distr]\nm b 1\n[hunt]\nk\n"), FormatError, 6,
     ["object 'k' in [hunt] has no [distr] line"]),
    # a placement that matches no prior placement is reported at the [arr] header
    ("dat-arr-no-match", ".dat", dat("[distr]\nm b 1\n[arr]\nm a\n"), InstanceError, 5,
     ["arrangements[0] 'arr'", "no placement of object 'm' matches ['a']"]),
    # ------------------------------------------------------------------ .dat: start
    ("dat-no-start", ".dat", "[map]\na b 1\n[distr]\nm b 1\n", InstanceError, None,
     ["start", "no start node given"]),
    ("dat-two-stars", ".dat", "[map]\na* b 1\nb* c 1\n[distr]\nm b 1\n", FormatError, 3,
     ["repeated start: 'b' here, 'a' at line 2"]),
    ("dat-star-and-start", ".dat", dat("[start]\nb\n[distr]\nm b 1\n"), FormatError, 4,
     ["repeated start: 'b' here, 'a' at line 2"]),
    ("dat-two-start-lines", ".dat", "[map]\na b 1\n[start]\na\nb\n[distr]\nm b 1\n",
     FormatError, 5, ["repeated start: 'b' here, 'a' at line 4"]),
    # ------------------------------------------------------------------ .dat: empty
    ("dat-empty", ".dat", "", InstanceError, None, ["nodes", "the instance has no nodes"]),
    ("dat-only-comments", ".dat", "# nothing\n\n# here\n", InstanceError, None,
     ["the instance has no nodes"]),
    ("dat-no-objects", ".dat", OK_MAP, InstanceError, None,
     ["objects", "the instance has no objects"]),
    # ------------------------------------------------------------------ .dat: syntax
    ("dat-short-edge", ".dat", "[map]\na* b\n", FormatError, 2, ["malformed edge 'a* b'"]),
    ("dat-junk-after-edge", ".dat", "[map]\na* b 1 x\n", FormatError, 2,
     ["malformed edge 'a* b 1 x'"]),
    ("dat-mixed-bang", ".dat", "[map]\na* b 1 !\nb c 1\n", FormatError, 3,
     ["one-way edges are not supported"]),
    ("dat-locations-without-prob", ".dat", dat("[distr]\nm a b\n"), FormatError, 4,
     ["object 'm': locations ['a', 'b'] have no probability after them"]),
    ("dat-prob-without-location", ".dat", dat("[distr]\nm 0.5 b 0.5\n"), FormatError, 4,
     ["object 'm': probability '0.5' has no location before it"]),
    ("dat-outside-section", ".dat", "a* b 1\n", FormatError, 1, ["outside any section"]),
    ("dat-unknown-section", ".dat", dat("[maps]\n"), FormatError, 3,
     ["unknown section '[maps]'", "[distr]"]),
    ("dat-bad-header", ".dat", dat("[distr\n"), FormatError, 3,
     ["malformed section header '[distr'"]),
    ("dat-unknown-directive", ".dat", "#@colour red\n" + dat("[distr]\nm b 1\n"), FormatError,
     1, ["unknown directive '#@colour'"]),
    ("dat-non-utf8", ".dat", dat("[distr]\nm b 1 \xff\n").encode("latin-1"), FormatError, 4,
     ["byte 0xff at offset", "not valid UTF-8"]),
    # ------------------------------------------------------------------ JSON: syntax
    ("json-invalid", ".json", "{\n \"nodes\": [\"a\"],\n ,\n}", FormatError, 3,
     ["invalid JSON"]),
    ("json-truncated", ".json", js()[:-5], FormatError, js()[:-5].count("\n") + 1,
     ["invalid JSON"]),
    ("json-non-utf8", ".json", b'{"name": "caf\xe9"}', FormatError, 1,
     ["byte 0xe9 at offset 13", "not valid UTF-8"]),
    ("json-nested-too-deep", ".json", "[" * 100_000, FormatError, None,
     ["invalid JSON: nested too deeply"]),
    # ------------------------------------------------------------------ JSON: schema
    ("json-prob-above-1", ".json", js(objects=[obj((["b"], 1.5))]), FormatError, None,
     ["$.objects[0].placements[0].p", "1.5 is greater than the maximum of 1", "value 1.5"]),
    ("json-prob-zero", ".json", js(objects=[obj((["b"], 0), (["a"], 1))]), FormatError, None,
     ["$.objects[0].placements[0].p", "0 is less than or equal to the minimum of 0"]),
    ("json-cost-text", ".json", js(costs={"type": "edges", "edges": [["a", "b", "far"]]}),
     FormatError, None, ["$.costs.edges[0][2]", "'far' is not of type 'number'"]),
    ("json-node-number", ".json", js(nodes=[3, "b"]), FormatError, None,
     ["$.nodes[0]", "3 is not of type 'string', 'object'"]),
    ("json-prob-not-fraction", ".json", js(objects=[obj((["b"], "1/2x"))]), FormatError, None,
     ["$.objects[0].placements[0].p", "'1/2x' does not match"]),
    ("json-no-start", ".json", js(start=None), FormatError, None,
     ["$: schema violation", "'start' is a required property"]),
    ("json-empty-nodes", ".json", js(nodes=[]), FormatError, None,
     ["$.nodes", "should be non-empty"]),
    ("json-no-objects", ".json", js(objects=[]), FormatError, None,
     ["$.objects", "should be non-empty"]),
    ("json-no-placement", ".json", js(objects=[{"name": "m", "placements": []}]), FormatError,
     None, ["$.objects[0].placements", "should be non-empty"]),
    ("json-unknown-key", ".json", js(arangements=[]), FormatError, None,
     ["'arangements' was unexpected"]),
    ("json-nodes-not-list", ".json", js(nodes="ab"), FormatError, None,
     ["$.nodes", "'ab' is not of type 'array'"]),
    ("json-top-level-list", ".json", "[]", FormatError, None, ["[] is not of type 'object'"]),
    ("json-unknown-cost-type", ".json", js(costs={"type": "manhattan"}), FormatError, None,
     ["$.costs.type", "'manhattan' is not one of"]),
    # ------------------------------------------------------------------ JSON: values
    ("json-cost-negative", ".json", js(costs={"type": "matrix", "matrix": [[0, -1], [1, 0]]}),
     InstanceError, None, ["costs.matrix[0][1]", "cost -1 is negative"]),
    ("json-cost-negative-edge", ".json", js(costs={"type": "edges", "edges": [["a", "b", -2]]}),
     InstanceError, None, ["costs.edges[0]", "cost -2 is negative"]),
    ("json-matrix-diagonal", ".json", js(costs={"type": "matrix", "matrix": [[0, 1], [1, 5]]}),
     InstanceError, None, ["costs.matrix[1][1]", "cost from a node to itself must be 0, got 5"]),
    # NaN and Infinity are not JSON (Python's json reads them): refused at their line
    ("json-cost-nan", ".json", js(costs={"type": "matrix", "matrix": [[0, float("nan")],
                                                                      [1, 0]]}),
     FormatError, 12, ["invalid JSON: NaN is not a JSON number"]),
    ("json-cost-inf", ".json", js(costs={"type": "edges", "edges": [["a", "b", float("inf")]]}),
     FormatError, 13, ["invalid JSON: Infinity is not a JSON number"]),
    ("json-cost-huge-int", ".json", js(costs={"type": "edges", "edges": [["a", "b", 10**400]]}),
     InstanceError, None, ["costs.edges[0]", "cost ~10^400 is not finite"]),
    ("json-prob-sum", ".json", js(objects=[obj((["b"], 0.5), (["a"], 0.4))]), InstanceError,
     None, ["object 'm'", "probabilities sum to 0.9, expected 1"]),
    ("json-unreachable", ".json",
     js(nodes=["a", "b", "c"], costs={"type": "edges", "edges": [["a", "b", 1]]},
        objects=[obj((["c"], 1))]),
     InstanceError, None, ["'m'", "node 'c' has positive probability but cannot be reached"]),
    ("json-unknown-node", ".json", js(objects=[obj((["zz"], 1))]), InstanceError, None,
     ["object 'm' placement 0", "unknown node 'zz'"]),
    ("json-unknown-start", ".json", js(start="zz"), InstanceError, None,
     ["start", "start node 'zz' is not a node"]),
    ("json-unknown-edge-node", ".json", js(costs={"type": "edges", "edges": [["a", "q", 1]]}),
     InstanceError, None, ["costs.edges[0]", "unknown node 'q'"]),
    ("json-duplicate-node", ".json", js(nodes=["a", "a"]), InstanceError, None,
     ["nodes[1]", "duplicate node name 'a'"]),
    ("json-duplicate-object", ".json", js(objects=[obj((["b"], 1)), obj((["a"], 1))]),
     InstanceError, None, ["objects[1]", "duplicate object name 'm'"]),
    ("json-matrix-size", ".json", js(costs={"type": "matrix", "matrix": [[0, 1]]}),
     InstanceError, None, ["costs.matrix", "expected 2 rows, got 1"]),
    ("json-euclidean-without-coords", ".json", js(costs={"type": "euclidean"}), InstanceError,
     None, ["euclidean costs need 'x' and 'y' on every node"]),
    ("json-euclidean-overflow", ".json",
     js(nodes=[{"name": "a", "x": 1.7e308, "y": 0}, {"name": "b", "x": -1.7e308, "y": 0}],
        costs={"type": "euclidean"}),
     InstanceError, None, ["nodes", "distance between nodes 'a' and 'b' overflows"]),
]


@pytest.mark.parametrize(("suffix", "content", "exc_type", "line", "fragments"),
                         [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_file_gives_a_clear_error(tmp_path, suffix, content, exc_type, line, fragments):
    """Reading the file raises exactly ``exc_type``; the message starts with the file (and
    line) and holds every fragment."""
    path = tmp_path / f"bad{suffix}"
    path.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
    with pytest.raises(InstanceError) as err:
        read(path)
    assert type(err.value) is exc_type
    msg = str(err.value)
    prefix = f"{path}:{line}: " if line is not None else f"{path}: "
    assert msg.startswith(prefix), msg
    assert err.value.path == str(path)
    assert err.value.line == line or (line is None and suffix == ".json")
    for fragment in fragments:
        assert fragment in msg, msg


def test_table_covers_both_formats_and_every_listed_kind():
    """The table holds .dat and JSON cases for the error kinds of issue 2, item 3."""
    ids = [c[0] for c in CASES]
    for kind in ("prob-above-1", "prob-sum", "cost-negative", "cost-nan", "cost-inf",
                 "unreachable", "unknown-node", "duplicate-object", "no-placement", "non-utf8"):
        assert f"dat-{kind}" in ids or any(i.startswith(f"dat-{kind}") for i in ids), kind
        assert any(i.startswith(f"json-{kind}") for i in ids), kind


# ---------------------------------------------------------------------- fuzzing
_TOKENS = ["a", "a*", "b", "b*", "c", "m", "k", "i0", "1", "0.5", "1/2", "3/2", "-1", "nan",
           "!", "[map]", "[distr]", "[arr]", "[start]", "[obj]", "[hunt]", "[x]", "#", "#@name",
           '#@name "n"', "#@costs", "#@nodes", "#@coords", "#@metadata {}", "2", "inf"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.lists(st.sampled_from(_TOKENS), max_size=6), max_size=10))
def test_any_dat_text_gives_an_instance_or_an_instance_error(lines):
    """Property: the .dat reader never fails with anything but InstanceError (no IndexError,
    KeyError ...), and every error names the source."""
    text = "\n".join(" ".join(tok) for tok in lines)
    try:
        loads(text, "fuzz.dat")
    except InstanceError as exc:
        assert str(exc).startswith("fuzz.dat")


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-2, 3) | st.floats(allow_nan=True)
    | st.sampled_from(["a", "b", "matrix", "edges", "euclidean", "1/2", ""]),
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.sampled_from(["nodes", "start", "costs", "objects", "type", "matrix",
                                       "edges", "name", "placements", "p", "x", "y",
                                       "arrangements", "placement"]), inner, max_size=5),
    max_leaves=25,
)


@settings(max_examples=300, deadline=None)
@given(_JSON)
def test_any_json_value_gives_an_instance_or_an_instance_error(value):
    """Property: the JSON reader (schema, then builder) only ever raises InstanceError."""
    try:
        json_loads(json.dumps(value), "fuzz.json")
    except InstanceError as exc:
        assert str(exc).startswith("fuzz.json")


def test_a_near_valid_json_instance_reaches_the_builder():
    """Sanity check of the fuzz strategy's target: the base document is valid."""
    assert json_loads(js(), "ok.json").n_nodes == 2


def _build(**changes: Any) -> Instance:
    """Instance.from_dict on :data:`BASE` with top-level keys replaced."""
    return Instance.from_dict({**json.loads(json.dumps(BASE)), **changes})


@pytest.mark.parametrize(
    ("build", "fragment"),
    [(lambda: Instance.from_matrix([], {"m": {"0": 1.0}}), "the instance has no nodes"),
     (lambda: Instance.from_coords({}, {"m": {"0": 1.0}}), "the instance has no nodes"),
     (lambda: _build(nodes="ab"), "nodes: expected a list of nodes, got 'ab'"),
     (lambda: _build(start=0), "start: start node 0 is not a node"),
     (lambda: _build(objects={"m": 1}), "objects: expected a list of objects, got {'m': 1}"),
     (lambda: _build(objects=[obj((5, 1))]),
      "object 'm' placement 0: expected a list of node names, got 5"),
     (lambda: _build(objects=[obj(([["b"]], 1))]), "object 'm' placement 0: unknown node ['b']"),
     (lambda: _build(costs={"type": "edges", "edges": [[["a"], "b", 1]]}),
      "costs.edges[0]: unknown node ['a']"),
     (lambda: _build(arrangements=[{"name": "x", "placement": {"m": 5}}]),
      "arrangements[0] 'x': expected a list of node names, got 5"),
     (lambda: _build(metadata=5), "metadata: expected an object, got 5")],
    ids=["matrix-empty", "coords-empty", "nodes-string", "start-number", "objects-mapping",
         "placement-nodes-number", "placement-node-list", "edge-end-list",
         "arrangement-nodes-number", "metadata-number"],
)
def test_the_python_builders_refuse_bad_values_with_an_instance_error(build, fragment):
    """Values given from Python (no schema in front): InstanceError naming what is wrong."""
    with pytest.raises(InstanceError) as err:
        build()
    assert fragment in str(err.value)


@pytest.mark.parametrize(("total", "text"), [
    (0.8999999999999999, "0.9"), (0.9, "0.9"), (1 / 3 + 1 / 3, "0.666666666667"),
    (0.99999999999, "0.99999999999"), (1 + 2e-9, "1.000000002"),
    (0.9999999999999, "0.9999999999999"),  # 12 digits would say 1: 13 are shown
    (1.0, "1"),
])
def test_a_probability_sum_is_printed_readably_and_never_as_1_unless_it_is(total, text):
    from sh_opt._build import readable_sum

    assert readable_sum(total) == text
    assert (float(text) == 1.0) == (total == 1.0)
