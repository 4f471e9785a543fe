"""`training.diagnose`: per-seat sub-task counts replayed from real games."""

from __future__ import annotations

import numpy as np

from agents.match import play_game
from agents.specs import load_agent
from overcooked.enums import Action
from overcooked.layouts import get_layout
from overcooked.rules import RulesConfig
from training import diagnose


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
