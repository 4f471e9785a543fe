"""A complete small study run by bot participants over a real server: every game, answer and phase event stored."""

import asyncio
import csv
import io
import json
import signal
import zipfile

import pytest

from overcooked.rules import RulesConfig
from study.assign import partner_orders
from study.bots import Bot
from study.instruments import INSTRUMENTS
from study.protocol import DEMO_CONFIG, load_config, phases
from tests.server.live import LiveServer

HORIZON = 6


def small_config(tmp_path, **changes):
    text = DEMO_CONFIG.read_text().replace("horizon = 60\npractice_horizon = 60", f"horizon = {HORIZON}\n"
                                           "practice_horizon = 3")
    for old, new in changes.items():
        text = text.replace(old, new)
    path = tmp_path / "small.toml"
    path.write_text(text)
    return path


@pytest.fixture
def study_server(tmp_path):
    config = small_config(tmp_path)
    server = LiveServer(tmp_path / "db.sqlite3", env={"IBTS_STUDY_CONFIG": str(config)}).start()
    yield server, load_config(config)
    server.kill(signal.SIGTERM)


def tables(server, run_id):
    response = server.api("GET", f"/api/admin/runs/{run_id}/export")
    assert response.status_code == 200
    archive = zipfile.ZipFile(io.BytesIO(response.content))
    return {name.removesuffix(".csv"): list(csv.DictReader(io.StringIO(archive.read(name).decode())))
            for name in archive.namelist() if name.endswith(".csv")}


def test_a_complete_small_study_with_bots(study_server):
    server, config = study_server
    run_id = server.api("GET", "/api/admin/runs").json()[0]["id"]
    solo = server.api("POST", f"/api/admin/runs/{run_id}/codes", json={"condition": "1h1a", "n": 2}).json()["codes"]
    pair = server.api("POST", f"/api/admin/runs/{run_id}/codes", json={"condition": "2h1a", "n": 2}).json()["codes"]
    bots = [Bot(server.url, code, seed=i) for i, code in enumerate(solo + pair)]
    bots[2].reload_after = 2  # one teammate reloads mid-block; the game resumes where it was

    async def everyone():
        return await asyncio.gather(*(bot.run(timeout_s=240) for bot in bots))

    finals = asyncio.run(everyone())
    assert [f["status"] for f in finals] == ["complete"] * 4
    assert {f["completion"]["code"] for f in finals} == {config.completion_codes.complete}

    data = tables(server, run_id)
    people = {p["code"]: p for p in data["participant"]}
    teams = {t["id"]: t for t in data["team"]}
    assert len(teams) == 3 and all(t["status"] == "complete" for t in teams.values())
    assert people[pair[0]]["team_id"] == people[pair[1]]["team_id"]
    # balance: the two 1h1a units hold slots 0 and 1 of the seeded cycle
    solo_orders = sorted((int(t["slot"]), tuple(json.loads(t["partner_order"]))) for t in teams.values()
                         if t["condition"] == "1h1a")
    labels = config.partner_labels
    assert solo_orders == [(0, partner_orders(labels, seed=config.seed, condition="1h1a")[0]),
                           (1, partner_orders(labels, seed=config.seed, condition="1h1a")[1])]
    pair_team = next(t for t in teams.values() if t["condition"] == "2h1a")
    assert tuple(json.loads(pair_team["partner_order"])) == partner_orders(labels, seed=config.seed,
                                                                           condition="2h1a")[0]

    # every block game was played to the horizon, humans and the AI in their seats
    games = {g["id"]: g for g in data["game"]}
    steps_per_game = {}
    for step in data["step"]:
        steps_per_game.setdefault(step["game_id"], []).append(step)
    block = [a for a in data["assignment"] if a["block"] != ""]
    assert len(block) == 9 * 3
    for a in block:
        game = games[a["game_id"]]
        assert game["status"] == "finished" and json.loads(game["rules"])["horizon"] == HORIZON
        steps = steps_per_game[a["game_id"]]
        assert [int(s["t"]) for s in steps] == list(range(HORIZON))
        sources = json.loads(steps[0]["sources"])
        assert sources[int(a["ai_seat"])] == "agent" and sources.count("human") == len(sources) - 1
        assert a["agent_spec"] == config.conditions[teams[a["team_id"]]["condition"]].spec(a["partner_label"],
                                                                                          a["layout"])
    practice = [a for a in data["assignment"] if a["block"] == ""]
    assert len(practice) == 4 and all(games[a["game_id"]]["status"] == "finished" for a in practice)
    events = [e for e in data["game_event"] if e["kind"] == "disconnected"]
    assert events, "the reload shows up in the game event log"

    # every answer stored as sent, with instrument version, wording and reverse-keyed scores
    responses = data["questionnaire_response"]
    by_code = {p["id"]: p["code"] for p in data["participant"]}
    for bot in bots:
        mine = {(int(r["phase_index"]), r["item_id"]): r for r in responses if by_code[r["participant_id"]] == bot.code}
        assert set(mine) == set(bot.answers)
        for key, value in bot.answers.items():
            row = mine[key]
            assert row["raw"] == str(value)
            if row["instrument_id"] in INSTRUMENTS:
                instrument = INSTRUMENTS[row["instrument_id"]]
                item = next(i for i in instrument.items if i.id == row["item_id"])
                scale = instrument.scale
                expected = scale.minimum + scale.maximum - value if item.is_reversed else value
                assert float(row["scored"]) == expected and row["instrument_version"] == instrument.version
                assert "{partner}" not in row["wording"]
                if row["block"] != "":
                    assert row["partner_label"] in labels
                if "{partner}" in item.text and instrument.id == "team_effectiveness":
                    assert "Partner " in row["wording"]

    # every phase entered once, in order, and left (the final `complete` phase is entered only)
    for bot in bots:
        person = people[bot.code]
        sequence = [p.name for p in phases(config, person["condition"])]
        mine = [e for e in data["phase_event"] if e["participant_id"] == person["id"]]
        entered = [e["phase"] for e in mine if e["kind"] == "entered"]
        completed = [e["phase"] for e in mine if e["kind"] == "completed"]
        assert entered == sequence[1:] and completed == sequence[:-1]
        assert bot.phases_seen == sequence
        assert person["consent_version"] == config.consent_version

    summary = server.api("GET", f"/api/admin/runs/{run_id}/summary").json()
    done: dict[tuple[str, str], int] = {}
    for row in summary:  # one row per condition x layout x partner
        done[row["condition"], row["partner"]] = done.get((row["condition"], row["partner"]), 0) + row["games_done"]
    assert done == {**{("1h1a", label): 6 for label in labels}, **{("2h1a", label): 3 for label in labels}}
    assert {row["units"] for row in summary if row["condition"] == "1h1a"} == {2}
    # each cell's mean and SEM are those of its finished block games' points (deliveries x 20), by hand
    cell_points: dict[tuple[str, str, str], list[int]] = {}
    for a in block:
        game = games[a["game_id"]]
        key = (teams[a["team_id"]]["condition"], a["layout"], a["partner_label"])
        cell_points.setdefault(key, []).append(int(game["deliveries"]) * 20)
    for row in summary:
        points = cell_points[row["condition"], row["layout"], row["partner"]]
        assert row["mean_points"] == pytest.approx(sum(points) / len(points))
        if len(points) == 1:  # one game (a 2h1a cell of this small study): no SEM
            assert row["sem_points"] is None
            continue
        mean = sum(points) / len(points)
        sem = (sum((p - mean) ** 2 for p in points) / (len(points) - 1) / len(points)) ** 0.5
        assert row["sem_points"] == pytest.approx(sem)

    # how the teams worked: each cell's AI share of the chain and human idle share, replayed here from the export
    from overcooked.layouts import parse_layout
    from overcooked.measures import replay

    cell_work: dict[tuple[str, str, str], list[tuple[float | None, float]]] = {}
    for a in block:
        game = games[a["game_id"]]
        measured = replay(parse_layout(json.loads(game["grid"]), name=game["layout"]),
                          [json.loads(s["actions"]) for s in steps_per_game[a["game_id"]]],
                          RulesConfig(**json.loads(game["rules"])))
        ai, chain = int(a["ai_seat"]), measured["chain"][0]
        humans = [seat for seat in range(len(chain)) if seat != ai]
        key = (teams[a["team_id"]]["condition"], a["layout"], a["partner_label"])
        cell_work.setdefault(key, []).append((chain[ai] / chain.sum() if chain.sum() else None,
                                              float(measured["idle"][0, humans].mean())))
    for row in summary:
        found = cell_work[row["condition"], row["layout"], row["partner"]]
        shares = [share for share, _ in found if share is not None]
        assert row["ai_share"] == (pytest.approx(sum(shares) / len(shares)) if shares else None)
        assert row["human_idle"] == pytest.approx(sum(idle for _, idle in found) / len(found))
