"""Browser end to end (Playwright + Debian chromium): a 2h1a team from the link to the first block's questionnaires,
watched live by the experimenter; a reload mid-block resumes the game; a wrong admin secret is refused."""

import re
import shutil
import signal
from pathlib import Path

import pytest

from tests.server.live import SECRET, LiveServer
from tests.study.test_bot_study import HORIZON, small_config, tables

ARTIFACTS = Path(__file__).parents[2] / "artifacts"
KEYS = ["ArrowUp", "ArrowRight", "ArrowLeft", "ArrowDown", "x"]


def play(pages, horizon, reload_at=None):
    """Every page presses one key per step until the game is over; page 0 reloads once at step `reload_at`."""
    for t in range(horizon):
        for page in pages:
            page.wait_for_function(f"document.body.innerText.includes('Step {t} /')", timeout=20_000)
        if t == reload_at:
            pages[0].reload()
            pages[0].wait_for_function(f"document.body.innerText.includes('Step {t} /')", timeout=20_000)
            pages[0].screenshot(path=str(ARTIFACTS / "study_after_reload.png"))
        for page in pages:
            page.wait_for_function("document.body.innerText.includes('Your move')", timeout=20_000)
            page.keyboard.press(KEYS[t % len(KEYS)])
    for page in pages:
        page.wait_for_function("document.body.innerText.includes('Game over')", timeout=20_000)


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")
def test_a_2h1a_team_through_one_block_in_the_browser(tmp_path):
    from playwright.sync_api import expect, sync_playwright

    ARTIFACTS.mkdir(exist_ok=True)
    server = LiveServer(tmp_path / "db.sqlite3", env={"IBTS_STUDY_CONFIG": str(small_config(tmp_path))}).start()
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium"), headless=True, args=[
                "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run"])
            admin = browser.new_context(viewport={"width": 1280, "height": 720}).new_page()
            admin.goto(f"{server.url}/admin")
            admin.fill("#secret", "not-the-secret")
            admin.click("text=Log in")
            expect(admin.locator("#error")).to_have_text("Wrong admin secret.")
            expect(admin.locator("#panel")).to_be_hidden()
            admin.fill("#secret", SECRET)
            admin.click("text=Log in")
            expect(admin.locator("#panel")).to_be_visible()
            admin.select_option("#link-condition", "2h1a")
            admin.fill("#link-n", "2")
            admin.click("#make-links")
            expect(admin.locator("#links a")).to_have_count(2)
            links = admin.locator("#links a").evaluate_all("nodes => nodes.map(n => n.href)")

            pages = []
            for i, link in enumerate(links):
                page = browser.new_context(viewport={"width": 1280, "height": 720}).new_page()
                page.goto(link)
                page.check("#agree")
                page.click("text=Continue")
                page.fill("#q-age", "30")
                page.locator("#q-age").dispatch_event("change")
                page.select_option("#q-gender", "Prefer not to say")
                page.click("text=Continue")  # the page waits for the answers still on their way
                expect(page.locator("h1")).to_have_text("How to play")
                page.click("text=Continue to practice")
                page.click("text=Start a practice game")
                play([page], 3)
                if i == 0:
                    page.screenshot(path=str(ARTIFACTS / "study_practice.png"))
                page.click("text=I'm ready: start the study")
                pages.append(page)
            for page in pages:
                page.wait_for_selector("text=A teammate has joined", timeout=20_000)
            pages[0].screenshot(path=str(ARTIFACTS / "study_waiting_room_matched.png"))
            for page in pages:
                page.click("text=Start the first game")

            for game in range(3):
                if game == 0:
                    admin.wait_for_selector("#teams button:has-text('Watch')", timeout=20_000)
                    admin.locator("#teams button:has-text('Watch')").first.click()
                    expect(admin.locator("#watch-info")).to_contain_text("step 0")
                    admin.screenshot(path=str(ARTIFACTS / "study_admin_monitor.png"), full_page=True)
                    admin.locator("#watch").screenshot(path=str(ARTIFACTS / "study_admin_spectator.png"))
                play(pages, HORIZON, reload_at=2 if game == 0 else None)
                if game == 0:
                    pages[1].screenshot(path=str(ARTIFACTS / "study_game_over.png"))
                for page in pages:
                    page.click("text=Continue")

            for page in pages:
                # team effectiveness about the AI partner, then about the human teammate
                for title in ("Your AI partner", "Your human teammate"):
                    expect(page.locator("h1")).to_have_text(title)
                    for fieldset in page.locator("fieldset.likert").all():
                        fieldset.locator("input[type=radio]").nth(3).check()
                    page.click("text=Continue")
                expect(page.locator("h1")).to_have_text("Workload (NASA-TLX)")
                if page is pages[0]:
                    page.screenshot(path=str(ARTIFACTS / "study_nasa_tlx.png"), full_page=True)
                for slider in page.locator("input[type=range]").all():
                    slider.fill("35")
                page.click("text=Continue")
                expect(page.locator("h1")).to_contain_text("Partner B")
            pages[0].screenshot(path=str(ARTIFACTS / "study_block_two.png"))
            expect(admin.locator("#participants")).to_contain_text("game:2:1")  # at the next refresh (every 2 s)
            # the summary: the block's finished games, with how the teams worked (the humans' idle share a percentage)
            cells = admin.locator("#summary tbody tr").first.locator("td")
            expect(cells).to_have_count(10)
            expect(cells.nth(8)).to_have_text(re.compile(r"^\d+%$"))
            admin.locator("#summary").screenshot(path=str(ARTIFACTS / "study_admin_summary.png"))
            # ending a team needs a reason: a blank one says so and ends nothing
            admin.once("dialog", lambda dialog: dialog.accept("   "))
            admin.locator("#teams button:has-text('End team')").first.click()
            expect(admin.locator("#error")).to_have_text("Nothing was done: a reason is needed.")
            expect(admin.locator("#teams tbody tr").first).to_contain_text("active")
            browser.close()

        run_id = server.api("GET", "/api/admin/runs").json()[0]["id"]
        data = tables(server, run_id)
        block_games = [a for a in data["assignment"] if a["block"] == "0"]
        assert len(block_games) == 3
        finished = {g["id"] for g in data["game"] if g["status"] == "finished"}
        assert all(a["game_id"] in finished for a in block_games)
        steps = [s for s in data["step"] if s["game_id"] == block_games[0]["game_id"]]
        assert [int(s["t"]) for s in steps] == list(range(HORIZON))  # the reload lost no step and repeated none
        answers = data["questionnaire_response"]
        tlx = [r for r in answers if r["instrument_id"] == "nasa_tlx"]
        assert len(tlx) == 12 and {r["raw"] for r in tlx} == {"35"}
        assert len([r for r in answers if r["instrument_id"] == "team_effectiveness_teammate"]) == 20
        events = [e["kind"] for e in data["phase_event"]]
        assert events.count("matched") == 2
    finally:
        server.kill(signal.SIGTERM)
