"""Study flow and admin controls through FastAPI's TestClient: errors name the problem, nothing stored is lost."""

import io
import re
import zipfile

import pytest
from fastapi.testclient import TestClient

from server.__main__ import migrate
from server.app import create_app
from server.config import Settings
from study.protocol import DEMO_CONFIG

SECRET = "test-secret"
AUTH = {"Authorization": f"Bearer {SECRET}"}


@pytest.fixture
def client(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET,
                        study_config=DEMO_CONFIG)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        yield client


def run_id(client):
    return client.get("/api/admin/runs", headers=AUTH).json()[0]["id"]


def to_practice(client, code):
    view = client.get(f"/api/study/p/{code}").json()
    client.post(f"/api/study/p/{code}/advance", json={"phase_index": 0, "consent_version": view["consent"]["version"]})
    client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": "age", "value": 40})
    client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": "gender", "value": "Man"})
    client.post(f"/api/study/p/{code}/advance", json={"phase_index": 1})
    return client.post(f"/api/study/p/{code}/advance", json={"phase_index": 2}).json()


def test_cookie_login_and_wrong_secret(client):
    assert client.get("/api/admin/runs").status_code == 401
    assert client.post("/api/admin/login", json={"secret": "nope"}).status_code == 401
    assert client.post("/api/admin/login", json={"secret": SECRET}).status_code == 200
    assert client.get("/api/admin/runs").status_code == 200  # the cookie is enough
    client.post("/api/admin/logout")
    client.cookies.clear()
    assert client.get("/api/admin/runs").status_code == 401


def test_a_bad_config_is_refused_naming_each_problem(client):
    text = DEMO_CONFIG.read_text().replace('MEP = "agents/zoo/{layout}/mep"', 'MEP = "agents/zoo/{layout}/nope"')
    response = client.post("/api/admin/runs", json={"config_toml": text}, headers=AUTH)
    assert response.status_code == 422
    problems = response.json()["detail"]["problems"]
    assert any("partners.MEP on forced_coordination" in p for p in problems)
    assert len(client.get("/api/admin/runs", headers=AUTH).json()) == 1  # nothing was created


def test_phases_refuse_skipping_and_bad_answers_and_resume_after_reload(client):
    code = client.post(f"/api/admin/runs/{run_id(client)}/codes", json={"condition": "1h1a", "n": 1},
                       headers=AUTH).json()["codes"][0]
    refused = client.post(f"/api/study/p/{code}/advance", json={"phase_index": 0})
    assert refused.status_code == 409 and "consent has not been given" in refused.json()["detail"]
    assert client.get("/api/study/p/NOSUCHCODE").status_code == 404
    view = client.get(f"/api/study/p/{code}").json()
    client.post(f"/api/study/p/{code}/advance", json={"phase_index": 0, "consent_version": view["consent"]["version"]})
    bad = client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": "gender", "value": "Robot"})
    assert bad.status_code == 422 and bad.json()["detail"].startswith("Your gender: please choose one of Woman, Man")
    client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": "age", "value": 40})
    missing = client.post(f"/api/study/p/{code}/advance", json={"phase_index": 1})
    assert missing.status_code == 409 and "gender" in missing.json()["detail"]
    again = client.get(f"/api/study/p/{code}").json()  # a reload keeps the answer given
    assert again["phase"]["kind"] == "demographics" and again["answers"] == {"age": 40}


def test_answers_are_taken_as_typed_and_refusals_name_the_question(client):
    code = client.post(f"/api/admin/runs/{run_id(client)}/codes", json={"condition": "1h1a", "n": 1},
                       headers=AUTH).json()["codes"][0]
    view = client.get(f"/api/study/p/{code}").json()
    client.post(f"/api/study/p/{code}/advance", json={"phase_index": 0, "consent_version": view["consent"]["version"]})

    def answer(item, value):
        return client.post(f"/api/study/p/{code}/answer", json={"phase_index": 1, "item_id": item, "value": value})

    assert answer("age", True).status_code == 422  # true is not 1
    assert answer("age", 40.0).status_code == 422 and answer("age", "40").status_code == 422
    young = answer("age", 5)
    assert young.status_code == 422
    assert young.json()["detail"] == "Your age in years: please give a number from 18 to 99"
    assert client.get(f"/api/study/p/{code}").json()["answers"] == {}  # nothing refused was stored
    assert answer("age", 40).status_code == 200


def test_a_text_answer_is_refused_when_too_long_or_holding_a_control_character(tmp_path):
    from server.errors import Invalid
    from server.study_phases import MAX_TEXT, _check_question
    from study.protocol import QuestionConfig

    question = QuestionConfig(id="strategy", label="Did you use a strategy?", kind="text", is_required=False)
    assert _check_question(question, "line one\nline two\twith a tab") == "line one\nline two\twith a tab"
    assert _check_question(question, "x" * MAX_TEXT) == "x" * MAX_TEXT
    with pytest.raises(Invalid, match=f"at most {MAX_TEXT} characters \\(it has {MAX_TEXT + 1}\\)"):
        _check_question(question, "x" * (MAX_TEXT + 1))
    for bad in ("nul\x00here", "bell\x07", "del\x7f"):
        with pytest.raises(Invalid, match="control character"):
            _check_question(question, bad)


def test_withdrawal_backfills_the_order_and_data_can_be_deleted(client):
    run = run_id(client)
    first, second = client.post(f"/api/admin/runs/{run}/codes", json={"condition": "1h1a", "n": 2},
                                headers=AUTH).json()["codes"]
    to_practice(client, first)
    client.post(f"/api/study/p/{first}/advance", json={"phase_index": 3})
    monitor = client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH).json()
    order = monitor["teams"][0]["order"]
    assert monitor["teams"][0]["slot"] == 0
    done = client.post(f"/api/study/p/{first}/withdraw").json()
    assert done["status"] == "withdrawn"
    to_practice(client, second)
    client.post(f"/api/study/p/{second}/advance", json={"phase_index": 3})
    teams = client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH).json()["teams"]
    assert [t["status"] for t in teams] == ["dropped", "active"]
    assert teams[1]["slot"] == 0 and teams[1]["order"] == order  # the freed order goes to the next unit
    people = {p["code"]: p for p in client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH).json()["participants"]}
    refused = client.post(f"/api/admin/participants/{people[second]['id']}/delete", headers=AUTH)
    assert refused.status_code == 409 and "only a withdrawn" in refused.json()["detail"]
    assert client.post(f"/api/admin/participants/{people[first]['id']}/delete", headers=AUTH).status_code == 200
    assert client.get(f"/api/study/p/{first}").status_code == 404


def test_admin_controls_are_audited_and_pilots_stay_out_of_the_export(client):
    run = run_id(client)
    pilot, real = client.post(f"/api/admin/runs/{run}/codes", json={"condition": "1h1a", "n": 2},
                              headers=AUTH).json()["codes"]
    games = {}
    for code in (pilot, real):
        to_practice(client, code)
        games[code] = client.post(f"/api/study/p/{code}/advance", json={"phase_index": 3}).json()["game"]["game_id"]
    people = {p["code"]: p for p in client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH).json()["participants"]}
    client.post(f"/api/admin/participants/{people[pilot]['id']}/pilot", json={"is_pilot": True}, headers=AUTH)
    client.post(f"/api/admin/participants/{people[real]['id']}/exclude", json={"reason": "pressed no key"},
                headers=AUTH)
    client.post(f"/api/admin/runs/{run}/notes?target={real}", json={"text": "slow start"}, headers=AUTH)
    team = next(t for t in client.get(f"/api/admin/runs/{run}/monitor", headers=AUTH).json()["teams"]
                if t["id"] == people[real]["team_id"])
    ended = client.post(f"/api/admin/teams/{team['id']}/end", json={"reason": "fire alarm"}, headers=AUTH).json()
    assert client.get(f"/api/study/p/{real}").json()["completion"]["code"] == "DEMO-PARTIAL"
    archive = zipfile.ZipFile(io.BytesIO(client.get(f"/api/admin/runs/{run}/export", headers=AUTH).content))
    participants = archive.read("participant.csv").decode()
    assert real in participants and pilot not in participants
    assert "pressed no key" in archive.read("exclusion.csv").decode()
    assert "points = 20 x game.deliveries" in archive.read("README.txt").decode()  # the score participants saw
    actions = archive.read("admin_action.csv").decode()
    for action in ("make_codes", "pilot", "exclude", "note", "end_team"):
        assert action in actions
    assert ended["games_ended"] == [games[real]]  # the team's first block game was running; the pilot's is not its
    with_pilot = zipfile.ZipFile(io.BytesIO(client.get(f"/api/admin/runs/{run}/export?include_pilot=true",
                                                       headers=AUTH).content))
    assert pilot in with_pilot.read("participant.csv").decode()
    sheet = client.get(f"/admin/runs/{run}/sheet", headers=AUTH)
    assert sheet.status_code == 200


def test_open_enrollment_gives_fresh_codes(client):
    studies = client.get("/api/study/open").json()
    assert studies and studies[0]["conditions"] == ["1h1a", "2h1a"]
    made = client.post(f"/api/study/runs/{studies[0]['run_id']}/enroll", json={"condition": "1h1a",
                                                                               "external_id": "PANEL-1"}).json()
    view = client.get(f"/api/study/p/{made['code']}").json()
    assert view["condition"] == "1h1a" and view["phase"]["kind"] == "consent"


def qr_cells(svg_path: str) -> set[tuple[int, int]]:
    """The dark modules (column, row) drawn by a segno SVG path ("M4 4.5h7m3 0h1m-29 1h1 ..."), quiet zone included."""
    x = y = 0.0
    cells = set()
    for command, a, b in re.findall(r"([Mmh])(-?[\d.]+)(?: (-?[\d.]+))?", svg_path):
        if command == "M":
            x, y = float(a), float(b)
        elif command == "m":
            x, y = x + float(a), y + float(b)
        else:
            cells |= {(int(x) + i, int(y)) for i in range(int(a))}
            x += float(a)
    return cells


def test_the_printable_sheet_draws_each_participants_own_link(client):
    import segno

    run = run_id(client)
    made = client.post(f"/api/admin/runs/{run}/codes", json={"condition": "2h1a", "n": 4}, headers=AUTH)
    codes = made.json()["codes"]
    page = client.get(f"/admin/runs/{run}/sheet", headers=AUTH).text
    assert "@media print" in page and "break-inside: avoid" in page
    cards = re.findall(r'<div class="card">(.*?)</div>', page)
    assert len(cards) == 4
    for card, code in zip(cards, codes, strict=True):
        link = re.search(r'<p class="link">(.*?)</p>', card).group(1)
        assert link == f"http://testserver/study?code={code}" and f'<p class="code">{code}</p>' in card
        drawn = qr_cells(re.search(r' d="([^"]+)"', card).group(1))
        matrix = segno.make(link, error="m").matrix
        expected = {(c + 4, r + 4) for r, row in enumerate(matrix) for c, dark in enumerate(row) if dark}
        assert drawn == expected, f"the QR code of {code} does not encode {link}"
    assert client.get(f"/admin/runs/{run}/sheet").status_code == 401
