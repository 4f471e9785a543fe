"""Browser: an answer the server refuses keeps the participant on the page, saying why by the question's text."""

import shutil
import signal

import pytest

from study.protocol import DEMO_CONFIG
from tests.server.live import LiveServer
from tests.study.browser_helpers import ARTIFACTS, launch

pytestmark = pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")

HOBBY = '\n[[demographics]]\nid = "hobby"\nlabel = "A hobby of yours (optional)"\nkind = "text"\nis_required = false\n'


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("answers")
    config = tmp / "answers.toml"
    config.write_text(DEMO_CONFIG.read_text() + HOBBY)
    live = LiveServer(tmp / "db.sqlite3", env={"IBTS_STUDY_CONFIG": str(config)}).start()
    yield live
    live.kill(signal.SIGTERM)


def test_a_refused_age_holds_continue_and_a_text_box_takes_no_more_than_is_stored(server):
    from playwright.sync_api import expect, sync_playwright

    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as p:
        browser = launch(p)
        page = browser.new_page(viewport={"width": 1280, "height": 720})
        run = server.api("GET", "/api/admin/runs").json()[0]["id"]
        page.goto(f"{server.url}/study?run={run}&condition=1h1a")
        page.check("#agree")
        page.click("button:has-text('Continue')")
        h1, error = page.locator("h1"), page.locator("#error")
        expect(h1).to_have_text("About you")
        expect(page.locator("#q-hobby")).to_have_attribute("maxlength", "2000")
        page.fill("#q-hobby", "x" * 2500)
        assert len(page.locator("#q-hobby").input_value()) == 2000  # the box stops where the store stops
        page.fill("#q-age", "5")
        with page.expect_response(lambda r: r.url.endswith("/answer") and r.status == 422):
            page.locator("#q-age").dispatch_event("change")
        page.select_option("#q-gender", "Prefer not to say")
        page.click("button:has-text('Continue')")
        expect(error).to_have_text("Your age in years: please give a number from 18 to 99")
        expect(h1).to_have_text("About you")  # still here, with the 5 in the box and the reason beside it
        page.screenshot(path=str(ARTIFACTS / "answers_refused_age.png"))
        page.fill("#q-age", "30")
        with page.expect_response(lambda r: r.url.endswith("/answer") and r.status == 200):
            page.locator("#q-age").dispatch_event("change")
        page.click("button:has-text('Continue')")
        expect(h1).to_have_text("How to play")
        browser.close()
