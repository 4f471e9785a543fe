"""The browser's copies of the server's shapes: net.js names the game messages, study.js the phase views."""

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


def typedefs(source):
    """Each one-line JSDoc typedef of an object, by name: its top-level keys, and which of them are optional."""
    found = {}
    for body, name in re.findall(r"@typedef \{\{(.*)\}\} (\w+)$", source, flags=re.MULTILINE):
        keys, depth, part = {}, 0, ""
        for char in body + ",":
            depth += char in "{[(<"
            depth -= char in "}])>"
            if char == "," and depth == 0:
                if part.strip():
                    key = part.split(":", 1)[0].strip()
                    keys[key.rstrip("?")] = key.endswith("?")
                part = ""
            else:
                part += char
        found[name] = keys
    return found


def test_study_js_mirrors_the_phase_handlers_and_their_view_models():
    from server import study_views
    from server.study_phases import HANDLERS
    from study.protocol import PhaseKind

    source = (WEB / "js" / "study.js").read_text()
    table = source[source.index("const PHASES = {"):].split("}", 1)[0].split("{", 1)[1]
    dispatched = {entry.split(":")[0].strip() for entry in table.split(",") if entry.strip()}
    assert dispatched == set(HANDLERS) == set(typing.get_args(PhaseKind))
    js = typedefs(source)
    kind_fields = set()
    for kind, handler in HANDLERS.items():
        model = handler.view_model
        assert handler.kind == kind
        fields = {name: not field.is_required() for name, field in model.model_fields.items()}
        assert js[model.__name__] == fields, kind  # the same keys, optional where the server may leave one out
        kind_fields |= set(fields)
    view = study_views.ParticipantView.model_fields
    assert set(js["CommonView"]) | kind_fields == set(view)
    assert all(is_optional == (not view[key].is_required()) for key, is_optional in js["CommonView"].items())
    for name, model in (("Phase", study_views.PhaseOut), ("Completion", study_views.Completion),
                        ("Teammate", study_views.Teammate), ("StudyGame", study_views.StudyGame)):
        assert set(js[name]) == set(model.model_fields), name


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
        for page in ("/", "/play", "/study", "/admin"):  # every page links the icon, so no browser gets a 404
            assert '<link rel="icon" href="/static/favicon.svg"' in client.get(page).text, page
        for icon in ("/static/favicon.svg", "/favicon.ico"):
            reply = client.get(icon)
            assert reply.status_code == 200 and reply.headers["content-type"].startswith("image/svg+xml")
            assert reply.text.startswith("<svg")
        names = {layout["name"] for layout in client.get("/api/demo/layouts").json()}
        assert "forced_coordination_3" in names and "pipeline_4" not in names
        game = client.post("/api/demo", json={"layout": "cramped_room_3"}).json()
        assert len([t for t in game["seat_tokens"] if t]) == 2 and game["seat_tokens"][2] is None
        assert client.post("/api/demo", json={"layout": "pipeline_4"}).status_code == 422
