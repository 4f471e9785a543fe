"""A live game no one is connected to leaves memory after a while, and comes back as it was when someone joins."""

from __future__ import annotations

import asyncio
import json

from fastapi.testclient import TestClient

from server.__main__ import migrate
from server.app import create_app
from server.config import Settings


def hello(ws, token):
    ws.send_text(json.dumps({"type": "hello", "seat_token": token, "protocol_version": 1}))
    welcome = ws.receive_json()
    return welcome, ws.receive_json()


def test_an_idle_room_is_evicted_and_rebuilt_where_it_stopped(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", grace_s=0.05)
    migrate(settings)
    app = create_app(settings)
    with TestClient(app) as client:
        game = client.post("/api/demo", json={"layout": "cramped_room"}).json()
        token = game["seat_tokens"][0]
        with client.websocket_connect("/ws") as ws:
            hello(ws, token)
            for t in range(3):
                ws.send_text(json.dumps({"type": "action", "t": t, "action": 4}))
                assert ws.receive_json() == {"type": "ack", "t": t}
                assert ws.receive_json()["t"] == t + 1
            rooms = app.state.rooms
            evicted = client.portal.call(rooms.evict_idle, 0.0)
            assert evicted == [] and game["game_id"] in rooms.rooms  # someone is connected: it stays
        room = rooms.rooms[game["game_id"]]
        client.portal.call(asyncio.sleep, 0.1)  # the socket's end has reached the room
        assert room.idle_since is not None
        assert client.portal.call(rooms.evict_idle, 3600.0) == []  # not idle long enough
        assert client.portal.call(rooms.evict_idle, 0.0) == [game["game_id"]]
        assert game["game_id"] not in rooms.rooms
        with client.websocket_connect("/ws") as ws:  # rebuilt from its stored steps, at the step it reached
            welcome, state = hello(ws, token)
            assert welcome["type"] == "welcome" and state["t"] == 3
            ws.send_text(json.dumps({"type": "action", "t": 3, "action": 4}))
            assert ws.receive_json() == {"type": "ack", "t": 3}
