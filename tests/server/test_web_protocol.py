"""The browser client's copy of the protocol (web/js/net.js) names exactly the server's message types."""

import re
import shutil
import subprocess
import typing
from pathlib import Path

import pytest

from server import messages

WEB = Path(__file__).parents[2] / "web"


def server_types(union):
    members = typing.get_args(typing.get_args(union)[0])
    return {member.model_fields["type"].default for member in members}


def test_net_js_typedefs_mirror_the_pydantic_messages():
    source = (WEB / "js" / "net.js").read_text()
    typedefs = set(re.findall(r'@typedef \{\{type: "(\w+)"', source))
    listed = set(re.findall(r'"(\w+)"', source[source.index("MESSAGE_TYPES"):].split("]")[0]))
    assert typedefs == server_types(messages.ClientMessage) | server_types(messages.ServerMessage)
    assert listed == server_types(messages.ServerMessage)
    for model in (messages.Welcome, messages.State, messages.Paused, messages.Error):
        kind = model.model_fields["type"].default
        line = next(line for line in source.splitlines() if f'type: "{kind}"' in line)
        assert set(re.findall(r"(\w+)\??:", line)) - {"type", "name", "grid"} == set(model.model_fields) - {"type"}


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not installed")
def test_web_modules_pass_their_node_tests():
    result = subprocess.run(["node", "--test", "test/"], cwd=WEB, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_pages_and_demo(tmp_path):
    from fastapi.testclient import TestClient

    from server.__main__ import migrate
    from server.app import create_app
    from server.config import Settings

    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret="s")
    migrate(settings)
    with TestClient(create_app(settings)) as client:
        assert "<canvas" in client.get("/play").text and "Start a practice game" in client.get("/").text
        assert client.get("/static/js/net.js").status_code == 200
        names = {layout["name"] for layout in client.get("/api/demo/layouts").json()}
        assert "forced_coordination_3" in names and "pipeline_4" not in names
        game = client.post("/api/demo", json={"layout": "cramped_room_3"}).json()
        assert len([t for t in game["seat_tokens"] if t]) == 2 and game["seat_tokens"][2] is None
        assert client.post("/api/demo", json={"layout": "pipeline_4"}).status_code == 422
