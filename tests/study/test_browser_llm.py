"""An LLM partner in a study's AI seat, played in Chromium: the config names `llm:<persona>`, the page says when the
game waits for it, its actions are stored as the agent's, and the monitor shows it thinking.

The endpoint is the loopback one of the LLM client's tests, slowed to `DELAY_S` a reply (a real local model takes
about 2 s; `tests/server/test_llm_seat.py` holds the 2 s case against other games).
"""

import shutil
import signal

import pytest

from tests.agents.test_llm import FakeEndpoint
from tests.server.live import LiveServer
from tests.study.browser_helpers import HORIZON, launch, participant_config, through_instructions, wait_step

pytestmark = pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")
DELAY_S = 1.0
PARTNERS = {'MEP = "agents/zoo/{layout}/mep"': 'MEP = "llm:agreeable"',
            'GAMMA = "agents/zoo/{layout}/gamma"': 'GAMMA = "llm:extraverted"',
            'IBTS = "agents/zoo/{layout}/ibts"': 'IBTS = "llm:neurotic"'}


@pytest.fixture
def study(tmp_path):
    config = participant_config(tmp_path)
    text = config.read_text()
    for old, new in PARTNERS.items():
        assert old in text, old
        text = text.replace(old, new)  # both conditions
    config.write_text(text)
    endpoint = FakeEndpoint(lambda body, number: (200, "interact", DELAY_S))
    live = LiveServer(tmp_path / "db.sqlite3", env={"IBTS_STUDY_CONFIG": str(config), "IBTS_LLM_MODEL": "slow",
                                                    "IBTS_LLM_BASE_URL": endpoint.url}).start()
    yield live, endpoint
    live.kill(signal.SIGTERM)
    endpoint.close()


def test_a_participant_plays_a_block_game_with_an_llm_partner(study):
    from playwright.sync_api import expect, sync_playwright

    live, endpoint = study
    run = live.api("GET", "/api/admin/runs").json()[0]["id"]
    with sync_playwright() as p:
        browser = launch(p)
        page = browser.new_context(viewport={"width": 1280, "height": 720}).new_page()
        page.goto(f"{live.url}/study?run={run}&condition=1h1a")
        page.wait_for_selector("#agree")
        through_instructions(page, expect)
        page.click("button:has-text(\"I'm ready\")")
        wait_step(page, 0)
        page.keyboard.press("x")
        expect(page.locator("strong[aria-live]")).to_have_text("Waiting for the AI partner")
        monitor = live.api("GET", f"/api/admin/runs/{run}/monitor").json()
        line = next(p["game"] for p in monitor["participants"] if p["game"])
        for t in range(1, HORIZON):
            wait_step(page, t, timeout=30_000)
            page.keyboard.press("x")
        expect(page.locator("strong[aria-live]")).to_contain_text("Game over", timeout=30_000)
        browser.close()
    assert line["agents_waiting"] == [1] and line["step_open_s"] > 0
    steps = live.api("GET", f"/api/games/{line['game_id']}/trajectory").json()["steps"]
    assert len(steps) == HORIZON
    assert all(s["sources"] == ["human", "agent"] and s["actions"][1] == 5 for s in steps)  # 5: the LLM's INTERACT
    assert len(endpoint.bodies) >= HORIZON and "Your personality" in endpoint.bodies[0]["messages"][0]["content"]
