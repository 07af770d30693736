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

DATA = Path(__file__).parents[1] / "data" / "tpp"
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


# ---------------------------------------------------------------------- nothing silently wrong
def _prefixes_refused_or_equal(text: str, tmp_path, starts) -> int:
    """Every prefix of ``text`` (cut at the offsets ``starts``) is refused, or (only once the
    EOF line is whole) read into the intact instance; returns how many were refused."""
    whole = sh_opt.tpp.reader.loads(text, "x.tpp")
    eof_end = text.rindex("EOF") + 3
    refused = 0
    for cut in starts:
        try:
            got = sh_opt.tpp.reader.loads(text[:cut], "x.tpp")
        except FormatError:
            refused += 1
            assert cut < eof_end, cut
            continue
        assert cut >= eof_end and got == whole, cut
    return refused


def test_every_truncation_of_a_file_is_refused(tmp_path):
    """tiny.tpp cut at every byte: refused at every cut before the end of its EOF line."""
    text = (DATA / "tiny_cap.tpp").read_text()
    refused = _prefixes_refused_or_equal(text, tmp_path, range(len(text) + 1))
    assert refused == text.rindex("EOF") + 3


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_capeuclideo_cut_inside_its_last_number_is_refused(tmp_path):
    """The case of issue 8: CapEuclideo.50.50.1.1 cut inside its last number (EOF line gone)
    was read with a smaller last quantity and solved at another optimum; now it is refused,
    naming the last line, and so is every cut in the last 300 bytes."""
    text = (SHARED / "CapEuclideo.50.50.1.1.tpp").read_text()
    body = text[: text.rindex("EOF")].rstrip()
    last = body.split()[-1]
    assert len(last) >= 2  # a number with digits to lose
    cut = tmp_path / "cut.tpp"
    cut.write_text(body[:-1] + "\n")
    with pytest.raises(FormatError, match=r"cut.tpp:\d+: the file ends without its EOF line"):
        read_tpp(cut)
    _prefixes_refused_or_equal(text, tmp_path, range(len(text) - 300, len(text) + 1))


def test_text_after_eof_is_refused(tmp_path):
    """A second file pasted after EOF would be ignored silently: refused with its line."""
    p = tmp_path / "two.tpp"
    p.write_text((DATA / "tiny.tpp").read_text() + "NAME : another\n")
    with pytest.raises(FormatError, match=r"two.tpp:22: text after EOF: 'NAME : another'"):
        read_tpp(p)


def _tiny_with(old: str, new: str, tmp_path, name="t.tpp"):
    p = tmp_path / name
    text = (DATA / "tiny.tpp").read_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize(("old", "new", "line", "fragment"), [
    ("2 1  1 10 1", "2 1  1 10 " + "1" + "0" * 30, 18,
     "market 2 quantity of product 1 must be at most 9007199254740992 (2^53"),
    ("2 1\n", "2 " + "9" * 400 + "\n", 15, "demand of product 2 must be at most 9007199254740992"),
    ("2 1  1 10 1", "2 1  1 10 99999999999999999999999999999999999999999999", 18,
     "(44 characters)"),
])
def test_integers_beyond_what_the_solver_represents_are_refused_at_their_line(
        tmp_path, old, new, line, fragment):
    """10^30 is a FormatError at its line (it was an OverflowError), not a wrapped value."""
    with pytest.raises(FormatError) as info:
        read_tpp(_tiny_with(old, new, tmp_path))
    assert info.value.line == line and fragment in str(info.value)


def test_two_quantities_of_2_to_the_62_do_not_wrap_to_a_negative_supply(tmp_path):
    """2^62 + 2^62 = 2^63 wraps in int64: refused in the file (each above 2^53) and in code
    (the sum is checked in floats before any int64 sum)."""
    q = str(2**62)
    p = _tiny_with("2 1  1 10 1\n3 2  1 2 1", f"2 1  1 10 {q}\n3 2  1 2 {q}", tmp_path)
    with pytest.raises(FormatError, match="must be at most 9007199254740992"):
        read_tpp(p)
    t = read_tpp(DATA / "tiny.tpp")
    quantity = t.quantity.copy()
    quantity[1, 0] = quantity[2, 0] = 2**52 + 1  # each fine, the sum 2^53 + 2 is not
    with pytest.raises(InstanceError, match=r"product 1: the total supply 9007199254740994 "
                                            r"exceeds 9007199254740992"):
        TPPInstance("x", t.coords, 0, t.price, quantity, t.demand)
    quantity[1, 0] = quantity[2, 0] = 2**62
    with pytest.raises(InstanceError, match="quantity 4611686018427387904 exceeds"):
        TPPInstance("x", t.coords, 0, t.price, quantity, t.demand)


def test_a_dimension_of_a_billion_is_refused_at_once(tmp_path):
    """DIMENSION 10^9 (a MemoryError before) is refused at its line before any allocation."""
    import time

    p = _tiny_with("DIMENSION : 4", "DIMENSION : 1000000000", tmp_path)
    t0 = time.perf_counter()
    with pytest.raises(FormatError, match=r"t.tpp:4: DIMENSION must be at most 5000 \(the most "
                                          "nodes an instance may have"):
        read_tpp(p)
    assert time.perf_counter() - t0 < 1.0
    p = _tiny_with("DEMAND_SECTION :\n2\n", "DEMAND_SECTION :\n100000000\n", tmp_path, "k.tpp")
    with pytest.raises(FormatError, match=r"k.tpp:13: file ends early: expected 100000000 "):
        read_tpp(p)


def test_prices_and_distances_whose_sums_could_overflow_are_refused(tmp_path):
    """A price of 1e301 (purchase sums could overflow) or a coordinate of 1e200 (a distance
    beyond the float range) is refused naming the product or the nodes."""
    with pytest.raises(InstanceError, match=r"product 1: prices up to 1e\+301"):
        read_tpp(_tiny_with("2 1  1 10 1", "2 1  1 1e301 1", tmp_path))
    with pytest.raises(InstanceError, match=r"nodes 1 and 4: their distance overflows"):
        read_tpp(_tiny_with("4 0 7", "4 0 1e200", tmp_path, "c.tpp"))


def test_tpp_instance_copies_its_arrays_and_they_cannot_be_made_writable():
    """The constructor copies (the caller's array stays writable and editing it changes
    nothing) and exposes arrays whose memory numpy refuses to make writable."""
    t = read_tpp(DATA / "tiny.tpp")
    price = t.price.copy()
    mine = TPPInstance("x", t.coords.copy(), 0, price, t.quantity.copy(), t.demand.copy())
    price[1, 0] = 0.0
    assert price.flags.writeable and mine.price[1, 0] == 10.0
    for arr in (mine.coords, mine.price, mine.quantity, mine.demand, mine.dist):
        with pytest.raises(ValueError, match="cannot set WRITEABLE flag"):
            arr.setflags(write=True)
    with pytest.raises(TypeError):
        mine.metadata["source"] = "elsewhere"


def test_read_tpp_records_the_sha256_of_the_file():
    import hashlib

    t = read_tpp(DATA / "tiny.tpp")
    assert t.metadata["sha256"] == hashlib.sha256((DATA / "tiny.tpp").read_bytes()).hexdigest()
