"""Place lookup: names first, then runway ends, then ids (id:NNN); importers keep the source's names."""

import dataclasses
import warnings

import numpy as np
import pytest

from taxitest.airport.geojson_file import read_geojson, write_geojson
from taxitest.airport.loading import load_airport
from taxitest.airport.lookup import find_place, nearest_end_nodes, runway_end_node
from taxitest.airport.model import Node, NodeKind, ident_key
from taxitest.errors import InputError, InputWarning
from taxitest.routing import RoutePlanner

from named_sources import NAMED_APT_DAT, NUMERIC_GROUNDNET


@pytest.fixture
def numeric(sources):
    """The groundnet with the gate named "3" (index 0) and the taxi node whose index is 3."""
    with pytest.warns(InputWarning, match="no runway data"):
        return load_airport(str(sources.write("KNUM.groundnet.xml", NUMERIC_GROUNDNET)))


@pytest.fixture
def named(sources):
    """The apt.dat whose 1201 rows name their nodes; node 9 beside runway end 09."""
    return load_airport(str(sources.write("KAPT.apt.dat", NAMED_APT_DAT)))


def quiet(call, *args):
    """The call's result, asserting that it warned about nothing."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", InputWarning)
        return call(*args)


def test_a_stand_keeps_its_numeric_name_and_wins_over_the_node_with_that_id(numeric):
    assert numeric.nodes["0"].name == "3" and numeric.nodes["0"].kind == NodeKind.GATE
    with pytest.warns(InputWarning) as caught:
        assert numeric.find_node("3").id == "0"
    (message,) = [str(w.message) for w in caught]
    assert message == "KNUM: '3' is taken as stand '3' (id 0); for node 'A#3' (id 3) write 'id:3'"
    assert quiet(numeric.find_node, "id:3").id == "3"
    assert quiet(numeric.find_node, "ID: 0").id == "0"
    with pytest.raises(InputError, match="no node has id '99'"):
        numeric.find_node("id:99")


def test_only_names_that_collide_are_disambiguated(numeric):
    assert {numeric.nodes[i].name for i in ("1", "2")} == {"B#1", "B#2"}
    assert not any("#" in n.name for n in numeric.stands() if n.id == "0")
    with pytest.raises(InputError) as info:
        numeric.find_node("b")
    assert str(info.value) == "KNUM: 2 nodes share the name 'b'; write one of 'B#1', 'B#2'"
    assert quiet(numeric.find_node, "B#2").id == "2"


def test_a_bare_id_is_taken_when_nothing_else_matches(numeric):
    assert quiet(numeric.find_node, "7").id == "7"  # no node is named "7" and there is no runway


def test_the_planner_starts_at_the_gate_named_like_another_nodes_id(numeric):
    planner = RoutePlanner(numeric, 5.0, 120.0)
    with pytest.warns(InputWarning, match="write 'id:3'"):
        route = planner.plan("3", "id:7")
    assert route.nodes[0] == "0" and route.names[0] == "3"
    assert route.nodes[:3] == ["0", "8", "4"] and route.nodes[-1] == "7"
    assert quiet(planner.plan, "id:3", "id:7").nodes == ["3", "4", "5", "6", "7"]


def test_apt_dat_node_names_are_kept_where_unique(named):
    names = {i: n.name for i, n in named.nodes.items()}
    assert names["5"] == "Alpha West" and names["6"] == "Alpha East"
    assert names["8"] == "Apron" and names["9"] == "Ramp Alpha"
    # "_start", "_stop", "A_stop" name two nodes each: those nodes are named after their runway/taxiway
    assert (names["0"], names["3"]) == ("RWY 09", "RWY 27")
    assert names["4"].startswith("HS 09/27 A#") and names["1"].startswith("RWY 09/27#")
    assert quiet(named.find_node, "ramp alpha").id == "9"


def test_node_id_9_is_not_runway_end_09(named):
    with pytest.warns(InputWarning) as caught:
        place = find_place(named, "9")
    assert place.node.id == "9" and place.runway_end is None
    assert str(caught[0].message) == "KAPT: '9' is taken as node 'Ramp Alpha' (id 9); for runway end 09 write 'RWY 09'"
    for text in ("09", "RWY 09", "rwy 9", "runway 09"):
        place = quiet(find_place, named, text)
        assert place.runway_end is not None and place.runway_end.ident == "09" and place.node.id == "0"
    assert quiet(find_place, named, "27").node.id == "3"


def test_a_node_named_after_a_runway_end_is_that_end(named):
    place = quiet(find_place, named, "RWY 27")
    assert place.node.id == "3" and place.runway_end.ident == "27"


def test_runway_end_beats_a_bare_id_and_says_so(named):
    assert quiet(find_place, named, "27").runway_end.ident == "27"  # no node has id 27: nothing to say
    with_27 = dataclasses.replace(named, nodes={**named.nodes, "27": Node("27", "", 40.0022, -85.9929)})
    with pytest.warns(InputWarning, match=r"taken as runway end 27 \(node 'RWY 27'\); for node id 27 write 'id:27'"):
        assert find_place(with_27, "27").runway_end.ident == "27"
    assert quiet(find_place, with_27, "id:27").node.id == "27"


def test_unknown_places_say_what_exists(named, numeric):
    with pytest.raises(InputError, match=r"no runway end or node named '28L'; the runway ends are 09, 27"):
        find_place(named, "28L")
    with pytest.raises(InputError, match=r"KNUM: no runway end '28L': this airport has no runway data; import it "
                                         r"with --runways FILE"):
        find_place(numeric, "28L")
    with pytest.raises(InputError, match=r"no node named 'Apronn'; did you mean 'Apron'\?"):
        find_place(named, "Apronn")


def test_names_and_runway_end_nodes_survive_the_geojson_file(named, tmp_path):
    path = tmp_path / "KAPT.geojson"
    write_geojson(named, path)
    again = read_geojson(path)
    assert again.nodes == named.nodes
    assert [(e.ident, e.node) for e in again.runways[0].ends] == [("09", "0"), ("27", "3")]
    assert quiet(again.find_node, "Ramp Alpha").id == "9"


def test_runway_ends_take_their_nearest_node_and_never_share_one():
    xy = {"a": np.array([0.0, 0.0]), "b": np.array([50.0, 0.0]), "c": np.array([400.0, 0.0])}
    ends = [("09", np.array([-10.0, 0.0]), ["a", "b", "c"]), ("27", np.array([20.0, 0.0]), ["a", "b", "c"])]
    # "a" is nearest to both ends; the nearer one (09, 10 m) takes it and 27 takes its next nearest, "b"
    assert nearest_end_nodes(ends, xy) == {"09": "a", "27": "b"}
    assert nearest_end_nodes([("09", np.array([-10.0, 0.0]), [])], xy) == {}


def test_an_airport_without_recorded_end_nodes_resolves_them_by_the_importers_rule(named):
    ends = [dataclasses.replace(e, node=None) for e in named.runways[0].ends]
    runways = [dataclasses.replace(named.runways[0], ends=tuple(ends))]
    renamed = {i: dataclasses.replace(n, name=f"n{i}") for i, n in named.nodes.items()}  # no "RWY 09" names
    bare = dataclasses.replace(named, nodes=renamed, runways=runways)
    assert [runway_end_node(bare, e) for e in ends] == [e.node for e in named.runways[0].ends]  # ("0", "3")


def test_runway_end_identifiers_compare_without_leading_zeros_and_case():
    assert ident_key("05") == ident_key("5") == ident_key(" 5 ") == "5"
    assert ident_key("09l") == "9L" and ident_key("00") == "0"
