"""The pages run under the server's Content-Security-Policy: nothing of theirs is refused by it."""

import shutil

import pytest

from tests.server.live import SECRET, LiveServer
from tests.study.test_bot_study import small_config


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")
def test_the_landing_study_and_admin_pages_run_under_the_policy(tmp_path):
    from playwright.sync_api import expect, sync_playwright

    server = LiveServer(tmp_path / "db.sqlite3", env={"IBTS_STUDY_CONFIG": str(small_config(tmp_path))}).start()
    refused: list[str] = []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium"), headless=True,
                                        args=["--no-sandbox", "--disable-gpu", "--no-first-run"])
            context = browser.new_context(viewport={"width": 1280, "height": 720}, bypass_csp=False)
            page = context.new_page()
            page.on("console", lambda m: refused.append(m.text) if "Content Security Policy" in m.text else None)
            response = page.goto(server.url)
            assert "frame-ancestors 'none'" in response.headers["content-security-policy"]
            page.click("#study-links a:has-text('1h1a')")  # the landing page's script wrote the links
            page.wait_for_selector("#agree")  # the study page's script drew the consent form
            page.check("#agree")
            page.click("text=Continue")
            expect(page.locator("h1")).to_have_text("About you")
            admin = context.new_page()
            admin.on("console", lambda m: refused.append(m.text) if "Content Security Policy" in m.text else None)
            admin.goto(f"{server.url}/admin")
            admin.fill("#secret", SECRET)
            admin.keyboard.press("Enter")
            expect(admin.locator("#logout")).to_be_visible()  # the admin script logged in and drew the panel
            browser.close()
    finally:
        server.kill()
    assert not refused, refused
