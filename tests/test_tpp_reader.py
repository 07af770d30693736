"""TPPLIB reader: the hand-made files, header variants, distance rules and a bad-file table."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import sh_opt
from sh_opt.errors import FormatError, InstanceError
from sh_opt.tpp import TPPInstance, distance_matrix, read_tpp

DATA = Path(__file__).parent / "data" / "tpp"
from _paths import TPPLIB as SHARED  # noqa: E402


def test_tiny_file_is_read_into_arrays():
    """Coordinates, demands and offers of tiny.tpp land at the right (node, product) cells."""
    t = read_tpp(DATA / "tiny.tpp")
    assert t.name == "tiny" and t.n_nodes == 4 and t.n_products == 2 and t.depot == 0
    assert t.coords.tolist() == [[0, 0], [3, 4], [6, 0], [0, 7]]
    assert t.demand.tolist() == [1, 1]
    assert t.offers() == [(1, 0, 10.0, 1), (2, 0, 2.0, 1), (2, 1, 3.0, 1), (3, 1, 1.0, 1)]
    assert not t.capacitated
    assert t.dist.tolist() == [[0, 5, 6, 7], [5, 0, 5, 4], [6, 5, 0, 9], [7, 4, 9, 0]]


def test_header_spacing_and_empty_values_are_accepted():
    """'KEY:value', 'KEY :value', an empty COMMENT and a bare section name all parse."""
    t = read_tpp(DATA / "tiny_cap.tpp")
    assert t.name == "tiny_cap" and t.metadata["header"]["COMMENT"] == ""
    assert t.demand.tolist() == [3, 1] and t.capacitated


def test_sh_opt_read_returns_the_default_hunt_and_read_tpp_the_tpp():
    """sh_opt.read("X.tpp") gives what the README says: the default conversion into a hunt;
    the TPP itself comes from the explicit read_tpp (or formats.read_raw)."""
    hunt = sh_opt.read(DATA / "tiny.tpp")
    t = read_tpp(DATA / "tiny.tpp")
    assert isinstance(hunt, sh_opt.Instance) and isinstance(t, TPPInstance)
    assert hunt == sh_opt.tpp.to_hunt(t)
    assert sh_opt.formats.read_raw(DATA / "tiny.tpp") == t
    assert sh_opt.read(DATA / "tiny.tpp", fmt="tpplib") == hunt


def test_distance_rules_floor_nint_and_exact():
    """(0,0)-(1,1.6): sqrt(3.56) = 1.887: floor 1, nint 2, exact 1.887."""
    xy = np.array([[0.0, 0.0], [1.0, 1.6]])
    assert distance_matrix(xy, "floor")[0, 1] == 1
    assert distance_matrix(xy, "nint")[0, 1] == 2
    assert distance_matrix(xy, "euclidean")[0, 1] == pytest.approx(math.sqrt(3.56))
    with pytest.raises(InstanceError, match="unknown distance rule 'manhattan'"):
        distance_matrix(xy, "manhattan")


def test_purchase_cost_buys_cheapest_first_up_to_the_demand():
    """tiny_cap: markets 2 and 4 buy 2 units at 1 and 1 at 2 of product 1, product 2 at 0."""
    t = read_tpp(DATA / "tiny_cap.tpp")
    assert t.purchase_cost([1, 3]) == 4.0
    assert t.purchase_cost([1, 2]) == 2 * 1 + 1 * 5 + 4
    with pytest.raises(InstanceError, match="product 1: the visited markets leave 1 of demand 3"):
        t.purchase_cost([1])


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_class4_demands_follow_the_lambda_formula():
    """CapEuclideo.50.50.5.1: d_k = ceil((1 - 0.5) * sum_i q_ik) for every product."""
    t = read_tpp(SHARED / "CapEuclideo.50.50.5.1.tpp")
    expect = [math.ceil((1 - 0.5) * int(t.quantity[:, k].sum())) for k in range(t.n_products)]
    assert t.demand.tolist() == expect


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_truncation_breaks_the_triangle_inequality_on_a_tenth_of_pairs():
    """EEuclideo.50.50.1 under floor: 122 of 1225 pairs have a shorter two-leg detour."""
    d = read_tpp(SHARED / "EEuclideo.50.50.1.tpp").dist
    n = len(d)
    viol = sum(np.any(d[a] + d[:, b] < d[a, b]) for a in range(n) for b in range(a + 1, n))
    assert viol == 122


BAD = [
    ("bad_dimension.tpp", 4, "DIMENSION must be an integer, got 'four'"),
    ("bad_no_dimension.tpp", None, "the header has no DIMENSION"),
    ("bad_coord_tokens.tpp", 10, "expected 'id x y' (3 values), got 2"),
    ("bad_coord_value.tpp", 11, "node 4 y must be a number, got 'seven'"),
    ("bad_coord_duplicate.tpp", 11, "node 3 is given twice"),
    ("bad_demand_value.tpp", 15, "demand of product 2 must be an integer, got 'x'"),
    ("bad_stray_line.tpp", 16, "expected a section or EOF, got '9 9'"),
    ("bad_offer_tokens.tpp", 19, "market 3 announces 2 offers, so 8 values are expected, got 7"),
    ("bad_offer_product.tpp", 19, "market 3: product id 5 exceeds the product count 2"),
    ("bad_offer_quantity.tpp", 19, "market 3 quantity of product 2 must be >= 1, got 0"),
    ("bad_offer_price.tpp", 19, "market 3: price of product 2 is negative: -3"),
    ("bad_offer_twice.tpp", 19, "market 3 offers product 1 twice"),
    ("bad_depot_offers.tpp", 17, "node 1 is the depot and must offer nothing"),
    ("bad_offer_missing_line.tpp", 20, "OFFER_SECTION has fewer than DIMENSION = 4 lines"),
    ("bad_no_offer_section.tpp", None, "the file has no OFFER_SECTION"),
    ("bad_type.tpp", 2, "TYPE is 'TSP', expected 'TPP'"),
    ("bad_edge_weight_type.tpp", 5, "EDGE_WEIGHT_TYPE 'EXPLICIT' is not supported"),
    ("bad_unsupplied.tpp", None, "product 1: demand 1 exceeds the total supply 0"),
    ("bad_header_line.tpp", 4, "expected a header line 'KEY : value' or a section"),
    ("bad_header_colon.tpp", 3, "expected a header line 'KEY : value' or a section"),
]


@pytest.mark.parametrize(("name", "line", "message"), BAD, ids=[b[0] for b in BAD])
def test_malformed_file_reports_file_line_and_value(name, line, message):
    """Every malformed file raises an InstanceError naming the file, the line and the value."""
    with pytest.raises(InstanceError) as info:
        read_tpp(DATA / name)
    err = info.value
    assert message in str(err)
    assert err.path is not None and err.path.endswith(name)
    assert err.line == line
    if line is not None:
        assert isinstance(err, FormatError) and f"{name}:{line}: " in str(err)


def test_invalid_utf8_is_reported_with_its_line(tmp_path):
    """A stray Latin-1 byte in the header is a FormatError on line 3."""
    p = tmp_path / "latin1.tpp"
    p.write_bytes((DATA / "tiny.tpp").read_bytes().replace(b"hand-made", b"hand\xe9made"))
    with pytest.raises(FormatError, match="latin1.tpp:3: byte 0xe9"):
        read_tpp(p)


def test_header_key_glued_to_its_value_is_read_and_located(tmp_path):
    """'DIMENSION:4' (no blank) parses; 'DIMENSION:four' is reported on its own line 4."""
    text = (DATA / "tiny.tpp").read_text()
    ok = tmp_path / "glued.tpp"
    ok.write_text(text.replace("DIMENSION : 4", "DIMENSION:4"))
    assert read_tpp(ok).n_nodes == 4
    bad = tmp_path / "glued_bad.tpp"
    bad.write_text(text.replace("DIMENSION : 4", "DIMENSION:four"))
    with pytest.raises(FormatError, match="glued_bad.tpp:4: DIMENSION must be an integer"):
        read_tpp(bad)


def test_truncated_file_names_its_last_line(tmp_path):
    """A file cut after the demand count ends early at its line 13, where it stops."""
    cut = tmp_path / "cut.tpp"
    cut.write_text("\n".join((DATA / "tiny.tpp").read_text().splitlines()[:13]) + "\n\n")
    with pytest.raises(FormatError, match="cut.tpp:13: file ends early: expected 2 lines"):
        read_tpp(cut)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"price": (1, 0, math.nan)}, "node 2, product 1: the offered price nan is not finite"),
        ({"price": (2, 1, math.inf)}, "node 3, product 2: the offered price inf is not finite"),
        ({"quantity": (3, 1, -1)}, "node 4, product 2: quantity -1 is negative"),
        ({"coords": (2, 0, math.nan)}, "node 3: coordinates [nan, 0.0] are not finite"),
        ({"coords": (3, 1, 1e200)}, "nodes 1 and 4: their distance overflows"),
    ],
)
def test_instance_built_in_code_rejects_non_finite_offers_and_coordinates(change, message):
    """A TPPInstance made from arrays (not read) names the node, product and value at fault."""
    t = read_tpp(DATA / "tiny.tpp")
    arrays = {"price": t.price.copy(), "quantity": t.quantity.copy(), "coords": t.coords.copy()}
    (key, (i, j, v)), = change.items()
    arrays[key][i, j] = v
    with pytest.raises(InstanceError, match=re.escape(message)):
        TPPInstance("x", arrays["coords"], 0, arrays["price"], arrays["quantity"], t.demand.copy())


@pytest.mark.parametrize(
    ("dropped", "line", "message"),
    [
        ("4 0 7", 11, "NODE_COORD_SECTION has fewer than DIMENSION = 4 lines"),
        ("2 1", 15, "DEMAND_SECTION has fewer than the announced 2 lines"),
    ],
)
def test_short_section_is_reported_where_the_next_section_starts(tmp_path, dropped, line,
                                                                 message):
    """tiny.tpp without one coordinate (demand) line: the next section's line is named."""
    lines = (DATA / "tiny.tpp").read_text().splitlines()
    short = tmp_path / "short.tpp"
    short.write_text("\n".join(x for x in lines if x != dropped) + "\n")
    with pytest.raises(FormatError, match=re.escape(f"short.tpp:{line}: {message}")):
        read_tpp(short)
