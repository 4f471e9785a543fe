"""What the server refuses and declares to a hostile client: large bodies, forged cookies, wild seeds, framing."""

import json

import pytest
from fastapi.testclient import TestClient

from server.__main__ import migrate
from server.app import create_app
from server.config import Settings
from server.study_admin import csv_cell
from tests.server.test_app import AUTH, SECRET


@pytest.fixture
def client(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET,
                        max_body_bytes=64 * 1024)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        yield client


@pytest.mark.parametrize("path", ["/", "/healthz", "/static/js/net.js", "/admin"])
def test_every_response_forbids_framing_and_foreign_sources(client, path):
    response = client.get(path)
    assert response.status_code == 200
    policy = response.headers["content-security-policy"]
    assert "frame-ancestors 'none'" in policy and "script-src 'self'" in policy and "default-src 'self'" in policy
    assert response.headers["x-frame-options"] == "DENY"
    assert response.headers["x-content-type-options"] == "nosniff"


def test_a_body_over_the_limit_is_refused_with_413_declared_or_streamed(client):
    big = b'{"layout": "cramped_room", "seats": ["human"], "x": "' + b"a" * (100 * 1024) + b'"}'
    response = client.post("/api/games", content=big, headers={**AUTH, "content-type": "application/json"})
    assert response.status_code == 413 and "larger than 65536 bytes" in response.json()["detail"]

    def chunks():  # no Content-Length: the server counts what it reads
        for _ in range(10):
            yield b"a" * 16 * 1024

    streamed = client.post("/api/games", content=chunks(), headers={**AUTH, "content-type": "application/json"})
    assert streamed.status_code == 413
    small = client.post("/api/games", json={"layout": "cramped_room", "seats": ["human", "agent:greedy"]},
                        headers=AUTH)
    assert small.status_code == 200  # the server goes on


@pytest.mark.parametrize("cookie", [b"\xb2\xb2\xb2.abc", b"99999999999999999999999999.abc", b"1.", b".", b"x" * 5000])
def test_a_forged_or_malformed_admin_cookie_is_no_session_and_no_error(client, cookie):
    # \xb2 is "²" in Latin-1, the cookie header's charset: str.isdigit() says yes, int() says no
    assert client.get("/api/games", headers={"cookie": b"ibts_admin=" + cookie}).status_code == 401


@pytest.mark.parametrize("seed", [-1, 2**31, 10**30])
def test_an_out_of_range_seed_is_refused_not_a_server_error(client, seed):
    response = client.post("/api/games", json={"layout": "cramped_room", "seats": ["human", "agent:greedy"],
                                               "seed": seed}, headers=AUTH)
    assert response.status_code == 422


def test_raw_csv_cells_that_a_spreadsheet_would_run_are_defused():
    for text in ("=HYPERLINK(\"http://x\")", "+1+1", "-2+3", "@SUM(A1)", "\tx", "\rx"):
        assert csv_cell(text) == "'" + text
    assert csv_cell("fine answer") == "fine answer" and csv_cell(-3) == -3 and csv_cell(2.5) == 2.5
    assert csv_cell(["a", 1]) == '["a", 1]' and csv_cell(None) is None


def test_the_partial_release_a_killed_server_left_is_swept_but_a_fresh_one_is_kept(tmp_path):
    import os
    import time

    from server.release import PARTIAL_PREFIX, sweep_partial_releases

    stale, fresh, other = tmp_path / f"{PARTIAL_PREFIX}a", tmp_path / f"{PARTIAL_PREFIX}b", tmp_path / "someone-else"
    for folder in (stale, fresh, other):
        (folder / "release").mkdir(parents=True)
        (folder / "release" / "games.parquet").write_bytes(b"x")
    hours_ago = time.time() - 2 * 3600
    os.utime(stale, (hours_ago, hours_ago))
    os.utime(other, (hours_ago, hours_ago))
    assert sweep_partial_releases(root=tmp_path) == [stale]
    assert not stale.exists() and fresh.exists() and other.exists()


@pytest.mark.parametrize("scheme, secure", [("https", True), ("http", False)])
def test_the_admin_cookie_is_secure_behind_tls(tmp_path, scheme, secure):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET)
    migrate(settings)
    with TestClient(create_app(settings), base_url=f"{scheme}://testserver") as client:
        response = client.post("/api/admin/login", json={"secret": SECRET})
        assert response.status_code == 200
        cookie = response.headers["set-cookie"].lower()
        assert "httponly" in cookie and "samesite=strict" in cookie and ("secure" in cookie) == secure


def test_logout_revokes_the_session_and_every_copy_of_its_cookie(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        assert client.post("/api/admin/login", json={"secret": SECRET}).status_code == 200
        copied = client.cookies.get("ibts_admin")
        assert client.get("/api/games").status_code == 200  # the session works
        assert client.post("/api/admin/logout").status_code == 200
        stolen = {"cookie": f"ibts_admin={copied}"}
        assert client.get("/api/games", headers=stolen).status_code == 401  # the copy died with the session
        assert client.post("/api/admin/login", json={"secret": SECRET}).status_code == 200
        assert client.get("/api/games").status_code == 200 and client.cookies.get("ibts_admin") != copied


def test_a_cross_site_post_riding_the_admin_cookie_is_refused(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        assert client.post("/api/admin/login", json={"secret": SECRET}).status_code == 200
        game = {"layout": "cramped_room", "seats": ["human", "agent:greedy"], "horizon": 5}
        for evil in ({"origin": "https://evil.example"}, {"referer": "https://evil.example/page"}):
            refused = client.post("/api/games", json=game, headers=evil)
            assert refused.status_code == 403 and "cross-site" in refused.text
            assert client.get("/api/games", headers=evil).status_code == 200  # reading is not changing
        assert client.post("/api/games", json=game, headers={"origin": "http://testserver"}).status_code == 200
        assert client.post("/api/games", json=game).status_code == 200  # no Origin: not a browser riding a cookie
        # the bearer secret is not a cookie a browser sends by itself: it needs no Origin
        bearer = {"Authorization": f"Bearer {SECRET}", "origin": "https://evil.example"}
        assert TestClient(client.app).post("/api/games", json=game, headers=bearer).status_code == 200


def test_practice_games_and_new_participants_are_limited_per_address(tmp_path):
    from study.protocol import DEMO_CONFIG

    config = tmp_path / "open.toml"
    config.write_text(DEMO_CONFIG.read_text().replace("is_open_enrollment = false", "is_open_enrollment = true"))
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET, demo_per_min=3,
                        enroll_per_min=3, study_config=config)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        demo = [client.post("/api/demo", json={"layout": "cramped_room"}) for _ in range(4)]
        assert [r.status_code for r in demo] == [200, 200, 200, 429]
        assert "too many practice games" in demo[-1].text and int(demo[-1].headers["Retry-After"]) > 0
        elsewhere = TestClient(client.app, client=("10.0.0.9", 5000))
        assert elsewhere.post("/api/demo", json={"layout": "cramped_room"}).status_code == 200  # per address
        run = client.get("/api/admin/runs", headers={"Authorization": f"Bearer {SECRET}"}).json()[0]["id"]
        people = []
        for pid in ("A", "B"):
            client.cookies.clear()  # browsers of one address
            people.append(client.post(f"/api/study/runs/{run}/enroll", json={"external_id": pid}))
        client.cookies.clear()
        back = client.post(f"/api/study/runs/{run}/enroll", json={"external_id": "A"}, cookies=people[0].cookies)
        assert back.status_code == 200 and back.json()["code"] == people[0].json()["code"]  # a reload counts too
        client.cookies.clear()
        late = client.post(f"/api/study/runs/{run}/enroll", json={"external_id": "C"})
        assert [r.status_code for r in people] == [200, 200] and late.status_code == 429
        assert "too many enrollments" in late.text


def test_many_addresses_together_are_limited_in_total(tmp_path):
    from study.protocol import DEMO_CONFIG

    config = tmp_path / "open.toml"
    config.write_text(DEMO_CONFIG.read_text().replace("is_open_enrollment = false", "is_open_enrollment = true"))
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET, demo_per_min=2,
                        demo_total_per_min=3, enroll_per_min=2, enroll_total_per_min=2, study_config=config)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        codes = [TestClient(client.app, client=(f"10.0.0.{n}", 5000)).post(
            "/api/demo", json={"layout": "cramped_room"}).status_code for n in range(5)]
        assert codes == [200, 200, 200, 429, 429]  # each address asked once: under its own limit, over the total
        refused = TestClient(client.app, client=("10.0.1.1", 5000)).post("/api/demo", json={"layout": "cramped_room"})
        assert "the server is taking too many practice games" in refused.text
        assert int(refused.headers["Retry-After"]) > 0
        run = client.get("/api/admin/runs", headers={"Authorization": f"Bearer {SECRET}"}).json()[0]["id"]
        enrolled = [TestClient(client.app, client=(f"10.0.2.{n}", 5000)).post(
            f"/api/study/runs/{run}/enroll", json={}) for n in range(3)]
        assert [r.status_code for r in enrolled] == [200, 200, 429]
        assert "the server is taking too many enrollments right now" in enrolled[-1].text


def test_no_new_practice_game_while_the_server_holds_its_most_live_games(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", max_rooms=1)
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        game = client.post("/api/demo", json={"layout": "cramped_room"}).json()
        with client.websocket_connect("/ws") as ws:  # joining makes the game live
            ws.send_text(json.dumps({"type": "hello", "seat_token": game["seat_tokens"][0], "protocol_version": 1}))
            assert ws.receive_json()["type"] == "welcome"
            full = client.post("/api/demo", json={"layout": "cramped_room"})
            assert full.status_code == 503 and "full" in full.text
