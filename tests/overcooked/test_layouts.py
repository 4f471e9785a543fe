import pytest

from overcooked.enums import Tile
from overcooked.layouts import LAYOUTS, LayoutError, agent_regions, load_layout_file, parse_layout

KINDS = {Tile.ONION_DISPENSER: "O", Tile.POT: "P", Tile.DISH_DISPENSER: "D", Tile.SERVING: "S"}


def station_kinds(layout, tiles):
    return {KINDS[layout.terrain[y, x]] for x, y in tiles if layout.terrain[y, x] in KINDS}


def test_shipped_names_and_agent_counts():
    expected = {
        2: {"forced_coordination", "asymmetric_advantages", "pipeline", "cramped_room", "coordination_ring",
            "counter_circuit"},
        3: {"forced_coordination_3", "pipeline_3", "asymmetric_advantages_3", "cramped_room_3",
            "coordination_ring_3", "open_room_3"},
        4: {"forced_coordination_4", "pipeline_4", "asymmetric_advantages_4"},
    }
    for n, names in expected.items():
        assert {name for name, layout in LAYOUTS.items() if layout.n_agents == n} == names
    assert all(layout.description for layout in LAYOUTS.values())


@pytest.mark.parametrize("name", ["forced_coordination", "forced_coordination_3", "forced_coordination_4"])
def test_forced_coordination_no_agent_can_finish_a_soup_alone(name):
    layout = LAYOUTS[name]
    for tiles in agent_regions(layout):
        assert station_kinds(layout, tiles) != {"O", "P", "D", "S"}


@pytest.mark.parametrize("name", ["pipeline_3", "pipeline_4"])
def test_pipeline_onions_pass_through_every_agent(name):
    layout = LAYOUTS[name]
    reach = agent_regions(layout)
    onion_seats = [s for s, tiles in enumerate(reach) if "O" in station_kinds(layout, tiles)]
    pot_seats = [s for s, tiles in enumerate(reach) if "P" in station_kinds(layout, tiles)]
    assert len(onion_seats) == 1 and len(pot_seats) == 1 and onion_seats != pot_seats
    # The regions form a chain: each links only to its neighbours through shared counters.
    links = {(a, b) for a in range(len(reach)) for b in range(len(reach)) if a < b and reach[a] & reach[b]}
    assert len(links) == layout.n_agents - 1


@pytest.mark.parametrize("name", ["asymmetric_advantages_3", "asymmetric_advantages_4"])
def test_asymmetric_advantages_access_is_unequal(name):
    layout = LAYOUTS[name]
    kinds = [frozenset(station_kinds(layout, tiles)) for tiles in agent_regions(layout)]
    assert len(set(kinds)) > 1


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        (["XXPXX", "O1 2Q", "XDXSX"], "row 1, column 4: unknown character 'Q'"),
        (["XXPXX", "O1 2T", "XDXSX"], "row 1, column 4: 'T'"),
        (["XXXXX", "O1 2O", "XDXSX"], "no pot"),
        (["XXPXX", "O1 2O", "XDXXX"], "no serving"),
        (["XXPXX", "X1 2X", "XDXSX"], "no onion"),
        (["XXPXX", "O1 2O", "XXXSX"], "no dish"),
        (["XXPXX", "O1 2 ", "XDXSX"], "row 1, column 4: the border"),
        (["XXPXX", "O1 2O", "XDXS"], "row 2 has 4 columns"),
        (["XXPXX", "O1 3O", "XDXSX"], "missing [2]"),
        (["XXPXX", "O1 1O", "XDXSX"], "appears twice"),
        (["XXPXXXX", "O1 XX2X", "XDXSXXX"], "row 1, column 5: start of seat 1 is unreachable"),
        (["XXPXX", "O   O", "XDXSX"], "no start cells"),
    ],
)
def test_bad_layouts_are_refused_with_a_location(rows, message):
    with pytest.raises(LayoutError, match=None) as error:
        parse_layout(rows, name="bad")
    assert message in str(error.value)


def test_layout_file_is_read_without_eval(tmp_path):
    good = tmp_path / "mine.layout"
    good.write_text('{\n "grid": """XXPXX\n            O1 2O\n            XDXSX""",\n "cook_time": 10,\n'
                    ' "rew_shaping_params": None}\n')
    loaded = load_layout_file(good)
    assert loaded.layout.name == "mine" and loaded.layout.grid == ("XXPXX", "O1 2O", "XDXSX")
    assert loaded.params == {"cook_time": 10, "rew_shaping_params": None}
    evil = tmp_path / "evil.layout"
    marker = tmp_path / "pwned"
    evil.write_text(f'{{"grid": __import__("pathlib").Path("{marker}").write_text("x")}}')
    with pytest.raises(LayoutError, match="not a dict literal"):
        load_layout_file(evil)
    assert not marker.exists()


def test_an_unknown_layout_is_a_key_error_whose_message_lists_the_known_ones():
    from overcooked.layouts import get_layout

    with pytest.raises(KeyError) as caught:
        get_layout("kitchen_9")
    # the CLIs print f"error: {error}": the message itself, without the quotes str(KeyError(...)) adds
    assert str(caught.value) == f"unknown layout 'kitchen_9'; known: {', '.join(sorted(LAYOUTS))}"
