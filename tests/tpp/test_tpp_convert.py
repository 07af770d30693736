"""Conversion of TPP instances into hunts: the rules by hand, provenance and rebuild, CLI."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

import sh_opt
from sh_opt.cli import main
from sh_opt.errors import InstanceError
from sh_opt.tpp import market_probabilities, read_tpp, rebuild, to_hunt

DATA = Path(__file__).parents[1] / "data" / "tpp"
from _paths import TPPLIB as SHARED  # noqa: E402


def _probs(hunt, obj):
    o = hunt.objects[hunt.object_index[obj]]
    return {hunt.nodes[p.nodes[0]]: p.prob for p in o.placements}


def test_uniform_rule_gives_equal_probabilities_and_keeps_the_map():
    """tiny: p1 at markets 3 and 2 (cheapest first), 1/2 each; costs = the floor matrix."""
    t = read_tpp(DATA / "tiny.tpp")
    h = to_hunt(t, "uniform", markets=None)
    assert [o.name for o in h.objects] == ["p1", "p2"]
    assert _probs(h, "p1") == {"3": 0.5, "2": 0.5}
    assert h.nodes[h.start] == "1" and h.cost_kind == "matrix"
    assert np.array_equal(h.direct, t.dist)


def test_inverse_price_rule_by_hand():
    """p1 prices 2 (market 3) and 10 (market 2): weights 1/3 and 1/11 -> 11/14 and 3/14."""
    h = to_hunt(read_tpp(DATA / "tiny.tpp"), "inverse-price", markets=None)
    p = _probs(h, "p1")
    assert p["3"] == pytest.approx(11 / 14) and p["2"] == pytest.approx(3 / 14)


def test_softmax_rule_by_hand_and_its_temperature():
    """beta = 1: p1 at market 3 has 1 / (1 + e^-8); beta = 0 is uniform."""
    t = read_tpp(DATA / "tiny.tpp")
    assert _probs(to_hunt(t, "softmax", beta=1.0), "p1")["3"] == pytest.approx(
        1 / (1 + math.exp(-8))
    )
    assert _probs(to_hunt(t, "softmax", beta=0.0), "p1") == {"3": 0.5, "2": 0.5}


def test_quantity_rule_after_price_order():
    """tiny_cap p1: markets 2 (q 2), 4 (q 1), 3 (q 3) -> 2/6, 1/6, 3/6."""
    h = to_hunt(read_tpp(DATA / "tiny_cap.tpp"), "quantity", markets=None)
    p = _probs(h, "p1")
    assert p == pytest.approx({"2": 2 / 6, "4": 1 / 6, "3": 3 / 6})


def test_keeping_the_cheapest_markets_truncates_the_support():
    """markets = 1 keeps only the cheapest offer: one certain placement per object."""
    h = to_hunt(read_tpp(DATA / "tiny.tpp"), "softmax", markets=1)
    assert _probs(h, "p1") == {"3": 1.0} and _probs(h, "p2") == {"4": 1.0}


def test_dirichlet_and_product_sample_are_seeded():
    """Same seed, same hunt; another seed changes the Dirichlet weights."""
    t = read_tpp(DATA / "tiny_cap.tpp")
    a = to_hunt(t, "dirichlet", markets=None, seed=3)
    assert a == to_hunt(t, "dirichlet", markets=None, seed=3)
    assert a != to_hunt(t, "dirichlet", markets=None, seed=4)
    one = to_hunt(t, products=1, seed=11)
    assert one.n_objects == 1 and one == to_hunt(t, products=1, seed=11)


def test_market_probabilities_sum_to_one_for_every_rule():
    """Every rule returns a distribution over the given offers."""
    rng = np.random.default_rng(0)
    pr, q = np.array([0.0, 3.0, 10.0]), np.array([1, 5, 2])
    for rule in ("uniform", "quantity", "inverse-price", "softmax", "dirichlet"):
        p = market_probabilities(pr, q, rule, beta=2.0, rng=rng)
        assert p.shape == (3,) and math.isclose(p.sum(), 1.0) and np.all(p >= 0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rule": "zipf"}, "unknown conversion rule 'zipf'"),
        ({"beta": -1.0}, "beta=-1.0 not understood"),
        ({"markets": 0}, "markets=0 not understood"),
        ({"products": 3}, "products=3 not understood; expected 1..2"),
    ],
)
def test_bad_conversion_parameters_are_named(kwargs, message):
    """Bad parameters raise ValueError naming the parameter and its value."""
    with pytest.raises(ValueError, match=message):
        to_hunt(read_tpp(DATA / "tiny.tpp"), **kwargs)


def test_metadata_records_the_conversion_and_rebuild_gives_an_equal_instance(tmp_path):
    """The rule, parameters, seed and source are stored; rebuilding from them is exact,
    also after a JSON round trip."""
    h = to_hunt(read_tpp(DATA / "tiny_cap.tpp"), "dirichlet", markets=2, products=1, seed=9)
    conv = dict(h.metadata)["conversion"]
    assert conv == {"rule": "dirichlet", "beta": 1.0, "markets": 2, "products": 1, "seed": 9,
                    "distance": "floor"}
    source = dict(h.metadata)["source"]
    assert source["file"] == "tiny_cap.tpp"  # a portable name, no folder of this machine
    assert source["sha256"] == hashlib.sha256((DATA / "tiny_cap.tpp").read_bytes()).hexdigest()
    assert rebuild(h, DATA / "tiny_cap.tpp") == h
    assert rebuild(h, DATA) == h  # a folder holding the recorded name
    sh_opt.write(h, tmp_path / "h.json")
    back = sh_opt.read(tmp_path / "h.json")
    assert back == h and rebuild(back, DATA) == back


def test_rebuild_refuses_a_source_whose_hash_changed(tmp_path):
    """A source file edited since the conversion is named with both hashes."""
    h = to_hunt(read_tpp(DATA / "tiny.tpp"))
    changed = tmp_path / "tiny.tpp"
    changed.write_text((DATA / "tiny.tpp").read_text().replace("4 0 7", "4 0 8"))
    with pytest.raises(InstanceError, match="but the hunt was converted from a file with SHA-256"):
        rebuild(h, changed)


def test_no_shipped_tpplib_file_records_a_machine_path():
    """instances/tpplib: sources are recorded by name and hash; no absolute path anywhere."""
    folder = Path(__file__).parents[2] / "instances" / "tpplib"
    for path in sorted(folder.iterdir()):
        text = path.read_text("utf-8")
        assert "/work/" not in text and "/home/" not in text, path.name
        if path.suffix == ".json":
            src = dict(sh_opt.read(path).metadata)["source"]
            assert "/" not in src["file"] and len(src["sha256"]) == 64, path.name


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_truncated_costs_are_stored_raw_and_closed_by_the_instance():
    """EEuclideo.50.50.1: direct = the floor matrix; cost = its closure, shorter on some pair."""
    t = read_tpp(SHARED / "EEuclideo.50.50.1.tpp")
    h = to_hunt(t)
    assert np.array_equal(h.direct, t.dist)
    assert np.all(h.cost <= h.direct) and np.any(h.cost < h.direct)
    assert h.n_objects == 50 and all(1 <= len(o.placements) <= 3 for o in h.objects)


def test_convert_command_applies_the_tpp_options(tmp_path, capsys):
    """sh-opt convert X.tpp out.json --rule inverse-price --markets 0 writes that hunt."""
    out = tmp_path / "tiny.json"
    rc = main(["convert", str(DATA / "tiny.tpp"), str(out), "--rule", "inverse-price",
               "--markets", "0", "--seed", "2"])
    assert rc == 0
    data = json.loads(out.read_text())
    assert data["metadata"]["conversion"]["rule"] == "inverse-price"
    h = sh_opt.read(out)
    assert _probs(h, "p1")["3"] == pytest.approx(11 / 14)
    assert main(["convert", str(DATA / "bad_offer_tokens.tpp"), str(tmp_path / "x.json")]) == 2
    assert "bad_offer_tokens.tpp:19:" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_shipped_suite_rebuilds_from_its_metadata():
    """Every instances/tpplib/*.json equals the conversion its metadata describes (source
    file looked up by its recorded name in the shared folder, its hash checked)."""
    suite = sorted((Path(__file__).parents[2] / "instances" / "tpplib").glob("*.json"))
    assert len(suite) >= 20
    for path in suite:
        hunt = sh_opt.read(path)
        assert rebuild(hunt, SHARED) == hunt, path.name


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_tpplib_build_check_passes_byte_for_byte():
    """instances/tpplib/build.py --check: every shipped file is what the build writes."""
    import importlib.util

    path = Path(__file__).parents[2] / "instances" / "tpplib" / "build.py"
    spec = importlib.util.spec_from_file_location("tpplib_build", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--src", str(SHARED), "--check"]) == 0
