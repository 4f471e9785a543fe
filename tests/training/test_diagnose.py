"""`training.evaluation.diagnose`: per-seat sub-task counts replayed from real games."""

from __future__ import annotations

import numpy as np

from agents.match import play_game
from agents.specs import load_agent
from overcooked.enums import Action
from overcooked.layouts import get_layout
from overcooked.rules import RulesConfig
from training.evaluation import diagnose


class Idle:
    def reset(self, *, layout, seat, n_agents, seed, rules) -> None:
        pass

    def act(self, history) -> int:
        return int(Action.STAY)


def test_counts_agree_with_the_game_and_name_the_seat_that_did_nothing():
    layout, rules = get_layout("cramped_room"), RulesConfig()
    result = play_game(layout, [load_agent("greedy"), Idle()], rules=rules, seed=3)
    counts = diagnose.seat_counts(layout, result, rules)
    column = {name: k for k, name in enumerate(diagnose.COLUMNS)}
    assert counts[:, column["served"]].sum() * rules.delivery_reward == sum(result.sparse_by_seat) > 0
    assert counts[0, column["potted"]] >= 3 * counts[0, column["served"]]
    assert np.all(counts[1, :-1] == 0) and counts[1, -1] == rules.horizon  # the idle seat: nothing, still throughout
    assert counts[0, -1] < counts[1, -1]


def test_the_table_lists_the_partner_team_and_each_seat(capsys):
    config = diagnose.DiagnoseConfig(layout="forced_coordination", methods=("mep",), episodes=1)
    assert diagnose.main(config) == 0
    out = capsys.readouterr().out
    assert "| partner team | all |" in out and "| mep | seat 1 |" in out and "| mep | self-play |" in out
    assert diagnose.main(diagnose.DiagnoseConfig(layout="nowhere")) == 2


def test_a_pools_teams_are_diagnosed_seat_by_seat(tmp_path, capsys):
    """--pool NAME=RUN: each team's own actors at every seat; a team whose seat-1 actor only stays shows it."""
    import json

    import torch

    from agents.networks import StackedMLP
    from overcooked.observe import vector_size

    layout = get_layout("forced_coordination")
    actors = StackedMLP(2 * layout.n_agents, [vector_size(layout), 6])  # teams 0 and 1, seats 0 and 1
    with torch.no_grad():
        actors.weights[0].zero_()
        actors.biases[0].zero_()
        actors.biases[0][1, 0, int(Action.STAY)] = 50.0  # team 0's seat-1 actor never moves
    run = tmp_path / "pool"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"config": {"layout": layout.name, "teams": 2, "seed": 0}}))
    torch.save({"actors": actors.state_dict()}, run / "checkpoint.pt")
    config = diagnose.DiagnoseConfig(layout=layout.name, partner="random", methods=(), episodes=1,
                                     pool=(f"toy={run}",))
    rows = {(who, seats): counts for who, seats, _, counts in diagnose.diagnose(config)}
    assert {who for who, _ in rows} == {"partner team", "toy-team0", "toy-team1"}
    assert rows["toy-team0", "seat 1"][1, -1] == RulesConfig().horizon  # still on every step, at its own seat
    assert rows["toy-team0", "self-play"][1, -1] == RulesConfig().horizon
    assert rows["toy-team1", "seat 1"][1, -1] < RulesConfig().horizon  # uniform actors move
    assert rows["toy-team0", "seat 0"][0, -1] < RulesConfig().horizon
    for bad in (f"toy{run}", f"toy={tmp_path / 'missing'}"):
        assert diagnose.main(diagnose.DiagnoseConfig(layout=layout.name, methods=(), pool=(bad,))) == 2
    assert "--pool" in capsys.readouterr().err
    assert diagnose.main(diagnose.DiagnoseConfig(layout="cramped_room", methods=(), pool=(f"toy={run}",))) == 2
    assert "not cramped_room" in capsys.readouterr().err


class Script:
    """Plays its actions, then presses INTERACT for the rest of the game."""

    def __init__(self, actions: list[Action]) -> None:
        self.actions = actions

    def reset(self, *, layout, seat, n_agents, seed, rules) -> None:
        pass

    def act(self, history) -> int:
        t = len(history.actions)
        return int(self.actions[t] if t < len(self.actions) else Action.INTERACT)


def test_stalls_name_where_a_seat_presses_interact_in_vain_and_what_blocks_it():
    """Seat 1 puts an onion on the counter north of it, fetches another, and presses INTERACT at the full counter."""
    layout, rules = get_layout("cramped_room"), RulesConfig()
    e, n, i = Action.EAST, Action.NORTH, Action.INTERACT
    result = play_game(layout, [Idle(), Script([e, i, n, i, e, i, n])], rules=rules, seed=0)
    spots = diagnose.stall_spots(layout, result, 1, rules)
    assert spots == {"at (3, 1) holding an onion, facing the counter (3, 0) with an onion": rules.horizon - 7}
    assert diagnose.stall_spots(layout, result, 0, rules) == {}  # STAY is not an INTERACT
    pot = play_game(layout, [Idle(), Script([Action.WEST, n])], rules=rules, seed=0)  # empty-handed at the pot
    assert diagnose.stall_spots(layout, pot, 1, rules) == {
        "at (2, 1) holding nothing, facing the pot (2, 0) with 0 onions": rules.horizon - 2}


def test_the_stall_table_lists_each_seat_and_refuses_a_negative_count(capsys):
    config = diagnose.DiagnoseConfig(layout="forced_coordination", methods=("mep",), episodes=1, stalls=2)
    assert diagnose.main(config) == 0
    out = capsys.readouterr().out
    assert "| policy | seats | no-op INTERACTs | where (per episode) |" in out
    stalls = out.split("no-op INTERACTs")[1]
    assert "| mep | seat 0 |" in stalls and "| mep | seat 1 |" in stalls
    assert diagnose.main(diagnose.DiagnoseConfig(layout="forced_coordination", methods=(), stalls=-1)) == 2
    assert "--stalls -1" in capsys.readouterr().err


def test_any_policy_directory_is_diagnosed_by_name_and_a_bad_one_is_named(tmp_path, capsys):
    zoo_mep = "agents/zoo/forced_coordination/mep"
    config = diagnose.DiagnoseConfig(layout="forced_coordination", methods=(), episodes=1, policy=(f"mine={zoo_mep}",))
    rows = {(who, seats): score for who, seats, score, _ in diagnose.diagnose(config)}
    shipped = diagnose.DiagnoseConfig(layout="forced_coordination", methods=("mep",), episodes=1)
    assert rows == {("partner team" if who == "partner team" else "mine", seats): score
                    for who, seats, score, _ in diagnose.diagnose(shipped)}  # the same policy, the same games
    for bad in ("mine", f"mine={tmp_path}"):
        assert diagnose.main(diagnose.DiagnoseConfig(layout="forced_coordination", methods=(), policy=(bad,))) == 2
        assert "--policy" in capsys.readouterr().err


def test_put_downs_are_counted_by_seat_item_and_cell(capsys):
    """Seat 1 puts one onion on the counter north of it; nothing else is put down."""
    layout, rules = get_layout("cramped_room"), RulesConfig()
    e, n, i = Action.EAST, Action.NORTH, Action.INTERACT
    result = play_game(layout, [Idle(), Script([e, i, n, i, e, i, n])], rules=rules, seed=0)
    assert diagnose.put_spots(layout, result, rules) == {(1, "onion on (3, 0)"): 1}
    config = diagnose.DiagnoseConfig(layout="forced_coordination", methods=("mep",), episodes=1, puts=True)
    assert diagnose.main(config) == 0
    puts = capsys.readouterr().out.split("Items put down")[1]
    assert "| partner team | all |" in puts and "| mep | seat 1 |" in puts
    assert "onion on (2, 1)" in puts or "onion on (2, 2)" in puts or "onion on (2, 3)" in puts  # the middle counter
