"""The study release: a real small study played by bots, released, read back, verified; de-identification; tampering."""

import asyncio
import gzip
import io
import json
import shutil
import signal
import sqlite3
import zipfile

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from server.crud_study import assignments_of
from server.db import make_engine, make_sessions
from server.models import Participant, Seat, StudyRun
from server.release import ReleaseOptions, release
from server.study_units import seat_token
from study.release import ReleaseError, main, read_release, write_manifest
from study.release_verify import verify_release
from tests.server.live import LiveServer
from tests.study.bot import Bot
from tests.study.test_bot_study import small_config

PANEL_IDS = [f"bot-{n}" for n in range(4)]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A finished small study (2 units of 1h1a, one team of 2h1a) enrolled with panel ids, and its database."""
    tmp = tmp_path_factory.mktemp("release")
    config = small_config(tmp)
    database = tmp / "db.sqlite3"
    server = LiveServer(database, env={"IBTS_STUDY_CONFIG": str(config)}).start()
    try:
        run_id = server.api("GET", "/api/admin/runs").json()[0]["id"]
        codes = [server.api("POST", f"/api/study/runs/{run_id}/enroll",
                            json={"condition": condition, "external_id": pid}).json()["code"]
                 for pid, condition in zip(PANEL_IDS, ["1h1a", "1h1a", "2h1a", "2h1a"], strict=True)]
        bots = [Bot(server.url, code, seed=i) for i, code in enumerate(codes)]

        async def everyone():
            return await asyncio.gather(*(bot.run(timeout_s=240) for bot in bots))

        finals = asyncio.run(everyone())
        assert [f["status"] for f in finals] == ["complete"] * 4
        zipped = server.api("GET", f"/api/admin/runs/{run_id}/release")
    finally:
        server.kill(signal.SIGTERM)
    sessions = make_sessions(make_engine(f"sqlite:///{database}"))
    with sessions() as db:
        root = release(db, run_id, tmp / "out")
        run = db.get(StudyRun, run_id)
        secrets = [run.token_key, *codes, *PANEL_IDS]
        secrets += [s.token_sha256 for s in db.query(Seat).filter(Seat.token_sha256.isnot(None))]
        secrets += [seat_token(run, a.id, seat) for a in assignments_of(db=db, study_run_id=run_id)
                    for seat in range(3)]
    return {"root": root, "sessions": sessions, "run_id": run_id, "codes": codes, "bots": bots,
            "secrets": sorted(set(secrets)), "zip": zipped, "tmp": tmp}


def test_the_release_round_trips_and_verifies(study):
    root = study["root"]
    assert main(["verify", str(root)]) == 0
    tables = {name: t.to_pandas() for name, t in read_release(root).items()}
    games = tables["games"]
    assert len(games) == 3 * 9 and set(games["status"]) == {"complete"}
    assert sorted(games.groupby("condition")["unit"].nunique().items()) == [("1h1a", 2), ("2h1a", 1)]
    assert (games.groupby(["unit", "layout", "partner"]).size() == 1).all()
    assert (games["points"] == 20 * games["deliveries"]).all()
    ai = games.apply(lambda g: g["seats"][g["ai_seat"]], axis=1)
    assert all(s["kind"] == "agent" and len(s["agent_files"]) >= 3 for s in ai), "every partner's files are hashed"
    assert {f["path"] for f in ai.iloc[0]["agent_files"]} >= {"actor.safetensors", "meta.json"}
    steps = tables["steps"]
    assert len(steps) == 27 * 6 and set(steps["round_type"]) == {"main"}
    first = steps[(steps["game_id"] == "g0001") & (steps["t"] == 0)].iloc[0]
    assert first["joint_action"].startswith("[") and "'players'" in first["state"]
    people = tables["participants"]
    assert len(people) == 4 and set(people["status"]) == {"complete"}
    assert set(people.columns) >= {"demographic_age", "demographic_gender"}
    assert "demographic_strategy" not in people.columns, "free text is not released"
    answers = sum(1 for bot in study["bots"] for (_, item) in bot.answers if item not in ("age", "gender", "strategy"))
    assert len(tables["questionnaires"]) == answers
    assert set(tables["questionnaires"]["target"]) == {"ai_partner", "human_teammate", "self"}
    manifest = json.loads((root / "manifest.json").read_text())
    assert manifest["counts"]["1h1a"]["pipeline"] == {"GAMMA": 2, "IBTS": 2, "MEP": 2}
    for name in ("DATACARD.md", "codebook.md", "schema.json"):
        assert (root / name).is_file()


def test_trajectories_replay_with_the_engine_checker(study):
    from overcooked.__main__ import main as overcooked_main

    files = sorted(str(p) for p in (study["root"] / "trajectories").glob("*.jsonl.gz"))
    assert len(files) == 27 and overcooked_main(["check-trace", *files]) == 0


def _all_text(root):
    """Every byte of every file, the gunzipped trajectories and every parquet value as text."""
    chunks = []
    for path in sorted(root.rglob("*")):
        if path.is_file():
            data = path.read_bytes()
            chunks.append(data.decode("latin-1"))
            if path.suffix == ".gz":
                chunks.append(gzip.decompress(data).decode())
            if path.suffix == ".parquet":
                chunks.append(json.dumps(pq.read_table(path).to_pylist(), default=str))
    return "\n".join(chunks)


def test_no_panel_id_code_or_token_appears_in_any_released_byte(study):
    text = _all_text(study["root"])
    found = [s for s in study["secrets"] if s in text]
    assert not found
    archive = zipfile.ZipFile(io.BytesIO(study["zip"].content))
    assert study["zip"].status_code == 200 and "release/manifest.json" in archive.namelist()
    unzipped = "\n".join(archive.read(n).decode("latin-1") for n in archive.namelist())
    assert not [s for s in study["secrets"] if s in unzipped]


def test_the_raw_export_leaves_out_panel_ids(study):
    from server.study_admin import RAW_EXPORT_LEFT_OUT

    assert "external_id" in RAW_EXPORT_LEFT_OUT


def test_pseudonyms_differ_between_releases_and_pilots_and_withdrawn_are_left_out(study):
    sessions = study["sessions"]
    with sessions() as db:
        people = db.query(Participant).order_by(Participant.id).all()
        people[0].is_pilot = True
        people[2].status = "withdrawn"  # a 2h1a member: the whole team goes
        db.commit()
        try:
            root = release(db, study["run_id"], study["tmp"] / "filtered")
            with_pilot = release(db, study["run_id"], study["tmp"] / "with_pilot",
                                 ReleaseOptions(is_pilot_included=True))
        finally:
            people[0].is_pilot, people[2].status = False, "complete"
            db.commit()
    assert verify_release(root)
    assert len(pq.read_table(root / "participants.parquet")) == 1
    assert len(pq.read_table(root / "games.parquet")) == 9
    assert len(pq.read_table(with_pilot / "participants.parquet")) == 2


def _copy(study, name):
    target = study["tmp"] / name
    shutil.copytree(study["root"], target)
    return target


def _edit(root, table, column, row, value):
    path = root / f"{table}.parquet"
    data = pq.read_table(path)
    values = data.column(column).to_pylist()
    values[row] = value(values[row])
    field = data.schema.field(column)
    data = data.set_column(data.schema.get_field_index(column), field, pa.array(values, type=field.type))
    pq.write_table(data, path)


def _rehash(root):
    manifest = json.loads((root / "manifest.json").read_text())
    write_manifest(root, manifest)


def test_verify_catches_an_edited_action(study):
    root = _copy(study, "edited_action")
    _edit(root, "steps", "actions", 7, lambda a: [(a[0] + 1) % 6, *a[1:]])
    with pytest.raises(ReleaseError, match="steps.parquet: .*edited"):
        verify_release(root)
    _rehash(root)  # a careful forger updates the manifest too: the replay still catches it
    with pytest.raises(ReleaseError, match=r"game g0\d+, step t=\d+: \w+"):
        verify_release(root)
    assert main(["verify", str(root)]) == 1


def test_verify_catches_a_changed_score(study):
    root = _copy(study, "changed_score")
    _edit(root, "games", "score", 3, lambda s: s + 3)
    _rehash(root)
    with pytest.raises(ReleaseError, match=r"games.parquet: game g0004: score: stored \d+, re-simulated \d+"):
        verify_release(root)


def test_verify_catches_a_missing_or_truncated_file(study):
    root = _copy(study, "missing")
    (root / "trajectories" / "g0002.jsonl.gz").unlink()
    with pytest.raises(ReleaseError, match="trajectories/g0002.jsonl.gz: missing"):
        verify_release(root)
    root = _copy(study, "truncated")
    path = root / "steps.parquet"
    path.write_bytes(path.read_bytes()[:1000])
    _rehash(root)
    with pytest.raises(ReleaseError, match="steps.parquet: not a readable parquet file"):
        verify_release(root)


def test_verify_refuses_a_forbidden_value(study):
    root = _copy(study, "forbidden")
    _edit(root, "participants", "participant", 0, lambda _: study["codes"][0])
    _rehash(root)
    with pytest.raises(ReleaseError, match="participants.parquet row 0 column participant"):
        verify_release(root)


def test_a_free_text_question_is_released_only_when_the_config_marks_it(study, tmp_path):
    from sqlalchemy import select

    from study.protocol import parse_config

    copy = tmp_path / "db.sqlite3"
    with sqlite3.connect(study["tmp"] / "db.sqlite3") as source, sqlite3.connect(copy) as target:
        source.backup(target)  # a file copy would miss what is still in the write-ahead log
    sessions = make_sessions(make_engine(f"sqlite:///{copy}"))
    with sessions() as db:
        run = db.get(StudyRun, study["run_id"])
        config = json.loads(json.dumps(run.config))
        (strategy,) = [q for q in config["final_questions"] if q["id"] == "strategy"]
        assert "is_releasable" not in strategy  # left out while unset: older configs keep their hash
        strategy["is_releasable"] = True
        assert parse_config(config).final_questions[0].is_releasable
        run.config = config
        db.commit()
        root = release(db, study["run_id"], tmp_path / "out")
        n_people = len(db.scalars(select(Participant.id)).all())
    assert verify_release(root)
    people = pq.read_table(root / "participants.parquet").to_pandas()
    assert set(people["demographic_strategy"]) == {"bot"} and len(people) == n_people


def test_the_verify_command_refuses_a_missing_release_with_a_message_not_a_traceback(tmp_path):
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "study.release", "verify", str(tmp_path / "nothing")],
                            capture_output=True, text=True)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "manifest.json: missing" in result.stderr


def test_measures_follow_from_the_actions_and_verify_catches_an_edited_one(study):
    measures = pq.read_table(study["root"] / "measures.parquet").to_pylist()
    games = pq.read_table(study["root"] / "games.parquet").to_pylist()
    assert len(measures) == sum(len(g["seats"]) for g in games)
    for game in games:
        mine = [m for m in measures if m["game_id"] == game["game_id"]]
        assert sum(m["served"] for m in mine) == game["deliveries"]
        shares = [m["share"] for m in mine if m["share"] is not None]
        assert not shares or sum(shares) == pytest.approx(1.0)
        humans = {s["seat"]: s["participant"] for s in game["seats"] if s["kind"] == "human"}
        assert {m["seat"]: m["participant"] for m in mine if m["kind"] == "human"} == humans
        assert sum(m["hand_offs_given"] for m in mine) == sum(m["hand_offs_received"] for m in mine)
    root = _copy(study, "edited_measure")
    row = next(k for k, m in enumerate(measures) if m["chain"] > 0)
    _edit(root, "measures", "chain", row, lambda v: v + 1)
    _rehash(root)
    with pytest.raises(ReleaseError, match=r"measures.parquet: game g\d+, seat \d: chain: stored \d+, recomputed"):
        verify_release(root)
