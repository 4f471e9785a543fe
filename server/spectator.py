"""The experimenter's view of one game: live (the room's current state, else the last stored step) and the replay."""

from __future__ import annotations

import math
from typing import Any

from overcooked.layouts import parse_layout
from overcooked.measures import replay as replay_measures
from overcooked.measures import seat_rows
from overcooked.rules import RulesConfig
from overcooked.snapshot import to_snapshot
from overcooked.state import reset
from server import crud
from server.errors import NotFound
from server.game_loop import GameRoom
from server.models import GameStatus
from server.rooms import describe
from server.schemas import EventOut, Frame, LayoutOut, LiveGame, Replay, SeatLiveness, SeatMeasures
from server.study_flow import StudyFlow


def live(flow: StudyFlow, game_id: int, room: GameRoom | None) -> LiveGame:
    """The game as it is now: the live room's (with seat liveness), else the last stored step."""
    with flow.sessions() as db:
        game = crud.get_game(db=db, game_id=game_id)
        if game is None:
            raise NotFound(f"no game {game_id}")
        seat_kinds = [s.kind for s in game.seats]
        if room is not None:
            snapshot, t, score = room.history.snapshots[-1], room.t, room.score
            is_running = game.status == GameStatus.RUNNING and not room.is_over
            waiting, paused = (room.people_awaited(), room.paused) if is_running else ([], False)
            thinking, open_s = (room.agents_awaited(), room.step_open_s()) if is_running else ([], None)
        else:
            steps = crud.steps_of(db=db, game_id=game_id)
            snapshot = steps[-1].snapshot if steps else initial_snapshot(game.grid, game.layout, game.rules)
            t, score, waiting, paused = len(steps), game.score, [], False
            thinking, open_s = [], None
        seats = [SeatLiveness(**seat) for seat in describe(room)["seats"]] if room is not None else []
        points = (room.deliveries if room is not None else game.deliveries) * RulesConfig(**game.rules).delivery_reward
        return LiveGame(game_id=game_id, layout=LayoutOut(name=game.layout, grid=game.grid), seat_kinds=seat_kinds,
                        horizon=game.rules["horizon"], t=t, score=score, points=points, snapshot=snapshot,
                        waiting_for=waiting, agents_waiting=thinking, step_open_s=open_s, paused=paused,
                        status=game.status, seats=seats)


def replay(flow: StudyFlow, game_id: int) -> Replay:
    """Every state of a game from the start, the joint action and its sources that led to each, and the events.

    Frame `t` is the state before step `t`; its `actions` and `sources` are those of step `t - 1` (None for the
    first frame); `points` are what participants saw (deliveries x the delivery reward), `score` adds shaping.
    An event's `t` is the step that was open when it happened, so it belongs to frame `t`.
    """
    with flow.sessions() as db:
        game = crud.get_game(db=db, game_id=game_id)
        if game is None:
            raise NotFound(f"no game {game_id}")
        reward = RulesConfig(**game.rules).delivery_reward
        frames = [Frame(t=0, snapshot=initial_snapshot(game.grid, game.layout, game.rules), score=0, points=0,
                        actions=None, sources=None)]
        frames += [Frame(t=s.t + 1, snapshot=s.snapshot, score=s.score, points=s.deliveries * reward,
                         actions=s.actions, sources=s.sources) for s in crud.steps_of(db=db, game_id=game_id)]
        events = [EventOut(t=e.t, kind=e.kind, seat=e.seat, detail=e.detail, at=e.at.isoformat())
                  for e in crud.events_of(db=db, game_id=game_id)]
        return Replay(game_id=game_id, layout=LayoutOut(name=game.layout, grid=game.grid),
                      seat_kinds=[s.kind for s in game.seats], agents=[s.agent_spec for s in game.seats],
                      horizon=game.rules["horizon"], status=game.status, score=game.score, frames=frames,
                      events=events, measures=seat_measures(game.grid, game.layout, game.rules,
                                                            [f.actions for f in frames[1:] if f.actions]))


def seat_measures(grid: list[str], name: str, rules: dict[str, Any], actions: list[list[int]]) -> list[SeatMeasures]:
    """Each seat's measures of a stored game, replayed from its grid, rules and actions."""
    rows = seat_rows(replay_measures(parse_layout(grid, name=name), actions, RulesConfig(**rules)))
    return [SeatMeasures(seat=seat, chain=int(row["chain"]), share=None if math.isnan(row["share"]) else row["share"],
                         served=int(row["served"]), hand_offs_given=int(row["hand_offs_given"]),
                         hand_offs_received=int(row["hand_offs_received"]), idle=row["idle"],
                         noop_interacts=int(row["noop_interacts"])) for seat, row in enumerate(rows)]


def initial_snapshot(grid: list[str], name: str, rules: dict[str, Any]) -> dict[str, Any]:
    """The snapshot of a stored game before its first step."""
    layout = parse_layout(grid, name=name)
    return to_snapshot(layout, reset(layout, 1), RulesConfig(**rules))
