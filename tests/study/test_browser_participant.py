"""Browser end to end (Playwright + Debian chromium): what a participant sees and can do, on a real server.

One click sends one request on every start/continue button and a reload shows the same phase; keys belong to the
screen on screen (a focused button never takes Space during a game, Space and Enter do nothing just after it, keys on
result and questionnaire screens reach no game); the score and soups agree at game over; the tutorial ticks the
participant's own steps; a dead socket is noticed and replaced, a bad link says so; a 2h1a team is told of its match
and of a teammate who left, by P1/P2; the kitchen fits 1280x720 and 1024x640. Screenshots in `artifacts/participant_*`.
"""

import json
import shutil
import signal

import pytest

from tests.server.live import LiveServer
from tests.study.browser_helpers import (
    ARTIFACTS,
    BEEPS,
    HORIZON,
    PRACTICE_HORIZON,
    launch,
    participant_config,
    play,
    record,
    through_instructions,
    visible_text,
    wait_step,
)

pytestmark = pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("participant")
    live = LiveServer(tmp / "db.sqlite3", env={"IBTS_STUDY_CONFIG": str(participant_config(tmp))}).start()
    yield live
    live.kill(signal.SIGTERM)


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as p:
        chromium = launch(p)
        yield chromium
        chromium.close()


def new_page(browser, width=1280, height=720):
    context = browser.new_context(viewport={"width": width, "height": height})
    context.add_init_script(BEEPS)
    return context.new_page()


def shot(page, name):
    page.screenshot(path=str(ARTIFACTS / f"participant_{name}.png"))


def run_id(server):
    return server.api("GET", "/api/admin/runs").json()[0]["id"]


def enroll(page, server, condition):
    page.goto(f"{server.url}/study?run={run_id(server)}&condition={condition}")
    page.wait_for_selector("#agree")


def game_steps(server, game_id):
    return server.api("GET", f"/api/games/{game_id}/trajectory").json()["steps"]


def current_game(page):
    return page.evaluate("fetch(`/api/study/p/${new URLSearchParams(location.search).get('code')}`)"
                         ".then(r => r.json())")


def test_one_click_sends_one_request_and_a_reload_shows_the_same_phase(server, browser):
    from playwright.sync_api import expect

    page = new_page(browser)
    sent = record(page)
    h1 = page.locator("h1")
    enroll(page, server, "1h1a")
    page.reload()
    expect(h1).to_have_text("Consent")
    page.check("#agree")
    page.dblclick("button:has-text('Continue')")
    expect(h1).to_have_text("About you")
    assert sent.count("/advance") == 1
    page.fill("#q-age", "30")
    with page.expect_response(lambda r: r.url.endswith("/answer")):
        page.locator("#q-age").dispatch_event("change")
    with page.expect_response(lambda r: r.url.endswith("/answer")):
        page.select_option("#q-gender", "Prefer not to say")
    page.reload()
    expect(h1).to_have_text("About you")
    expect(page.locator("#q-age")).to_have_value("30")
    page.dblclick("button:has-text('Continue')")
    expect(h1).to_have_text("How to play")
    assert sent.count("/advance") == 2
    assert "20 points" in visible_text(page), "the instructions name the points a soup is worth"
    page.reload()
    expect(h1).to_have_text("How to play")
    page.dblclick("text=Continue to practice")
    expect(h1).to_have_text("Practice")
    assert sent.count("/advance") == 3
    page.reload()
    expect(h1).to_have_text("Practice")

    page.dblclick("text=Start a practice game")
    wait_step(page, 0)
    assert sent.count("/practice") == 1
    expect(page.locator(".tutorial li.done")).to_have_count(0)
    # a focused button does not take Space during a game: the game does
    page.locator("button", has_text="I'm ready").focus()
    page.keyboard.press("Space")
    wait_step(page, 1)
    page.keyboard.press("ArrowLeft")  # P1 at (3, 5) of the pipeline kitchen steps left
    expect(page.locator(".tutorial li[data-step=move]")).to_have_class("done")
    shot(page, "practice_tutorial")
    page.reload()  # mid-practice: the same game, the tutorial remembers
    wait_step(page, 2)
    expect(page.locator(".tutorial li[data-step=move]")).to_have_class("done")
    play(page, ["x"] * (PRACTICE_HORIZON - 2), start=2)
    expect(page.locator("strong[aria-live]")).to_contain_text("Game over")
    assert sent.count("/advance") == 3
    expect(page.locator("text=Start another practice game")).to_be_enabled()
    page.dblclick("text=I'm ready: start the study")
    expect(h1).to_contain_text("kitchen 1 of 1")
    assert sent.count("/advance") == 4

    page.reload()
    expect(h1).to_contain_text("kitchen 1 of 1")
    play(page, ["x"] * (HORIZON - 1) + ["Space"])
    # the last key is Space; Space and Enter right after the game do nothing, even on a focused Continue
    go = page.locator("button:has-text('Continue')")
    expect(go).to_be_visible()
    assert page.evaluate("document.activeElement.textContent") != "Continue", "Continue is not focused"
    page.keyboard.press("Space")
    page.keyboard.press("Enter")
    go.focus()
    page.keyboard.press("Enter")
    page.keyboard.press("Space")
    assert sent.count("/advance") == 4
    expect(h1).to_contain_text("kitchen 1 of 1")
    status = page.locator("strong[aria-live]").inner_text()
    score = page.locator(".bar span").nth(1).inner_text()
    points, soups = score.removeprefix("Score ").split(" · ")
    assert status == f"Game over: final score {points} · {soups} delivered", (status, score)
    assert page.locator(".bar span").first.inner_text() == f"Step {HORIZON} / {HORIZON}"
    shot(page, "block_game_over")
    page.reload()  # the result again, with the final kitchen
    expect(page.locator("text=This game is over")).to_be_visible()
    expect(page.locator("strong[aria-live]")).to_have_text(status)
    expect(page.locator(".bar span").nth(1)).to_have_text(score)
    page.dblclick("button:has-text('Continue')")
    expect(h1).to_have_text("Your AI partner")
    assert sent.count("/advance") == 5
    page.reload()
    expect(h1).to_have_text("Your AI partner")
    assert not sent.actions()[PRACTICE_HORIZON + HORIZON:], "no key of the result or questionnaire screens was sent"


def test_keys_on_result_and_questionnaire_screens_never_reach_a_game(server, browser):
    from playwright.sync_api import expect

    page = new_page(browser)
    sent = record(page)
    h1 = page.locator("h1")
    enroll(page, server, "1h1a")
    through_instructions(page, expect)
    page.click("text=I'm ready: start the study")
    play(page, ["x"] * HORIZON)
    expect(page.locator("button:has-text('Continue')")).to_be_visible()
    page.wait_for_timeout(1600)  # past the quiet time after a game: keys are the page's again
    for key in ("ArrowUp", "x", "w"):
        page.keyboard.press(key)
    assert len(sent.actions()) == HORIZON
    page.click("button:has-text('Continue')")
    expect(h1).to_have_text("Your AI partner")
    for key in ("ArrowUp", "Space", "Enter", "x", "d"):
        page.keyboard.press(key)
    for fieldset in page.locator("fieldset.likert").all():
        fieldset.locator("input[type=radio]").nth(3).check()
    page.click("button:has-text('Continue')")
    expect(h1).to_have_text("Workload (NASA-TLX)")
    page.keyboard.press("Space")
    for slider in page.locator("input[type=range]").all():
        slider.fill("40")
    page.click("button:has-text('Continue')")
    expect(h1).to_contain_text("Partner B")
    assert len(sent.actions()) == HORIZON, "no key of those screens went to a game"
    wait_step(page, 0)
    page.keyboard.press("ArrowDown")
    wait_step(page, 1)
    game_id = current_game(page)["game"]["game_id"]
    assert [s["actions"][0] for s in game_steps(server, game_id)] == [1], "the new game's first action is its own key"


def test_a_2h1a_team_hears_of_its_match_and_of_a_teammate_who_left(server, browser):
    from playwright.sync_api import expect

    pages = []
    for _ in range(2):
        page = new_page(browser)
        enroll(page, server, "2h1a")
        through_instructions(page, expect)
        page.click("text=I'm ready: start the study")
        expect(page.locator("h1")).to_have_text("Waiting room")
        pages.append(page)
    for page in pages:
        expect(page.locator("text=A teammate has joined")).to_be_visible(timeout=20_000)
        expect(page).to_have_title("Teammate found! · Overcooked study")
    assert [page.evaluate("window.__beeps") for page in pages] == [1, 1], "one beep each for the match"
    pages[0].reload()  # the same phase; the beep is not given twice
    expect(pages[0].locator("text=A teammate has joined")).to_be_visible()
    expect(pages[0]).to_have_title("Teammate found! · Overcooked study")
    assert pages[0].evaluate("window.__beeps") == 0
    shot(pages[0], "waiting_room_matched")
    for page in pages:
        page.click("text=Start the first game")
    for page in pages:
        wait_step(page, 0)
        expect(page.locator("p.intro")).to_contain_text("human teammate (online)")
    legend = pages[0].locator("ul.legend").inner_text().splitlines()
    me, mate = ("P1", "P2") if legend[0].startswith("You (P1)") else ("P2", "P1")
    assert legend[:3] == [f"You ({me}): black ring", f"Your teammate ({mate})", "AI partner (P3)"], legend
    pages[0].keyboard.press("x")
    expect(pages[0].locator("strong[aria-live]")).to_contain_text(f"Waiting for teammate {mate}")
    shot(pages[0], "2h1a_game")
    pages[1].context.close()  # the teammate leaves
    expect(pages[0].locator("p[role=status]")).to_contain_text("connection was lost", timeout=20_000)
    expect(pages[0].locator("p.intro")).to_contain_text("human teammate (offline)", timeout=20_000)
    text = visible_text(pages[0])
    assert "seat 0" not in text and "seat 1" not in text, text
    shot(pages[0], "2h1a_teammate_left")


@pytest.mark.parametrize("token", ["garbage", "x" * 5000])  # an over-long token is refused as a bad hello
def test_a_bad_link_says_so_and_stops_reconnecting(server, browser, token):
    from playwright.sync_api import expect

    page = new_page(browser)
    sent = record(page)
    page.goto(f"{server.url}/play?token={token}")
    expect(page.locator("#status")).to_contain_text("This game link is not valid")
    expect(page.locator("#notice")).to_be_hidden()
    page.wait_for_timeout(1200)  # longer than the first reconnect delay (0.5 s): none is tried
    assert sent.sockets == 1
    expect(page.locator("a:has-text('Back to home')")).to_be_visible()


def test_pings_keep_a_socket_and_a_silent_one_is_replaced(server, browser):
    from playwright.sync_api import expect

    page = new_page(browser)
    pings: list[int] = []  # for each ping: the connection it went out on
    connections: list[dict] = []

    def route(ws):
        link = {"is_cut": False}
        connections.append(link)
        upstream = ws.connect_to_server()

        def to_server(message):
            if link["is_cut"]:
                return
            if json.loads(message).get("type") == "ping":
                pings.append(len(connections))
            upstream.send(message)

        def to_page(message):
            msg = json.loads(message)
            if link["is_cut"]:
                return
            if msg["type"] == "welcome":
                msg["heartbeat_s"] = 0.4  # the client's watchdog: 1.2 s of silence
            ws.send(json.dumps(msg))

        ws.on_message(to_server)
        upstream.on_message(to_page)

    page.route_web_socket("**/ws", route)
    game = server.api("POST", "/api/games", json={"layout": "cramped_room", "horizon": 20,
                                                  "seats": ["human", "agent:greedy"]}).json()
    page.goto(f"{server.url}/play?token={game['seat_tokens'][0]}")
    wait_step(page, 0)
    page.keyboard.press("x")
    wait_step(page, 1)
    page.wait_for_timeout(1300)  # three heartbeats: pings went out and the socket was kept
    assert len(connections) == 1 and len(pings) >= 2
    connections[0]["is_cut"] = True  # the network drops every frame; no close arrives
    expect(page.locator("#notice")).to_be_visible(timeout=5_000)
    expect(page.locator("#notice")).to_be_hidden(timeout=10_000)
    assert len(connections) == 2, "one new socket after the silence"
    wait_step(page, 1)
    page.keyboard.press("x")
    wait_step(page, 2)
    assert [s["t"] for s in server.api("GET", f"/api/games/{game['game_id']}/trajectory").json()["steps"]] == [0, 1]


def test_score_soups_and_game_over_agree_and_a_practice_game_can_be_played_again(server, browser):
    from playwright.sync_api import expect

    page = new_page(browser)
    horizon = 50  # the greedy AI delivers one soup in asymmetric advantages while the human stays
    game = server.api("POST", "/api/games", json={"layout": "asymmetric_advantages", "horizon": horizon,
                                                  "seats": ["human", "agent:greedy"]}).json()
    page.goto(f"{server.url}/play?token={game['seat_tokens'][0]}")
    play(page, ["x"] * (horizon - 1))
    wait_step(page, horizon - 1)
    page.keyboard.press("Space")
    again = page.locator("#again")
    expect(again).to_be_visible()
    again.focus()
    page.keyboard.press("Space")  # swallowed: just after the game
    page.keyboard.press("Enter")
    expect(page.locator("#step")).to_have_text(f"Step {horizon} / {horizon}")
    trajectory = server.api("GET", f"/api/games/{game['game_id']}/trajectory").json()
    soups = trajectory["deliveries"]
    assert soups >= 1
    words = f"{soups} soup" if soups == 1 else f"{soups} soups"
    expect(page.locator("#score")).to_have_text(f"Score {20 * soups} · {words}")
    expect(page.locator("#status")).to_have_text(f"Game over: final score {20 * soups} · {words} delivered")
    assert "1 soups" not in visible_text(page)
    shot(page, "play_game_over")
    assert f"token={game['seat_tokens'][0]}" in page.url, "Space and Enter just after the game did not press Play again"
    expect(page.locator("a:has-text('Back to home')")).to_have_attribute("href", "/")
    page.click("#again")
    page.wait_for_url(lambda url: game["seat_tokens"][0] not in url)
    wait_step(page, 0)
    expect(page.locator("#again")).to_be_hidden()


@pytest.mark.parametrize(("width", "height"), [(1280, 720), (1024, 640)])
def test_the_kitchen_fits_the_window_and_follows_a_resize(server, browser, width, height):
    from playwright.sync_api import expect

    page = new_page(browser, width, height)
    for layout in ("pipeline", "forced_coordination_3", "asymmetric_advantages_3"):
        seats = ["human"] + ["agent:greedy"] * (2 if layout.endswith("_3") else 1)
        game = server.api("POST", "/api/games", json={"layout": layout, "horizon": 10, "seats": seats}).json()
        page.goto(f"{server.url}/play?token={game['seat_tokens'][0]}")
        expect(page.locator("#step")).to_have_text("Step 0 / 10")
        expect(page.locator("ul.legend li")).not_to_have_count(0)
        box = page.locator("#kitchen").bounding_box()
        help_box = page.locator(".help").bounding_box()
        legend_box = page.locator("ul.legend").bounding_box()
        columns = {"pipeline": 9, "forced_coordination_3": 10, "asymmetric_advantages_3": 13}[layout]
        tile = box["width"] / columns
        assert tile >= 40, f"{layout} at {width}x{height}: {tile:.0f} px tiles"
        assert help_box["y"] + help_box["height"] <= height, "the help line is on screen"
        assert box["x"] + box["width"] <= legend_box["x"], "the legend is beside the kitchen, not over it"
        assert legend_box["x"] + legend_box["width"] <= width
        shot(page, f"kitchen_{layout}_{width}x{height}")
    page.set_viewport_size({"width": 920, "height": height})  # narrower, side panels still beside the kitchen
    page.wait_for_function(f"document.getElementById('kitchen').getBoundingClientRect().width < {box['width'] - 20}")
    page.set_viewport_size({"width": width, "height": height})
    page.wait_for_function("w => Math.abs(document.getElementById('kitchen').getBoundingClientRect().width - w) < 2",
                           arg=box["width"])


def test_a_home_page_practice_game_for_two_gives_the_link_for_the_friend(server, browser):
    from playwright.sync_api import expect

    page = new_page(browser)
    sent = record(page)
    page.goto(server.url)
    page.select_option("#layout", "cramped_room_3")
    page.dblclick("button:has-text('Start a practice game')")
    page.wait_for_url("**/play?token=*")
    assert sent.count("/api/demo") == 1
    expect(page.locator("#join")).to_be_visible()
    link = page.locator("#join-links a").get_attribute("href")
    friend = new_page(browser)
    friend.goto(link)
    for who in (page, friend):
        wait_step(who, 0)
    expect(friend.locator("#who")).to_contain_text("You are P2")
    expect(page.locator("ul.legend")).to_contain_text("Your teammate (P2)")


def test_at_800_by_600_the_practice_game_its_legend_and_the_ready_button_fit_without_scrolling(server, browser):
    from playwright.sync_api import expect

    page = new_page(browser, 800, 600)
    enroll(page, server, "1h1a")
    page.check("#agree")
    page.click("button:has-text('Continue')")
    page.fill("#q-age", "30")
    with page.expect_response(lambda r: r.url.endswith("/answer")):
        page.locator("#q-age").dispatch_event("change")
    with page.expect_response(lambda r: r.url.endswith("/answer")):
        page.select_option("#q-gender", "Prefer not to say")
    page.click("button:has-text('Continue')")
    expect(page.locator("h1")).to_have_text("How to play")
    length = page.locator("p.length").inner_text()
    assert f"each {HORIZON} steps long" in length and f"Practice games last {PRACTICE_HORIZON} steps" in length
    page.click("text=Continue to practice")
    page.click("text=Start a practice game")
    wait_step(page, 0)
    expect(page.locator("ul.legend li")).not_to_have_count(0)
    shot(page, "practice_800x600")
    for what in ("#kitchen", "ul.legend", ".tutorial", ".help", "button:has-text(\"I'm ready\")"):
        box = page.locator(what).first.bounding_box()
        assert box["y"] + box["height"] <= 600 and box["x"] + box["width"] <= 800, f"{what} is off screen: {box}"
    kitchen, tutorial = page.locator("#kitchen").bounding_box(), page.locator(".tutorial").bounding_box()
    assert kitchen["x"] + kitchen["width"] <= tutorial["x"], "the tutorial is beside the kitchen, not over it"
    assert kitchen["width"] / 9 >= 30, "pipeline's tiles stay large enough to play"
    assert page.evaluate("document.documentElement.scrollHeight") <= 600
