"""Returning panel members, abandoned units (backfill by timeout) and repeated requests, through the real app.

Concurrent requests go through `httpx.ASGITransport` on one event loop, so the handlers really overlap (each runs
its database work in a worker thread); the race between two server processes is played by two `StudyFlow`s on
one database, on SQLite and (when configured) PostgreSQL.
"""

import asyncio
import threading
from datetime import timedelta

import httpx
import pytest
from sqlalchemy import select, update

from server import crud
from server import crud_study as q
from server.__main__ import migrate
from server.app import create_app
from server.config import Settings
from server.db import make_engine, make_sessions
from server.errors import Conflict
from server.models import (
    AdminAction,
    Assignment,
    Exclusion,
    Game,
    GameEvent,
    Participant,
    PhaseEvent,
    Step,
    StudyRun,
    Team,
)
from server.study_enrollment import TAKEN
from server.study_flow import StudyFlow
from study.protocol import DEMO_CONFIG, load_config
from tests.server.conftest import database_url  # noqa: F401  (the fixture: SQLite, and PostgreSQL when set)

SECRET = "test-secret"
AUTH = {"Authorization": f"Bearer {SECRET}"}
ABANDON_S = 60


@pytest.fixture
def app(tmp_path):
    config = tmp_path / "study.toml"
    config.write_text(DEMO_CONFIG.read_text().replace("abandon_after_s = 1800", f"abandon_after_s = {ABANDON_S}"))
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET, study_config=config)
    migrate(settings)
    return create_app(settings)


def play(app, scenario):
    """Run `scenario(client, run_id)` against the app (its lifespan included) and return what it returns."""

    async def main():
        async with app.router.lifespan_context(app):
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://test", timeout=30) as client:
                return await scenario(client, app.state.study_run_id)

    return asyncio.run(main())


async def enroll(client, run, pid, condition="1h1a", *, browser=None):
    """Enroll as the person of panel id `pid`, from their own browser: the cookies it was given go with it only.

    `browser` names another browser (another person's, or a new one) to send the request from instead.
    """
    jars = client.__dict__.setdefault("_browsers", {})
    jar = jars.setdefault(browser or pid, httpx.Cookies())
    client.cookies.clear()  # the client keeps no cookies of its own: each browser's are in its jar
    reply = await client.post(f"/api/study/runs/{run}/enroll", json={"condition": condition, "external_id": pid},
                              cookies=jar)
    jar.update(reply.cookies)
    client.cookies.clear()
    return reply


async def to_practice(client, code):
    """Consent, demographics, instructions: the participant is then at practice (phase 3)."""
    view = (await client.get(f"/api/study/p/{code}")).json()
    await client.post(f"/api/study/p/{code}/advance", json={"phase_index": 0,
                                                             "consent_version": view["consent"]["version"]})
    await client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": "age", "value": 40})
    await client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": "gender", "value": "Man"})
    await client.post(f"/api/study/p/{code}/advance", json={"phase_index": 1})
    return (await client.post(f"/api/study/p/{code}/advance", json={"phase_index": 2})).json()


async def to_first_game(client, code):
    """Through practice into the first block game (1h1a: the unit is formed and takes its slot)."""
    await to_practice(client, code)
    return (await client.post(f"/api/study/p/{code}/advance", json={"phase_index": 3})).json()


def backdate(app, code, seconds):
    """Move every sign of life of `code`'s unit (and the unit's forming) `seconds` into the past."""
    with app.state.sessions() as db:
        participant = q.participant_by_code(db=db, code=code)
        moment = crud.now() - timedelta(seconds=seconds)
        db.execute(update(Participant).where(Participant.team_id == participant.team_id).values(last_seen_at=moment))
        db.execute(update(Team).where(Team.id == participant.team_id).values(created_at=moment))
        db.commit()


def test_a_returning_panel_member_resumes_their_own_code_and_phase(app):
    async def scenario(client, run):
        first = await enroll(client, run, "PID-1")
        code = first.json()["code"]
        assert first.status_code == 200 and set(first.json()) == {"code"}  # the shape the page reads
        await to_practice(client, code)
        again = await enroll(client, run, "PID-1")
        also = await enroll(client, run, " PID-1 ", None, browser="PID-1")  # no condition, spaces around the id
        view = (await client.get(f"/api/study/p/{again.json()['code']}")).json()
        other = (await enroll(client, run, "PID-2")).json()["code"]
        return code, again, also, view, other

    code, again, also, view, other = play(app, scenario)
    assert again.status_code == 200 and again.json()["code"] == code and also.json()["code"] == code
    assert view["phase"]["kind"] == "practice" and view["phase"]["index"] == 3
    assert other != code
    with app.state.sessions() as db:
        people = q.participants_of(db=db, study_run_id=app.state.study_run_id)
        assert sorted(p.external_id for p in people) == ["PID-1", "PID-2"]
        returned = db.scalars(select(PhaseEvent).where(PhaseEvent.kind == "returned")).all()
        assert [e.phase for e in returned] == ["practice", "practice"]


def test_without_a_panel_id_the_same_browser_goes_on_and_a_finished_one_starts_anew(app):
    async def scenario(client, run):
        code = (await enroll(client, run, None, browser="lab-1")).json()["code"]
        await to_practice(client, code)
        back = (await enroll(client, run, None, browser="lab-1")).json()["code"]  # Back, then the study link
        view = (await client.get(f"/api/study/p/{back}")).json()
        other = (await enroll(client, run, None, browser="lab-2")).json()["code"]
        await client.post(f"/api/study/p/{code}/withdraw")
        after = (await enroll(client, run, None, browser="lab-1")).json()["code"]  # the next person at lab-1
        return code, back, view, other, after

    code, back, view, other, after = play(app, scenario)
    assert back == code and view["phase"]["kind"] == "practice"
    assert len({code, other, after}) == 3
    with app.state.sessions() as db:
        returned = db.scalars(select(PhaseEvent).where(PhaseEvent.kind == "returned")).all()
        assert [e.phase for e in returned] == ["practice"]


def test_the_same_panel_id_in_another_condition_is_refused_naming_the_enrolled_one(app):
    async def scenario(client, run):
        await enroll(client, run, "PID-1", "2h1a")
        return await enroll(client, run, "PID-1", "1h1a")

    refused = play(app, scenario)
    assert refused.status_code == 409
    detail = refused.json()["detail"]
    assert "already taking part" in detail and "condition 2h1a" in detail and "for 1h1a" in detail


def test_a_finished_withdrawn_or_excluded_participant_gets_a_clear_message(app):
    async def scenario(client, run):
        withdrawn = (await enroll(client, run, "PID-W")).json()["code"]
        await client.post(f"/api/study/p/{withdrawn}/withdraw")
        excluded = (await enroll(client, run, "PID-X")).json()["code"]
        people = {p["code"]: p for p in (await client.get(f"/api/admin/runs/{run}/monitor",
                                                          headers=AUTH)).json()["participants"]}
        await client.post(f"/api/admin/participants/{people[excluded]['id']}/exclude", json={"reason": "bot"},
                          headers=AUTH)
        done = (await enroll(client, run, "PID-C")).json()["code"]
        with app.state.sessions() as db:
            participant = q.participant_by_code(db=db, code=done)
            participant.status, participant.completion_code = "complete", "DEMO-DONE"
            db.commit()
        return [await enroll(client, run, pid) for pid in ("PID-W", "PID-X", "PID-C")]

    withdrawn, excluded, done = play(app, scenario)
    assert [r.status_code for r in (withdrawn, excluded, done)] == [409, 409, 409]
    assert "You withdrew from this study" in withdrawn.json()["detail"]
    assert "ended your participation" in excluded.json()["detail"]
    assert "bot" not in excluded.json()["detail"]  # the experimenter's reason stays with the experimenter
    assert "already completed" in done.json()["detail"] and "DEMO-DONE" in done.json()["detail"]


def test_concurrent_enrollments_with_one_panel_id_give_one_participant(app):
    async def scenario(client, run):
        client.cookies.clear()
        race = await asyncio.gather(*(client.post(f"/api/study/runs/{run}/enroll", json={"external_id": "PID-RACE"},
                                                  cookies=httpx.Cookies()) for _ in range(8)))
        winner = next(r for r in race if r.status_code == 200)
        client.cookies.clear()
        again = await client.post(f"/api/study/runs/{run}/enroll", json={"external_id": "PID-RACE"},
                                  cookies=winner.cookies)  # the browser that got the code, after the race
        return race, again

    race, again = play(app, scenario)
    assert sorted(r.status_code for r in race) == [200] + [409] * 7  # the others could not prove they were it
    code = next(r.json()["code"] for r in race if r.status_code == 200)
    assert again.status_code == 200 and again.json()["code"] == code
    with app.state.sessions() as db:
        assert len(q.participants_of(db=db, study_run_id=app.state.study_run_id)) == 1


def test_knowing_a_panel_id_gets_neither_its_code_nor_anything_about_it(app):
    async def scenario(client, run):
        own = (await enroll(client, run, "PID-VICTIM", "2h1a")).json()["code"]
        stranger = await enroll(client, run, "PID-VICTIM", "2h1a", browser="stranger")
        other_condition = await enroll(client, run, "PID-VICTIM", "1h1a", browser="stranger")
        with app.state.sessions() as db:
            participant = q.participant_by_code(db=db, code=own)
            participant.status, participant.completion_code = "complete", "DEMO-DONE"
            db.commit()
        after = await enroll(client, run, "PID-VICTIM", browser="stranger")
        mine = await enroll(client, run, "PID-VICTIM")  # the person's own browser is told, with its own code
        return own, [stranger, other_condition, after], mine

    own, refused, mine = play(app, scenario)
    for reply in refused:
        detail = reply.json()["detail"]
        assert reply.status_code == 409 and detail == TAKEN
        assert own not in detail and "DEMO-DONE" not in detail and "2h1a" not in detail
    assert mine.status_code == 409 and "DEMO-DONE" in mine.json()["detail"]


def test_two_server_processes_racing_on_one_panel_id_make_one_participant(database_url, monkeypatch):  # noqa: F811
    """Two `StudyFlow`s (two locks, as in two processes) both look the panel id up before either inserts it."""
    settings = Settings(database_url=database_url)
    migrate(settings)
    engine = make_engine(database_url)
    flows = [StudyFlow(make_sessions(engine)), StudyFlow(make_sessions(engine))]
    run = flows[0].enrollment.create_run(load_config(DEMO_CONFIG))
    lookup, barrier, local = q.participant_by_external_id, threading.Barrier(2, timeout=10), threading.local()

    def slow_lookup(**kwargs):
        found = lookup(**kwargs)
        if not getattr(local, "waited", False):  # the first lookup of each thread: both miss, then both insert
            local.waited = True
            barrier.wait()
        return found

    monkeypatch.setattr(q, "participant_by_external_id", slow_lookup)
    codes: list[str] = []
    refusals: list[str] = []

    def enroll_in(flow: StudyFlow) -> None:
        try:
            codes.append(flow.enrollment.enroll(run, "1h1a", "PID-2P"))
        except Conflict as error:  # the loser has no proof that it is the winner's browser
            refusals.append(str(error))

    threads = [threading.Thread(target=enroll_in, args=(flow,)) for flow in flows]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=30)
    assert len(codes) == 1 and refusals == [TAKEN]
    local.waited = True  # this thread's lookup need not wait for another
    assert flows[1].enrollment.enroll(run, "1h1a", "PID-2P", proof=codes[0]) == codes[0]  # the proof: the same code
    with flows[0].sessions() as db:
        assert [p.code for p in q.participants_of(db=db, study_run_id=run)] == codes
    engine.dispose()


def test_an_abandoned_unit_is_excluded_logged_and_its_slot_backfilled(app):
    async def scenario(client, run):
        gone = (await enroll(client, run, "PID-GONE")).json()["code"]
        stays = (await enroll(client, run, "PID-STAYS")).json()["code"]
        for code in (gone, stays):
            await to_first_game(client, code)
        before = (await client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH)).json()
        backdate(app, gone, ABANDON_S + 5)
        after = (await client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH)).json()
        newcomer = (await enroll(client, run, "PID-NEW")).json()["code"]
        await to_first_game(client, newcomer)
        final = (await client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH)).json()
        back = await enroll(client, run, "PID-GONE")
        return gone, stays, newcomer, before, after, final, back, (await client.get(f"/api/study/p/{gone}")).json()

    gone, stays, newcomer, before, after, final, back, view = play(app, scenario)
    slots = {p["code"]: p["team_id"] for p in before["participants"]}
    teams = {t["id"]: t for t in before["teams"]}
    assert teams[slots[gone]]["slot"] == 0 and teams[slots[stays]]["slot"] == 1
    assert before["run"]["conditions"]["1h1a"]["units"] == 2
    people = {p["code"]: p for p in after["participants"]}
    assert people[gone]["status"] == "abandoned" and people[gone]["excluded"].startswith("abandoned: no sign of life")
    assert people[stays]["status"] == "active"
    assert {t["id"]: t["status"] for t in after["teams"]} == {slots[gone]: "abandoned", slots[stays]: "active"}
    assert after["run"]["conditions"]["1h1a"]["units"] == 1  # it stops counting toward the target
    logged = [row for row in after["log"] if row["action"] == "abandon_team"]
    assert len(logged) == 1 and logged[0]["by"] == "server" and logged[0]["target"] == f"team {slots[gone]}"
    new_team = next(t for t in final["teams"] if t["id"] == next(
        p["team_id"] for p in final["participants"] if p["code"] == newcomer))
    assert new_team["slot"] == 0 and new_team["order"] == teams[slots[gone]]["order"]  # the freed slot's order
    assert final["run"]["conditions"]["1h1a"]["units"] == 2
    assert back.status_code == 409 and "without activity" in back.json()["detail"]
    assert view["status"] == "abandoned" and view["completion"]["code"] == "DEMO-PARTIAL"
    with app.state.sessions() as db:
        game_id = db.scalars(select(Game.id).join(Assignment, Assignment.game_id == Game.id)
                             .where(Assignment.team_id == slots[gone])).first()
        assert db.get(Game, game_id).status == "ended"
        assert len(db.scalars(select(AdminAction).where(AdminAction.action == "abandon_team")).all()) == 1
        assert len(db.scalars(select(Exclusion)).all()) == 1


def test_game_actions_and_connections_are_signs_of_life(app):
    async def scenario(client, run):
        code = (await enroll(client, run, "PID-PLAYS")).json()["code"]
        view = await to_first_game(client, code)
        backdate(app, code, ABANDON_S + 5)
        with app.state.sessions() as db:  # what the room writes when a step closes and a seat connects
            crud.add_step(db=db, game_id=view["game"]["game_id"], t=0, actions=[4, 4], sources=["human", "agent"],
                          latency_ms=[10.0, None], sparse=[0, 0], shaped=[0, 0], score=0, deliveries=0, snapshot={},
                          opened_at=crud.now(), closed_at=crud.now(), finished=False)
            db.commit()
        alive = (await client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH)).json()
        with app.state.sessions() as db:
            db.execute(update(Step).values(closed_at=crud.now() - timedelta(seconds=ABANDON_S + 5)))
            db.commit()
            crud.add_event(db=db, game_id=view["game"]["game_id"], t=1, kind="connected", seat=0, detail="")
            db.commit()
        connected = (await client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH)).json()
        with app.state.sessions() as db:
            db.execute(update(GameEvent).values(at=crud.now() - timedelta(seconds=ABANDON_S + 5)))
            db.commit()
        silent = (await client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH)).json()
        return [m["teams"][0]["status"] for m in (alive, connected, silent)]

    assert play(app, scenario) == ["active", "active", "abandoned"]


def test_units_never_time_out_without_the_rule(tmp_path):
    config = load_config(DEMO_CONFIG.read_text().replace("abandon_after_s = 1800\n", ""))
    assert config.abandon_after_s is None
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}")
    migrate(settings)
    flow = StudyFlow(make_sessions(make_engine(settings.database_url)))
    run = flow.enrollment.create_run(config)
    code = flow.enrollment.enroll(run, "1h1a", None)
    with flow.sessions() as db:
        participant = q.participant_by_code(db=db, code=code)
        flow.units.form_team(db, db.get(StudyRun, run), "1h1a", [participant])
        db.commit()
        db.execute(update(Team).values(created_at=crud.now() - timedelta(days=30)))
        db.commit()
    assert flow.units.sweep(run) == []
    with flow.sessions() as db:
        assert [t.status for t in q.teams_of(db=db, study_run_id=run)] == ["active"]


def test_an_abandon_rule_shorter_than_stale_s_is_refused():
    from study.protocol import ConfigError

    with pytest.raises(ConfigError, match="abandon_after_s: must be longer than stale_s"):
        load_config(DEMO_CONFIG.read_text().replace("abandon_after_s = 1800", "abandon_after_s = 5"))


def test_repeated_advance_practice_and_game_requests_do_nothing_harmful(app):
    async def scenario(client, run):
        code = (await enroll(client, run, None)).json()["code"]
        view = (await client.get(f"/api/study/p/{code}")).json()
        consent = {"phase_index": 0, "consent_version": view["consent"]["version"]}
        twice = await asyncio.gather(*(client.post(f"/api/study/p/{code}/advance", json=consent) for _ in range(6)))
        for item, value in (("age", 40), ("gender", "Man")):
            await client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": item, "value": value})
        for index in (1, 2):
            await client.post(f"/api/study/p/{code}/advance", json={"phase_index": index})
        starts = await asyncio.gather(*(client.post(f"/api/study/p/{code}/practice") for _ in range(6)))
        readies = await asyncio.gather(*(client.post(f"/api/study/p/{code}/advance", json={"phase_index": 3})
                                         for _ in range(6)))
        views = await asyncio.gather(*(client.get(f"/api/study/p/{code}") for _ in range(6)))
        with app.state.sessions() as db:  # the first block game ends
            db.execute(update(Game).where(Game.id == views[0].json()["game"]["game_id"]).values(status="finished"))
            db.commit()
        continues = await asyncio.gather(*(client.post(f"/api/study/p/{code}/advance", json={"phase_index": 4})
                                           for _ in range(6)))
        return code, twice, starts, readies, views, continues

    code, twice, starts, readies, views, continues = play(app, scenario)
    for replies in (twice, starts, readies, views, continues):
        assert {r.status_code for r in replies} == {200}, [r.text for r in replies]
    assert {r.json()["phase"]["index"] for r in twice} == {1}
    assert len({r.json()["game"]["game_id"] for r in starts}) == 1  # one practice game, whoever clicked first
    assert {r.json()["phase"]["index"] for r in readies} == {4}
    assert len({r.json()["game"]["game_id"] for r in views}) == 1
    assert {r.json()["phase"]["index"] for r in continues} == {5}
    with app.state.sessions() as db:
        participant = q.participant_by_code(db=db, code=code)
        assert len(q.practice_of(db=db, participant_id=participant.id)) == 1
        assert len(q.teams_of(db=db, study_run_id=participant.study_run_id)) == 1
        completed = [e.phase for e in q.phase_events_of(db=db, participant_ids=[participant.id])
                     if e.kind == "completed"]
        assert completed == ["consent", "demographics", "instructions", "practice", "game:1:1"]


def test_a_new_practice_game_starts_once_the_last_one_is_over(app):
    async def scenario(client, run):
        code = (await enroll(client, run, None)).json()["code"]
        await to_practice(client, code)
        first = (await client.post(f"/api/study/p/{code}/practice")).json()["game"]["game_id"]
        with app.state.sessions() as db:
            db.execute(update(Game).where(Game.id == first).values(status="finished"))
            db.commit()
        second = (await client.post(f"/api/study/p/{code}/practice")).json()
        return first, second

    first, second = play(app, scenario)
    assert second["game"]["game_id"] != first and second["practice"]["n_played"] == 2


def test_the_migration_keeps_duplicate_panel_ids_and_marks_the_later_ones(tmp_path):
    from alembic import command
    from alembic.config import Config
    from sqlalchemy import text

    url = f"sqlite:///{tmp_path / 'old.sqlite3'}"
    config = Config("alembic.ini")
    config.set_main_option("sqlalchemy.url", url)
    config.attributes["configure_logger"] = False
    command.upgrade(config, "86940e18b485")  # the study tables, before the constraint
    engine = make_engine(url)
    with engine.begin() as connection:
        connection.execute(text("INSERT INTO study_run (id, name, config_version, config_sha256, config, token_key, "
                                "status, created_at) VALUES (1, 'demo', 'v', 'h', '{}', 'k', 'open', '2026-01-01')"))
        for pid, (code, external) in enumerate([("AAAA", "P-1"), ("BBBB", "P-1"), ("CCCC", None), ("DDDD", None)], 1):
            connection.execute(text("INSERT INTO participant (id, study_run_id, code, external_id, condition, "
                                    "phase_index, status, is_pilot, created_at) VALUES (:id, 1, :code, :ext, '1h1a', "
                                    "0, 'active', 0, '2026-01-01')"), {"id": pid, "code": code, "ext": external})
    command.upgrade(config, "head")
    with engine.connect() as connection:
        rows = connection.execute(text("SELECT code, external_id FROM participant ORDER BY id")).all()
    assert [tuple(r) for r in rows] == [("AAAA", "P-1"), ("BBBB", "P-1#dup-2"), ("CCCC", None), ("DDDD", None)]
    command.downgrade(config, "86940e18b485")
    engine.dispose()


def test_practice_can_be_made_a_minimum_before_the_study_starts(tmp_path):
    config = tmp_path / "study.toml"
    text = DEMO_CONFIG.read_text()
    config.write_text(text.replace("practice_partner =", "min_practice_games = 1\npractice_partner ="))
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET, study_config=config)
    migrate(settings)
    app = create_app(settings)

    async def scenario(client, run):
        code = (await enroll(client, run, None)).json()["code"]
        instructions = await to_practice(client, code)
        early = await client.post(f"/api/study/p/{code}/advance", json={"phase_index": 3})
        started = (await client.post(f"/api/study/p/{code}/practice")).json()
        during = await client.post(f"/api/study/p/{code}/advance", json={"phase_index": 3})
        with app.state.sessions() as db:
            db.execute(update(Game).where(Game.id == started["game"]["game_id"]).values(status="finished"))
            db.commit()
        view = (await client.get(f"/api/study/p/{code}")).json()
        ready = await client.post(f"/api/study/p/{code}/advance", json={"phase_index": 3})
        return instructions, early, started, during, view, ready

    instructions, early, started, during, view, ready = play(app, scenario)
    assert instructions["practice"] == {"n_played": 0, "n_finished": 0, "n_required": 1}
    assert early.status_code == 409 and "1 more practice game to finish first" in early.text
    assert during.status_code == 409  # a game begun is not a game finished
    assert view["practice"] == {"n_played": 1, "n_finished": 1, "n_required": 1}
    assert ready.status_code == 200 and ready.json()["phase"]["index"] == 4
