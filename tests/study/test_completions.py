"""Personal completion codes, the minimum play a game needs to count, and the completions list to pay by.

Two bots take a small study with a per-step deadline: one plays every step, the other thinks too long in its
first block game, so the deadline plays that game for it and it falls short of the minimum.
"""

import asyncio
import csv
import io
import signal
import zipfile

import httpx
import pyarrow.parquet as pq
import pytest

from study.protocol import CODE_ALPHABET, PERSONAL_LENGTH, ConfigError, load_config
from study.release import ReleaseError
from study.release_verify import verify_release
from tests.server.live import LiveServer
from tests.study.bot import Bot
from tests.study.test_bot_study import small_config
from tests.study.test_release import _edit, _rehash

PERSONAL = 'partial = "DEMO-PARTIAL"\nper_participant = true\n\n[minimum_play]\nactions = 1'


@pytest.fixture(scope="module")
def played(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("completions")
    config = small_config(tmp, **{'partial = "DEMO-PARTIAL"': PERSONAL})
    server = LiveServer(tmp / "db.sqlite3", env={"IBTS_STUDY_CONFIG": str(config), "IBTS_DEADLINE_S": "0.5"}).start()
    try:
        run = server.api("GET", "/api/admin/runs").json()[0]["id"]
        codes = [server.api("POST", f"/api/study/runs/{run}/enroll", json={"condition": "1h1a", "external_id": pid})
                 .json()["code"] for pid in ("panel-A", "panel-B")]
        bots = [Bot(server.url, codes[0], seed=0), Bot(server.url, codes[1], seed=1, pace_s=1.5)]

        async def everyone():
            return await asyncio.gather(*(bot.run(timeout_s=240) for bot in bots))

        finals = asyncio.run(everyone())
        listed = server.api("GET", f"/api/admin/runs/{run}/completions")
        zipped = server.api("GET", f"/api/admin/runs/{run}/release")
        refused = httpx.get(f"{server.url}/api/admin/runs/{run}/completions", headers={"Authorization": "Bearer x"})
    finally:
        server.kill(signal.SIGTERM)
    root = tmp / "release"
    zipfile.ZipFile(io.BytesIO(zipped.content)).extractall(root)
    return {"finals": finals, "codes": codes, "listed": listed, "refused": refused,
            "root": next(p.parent for p in root.rglob("manifest.json")), "tmp": tmp}


def test_each_participant_is_given_their_own_code(played):
    given = [final["completion"]["code"] for final in played["finals"]]
    assert [final["status"] for final in played["finals"]] == ["complete", "complete"]
    assert given[0] != given[1]
    for code in given:
        base, suffix = code.rsplit("-", 1)
        assert base == "DEMO-DONE" and len(suffix) == PERSONAL_LENGTH and set(suffix) <= set(CODE_ALPHABET)


def test_the_completions_list_says_who_finished_with_which_code_and_who_fell_short(played):
    assert played["listed"].status_code == 200 and played["refused"].status_code == 401
    assert played["listed"].headers["content-type"].startswith("text/csv")
    rows = {row["panel_id"]: row for row in csv.DictReader(io.StringIO(played["listed"].text))}
    assert set(rows) == {"panel-A", "panel-B"}
    for pid, code, final in zip(("panel-A", "panel-B"), played["codes"], played["finals"], strict=True):
        assert rows[pid]["participant_code"] == code and rows[pid]["status"] == "complete"
        assert rows[pid]["completion_code"] == final["completion"]["code"]
    assert rows["panel-A"]["games_below_minimum"] == "0" and rows["panel-A"]["game_ids_below_minimum"] == ""
    assert rows["panel-B"]["games_below_minimum"] == "1"  # the first block game, played by the deadline


def test_the_release_flags_the_short_game_and_verify_recomputes_the_flag(played):
    root = played["root"]
    assert verify_release(root)
    games = pq.read_table(root / "games.parquet").to_pylist()
    short = [g for g in games if g["below_minimum"]]
    assert len(short) == 1 and short[0]["below_minimum"] == [0] and short[0]["status"] == "complete"
    people = pq.read_table(root / "participants.parquet").to_pylist()
    assert sorted(p["games_below_minimum"] for p in people) == [0, 1]
    row = games.index(short[0])
    _edit(root, "games", "below_minimum", row, lambda _: [])
    _rehash(root)
    with pytest.raises(ReleaseError, match=rf"game {short[0]['game_id']}: below_minimum \[\], the steps give \[0\]"):
        verify_release(root)


@pytest.mark.parametrize(("change", "problem"), [
    ("[minimum_play]\nactions = 61", "more than a game's 60 steps"),
    ("[minimum_play]\nseconds = -1", "minimum_play: actions and seconds must be at least 0"),
    ('per_participant = true\n[minimum_play]\nactions = 1', None),
])
def test_a_config_with_an_impossible_minimum_is_refused(change, problem):
    from study.protocol import DEMO_CONFIG

    text = DEMO_CONFIG.read_text().replace('partial = "DEMO-PARTIAL"', f'partial = "DEMO-PARTIAL"\n{change}')
    if problem is None:
        assert load_config(text).minimum_play.actions == 1
        return
    with pytest.raises(ConfigError, match=problem):
        load_config(text)


def test_a_code_too_long_for_its_suffix_is_refused():
    from study.protocol import DEMO_CONFIG

    text = DEMO_CONFIG.read_text().replace('complete = "DEMO-DONE"', f'complete = "{"D" * 60}"')
    assert load_config(text)  # 60 characters fit on their own
    with pytest.raises(ConfigError, match="at most 55 characters each"):
        load_config(text.replace('partial = "DEMO-PARTIAL"', 'partial = "DEMO-PARTIAL"\nper_participant = true'))
