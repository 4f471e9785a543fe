"""Agent specs from requests load only what the server allows: plug-in modules by name, policies by root."""

from __future__ import annotations

import os
import shutil
import sys

import pytest
from fastapi.testclient import TestClient

from agents.specs import AgentSpecError, SpecPolicy, load_agent, restrict
from server.__main__ import migrate
from server.app import create_app
from server.config import Settings
from tests.server.test_app import AUTH, SECRET

ZOO_POLICY = "agents/zoo/forced_coordination/mep"


def post(client, spec):
    return client.post("/api/games", json={"layout": "forced_coordination", "seats": ["human", f"agent:{spec}"],
                                           "horizon": 5}, headers=AUTH)


@pytest.fixture
def marker_module(tmp_path, monkeypatch):
    """A module on the path that leaves a file behind when it is imported: a plug-in must not even be imported."""
    (tmp_path / "ibts_marker_plugin.py").write_text(
        f"open({str(tmp_path / 'imported')!r}, 'w').close()\n"
        "from agents.scripted import GreedyAgent as Agent\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path / "imported"
    sys.modules.pop("ibts_marker_plugin", None)


def test_the_server_refuses_plug_ins_and_directories_it_was_not_given(tmp_path, marker_module):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET)
    migrate(settings)
    outside = tmp_path / "elsewhere" / "mep"
    shutil.copytree(ZOO_POLICY, outside)
    with TestClient(create_app(settings)) as client:
        for spec, message in (("os:getpid", "'os' is not an allowed plug-in module"),
                              ("ibts_marker_plugin:Agent", "not an allowed plug-in module"),
                              (str(outside), "load only from below agents/zoo"),
                              (os.path.join("agents/zoo", os.path.relpath(outside, "agents/zoo")),
                               "load only from below")):  # agents/zoo/../../..: out of the root by `..`
            response = post(client, spec)
            assert response.status_code == 422 and message in response.text, (spec, response.text)
        assert not marker_module.exists()  # refused before it was imported
        assert post(client, ZOO_POLICY).status_code == 200 and post(client, "greedy").status_code == 200


def test_an_allowed_plug_in_module_loads(tmp_path, marker_module):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite3'}", admin_secret=SECRET,
                        agent_modules="ibts_marker_plugin", agent_roots=f"agents/zoo,{tmp_path}")
    migrate(settings)
    shutil.copytree(ZOO_POLICY, tmp_path / "mine")
    with TestClient(create_app(settings)) as client:
        assert post(client, "ibts_marker_plugin:Agent").status_code == 200 and marker_module.exists()
        assert post(client, str(tmp_path / "mine")).status_code == 200
        assert post(client, "os:getpid").status_code == 422


def test_a_policy_allows_a_package_and_what_lies_below_it_and_nothing_beside_it(tmp_path):
    policy = SpecPolicy(modules=frozenset({"tests.agents"}), roots=(tmp_path / "zoo",))
    assert policy.module_allowed("tests.agents") and policy.module_allowed("tests.agents.test_scripted")
    assert not policy.module_allowed("tests.agentsx") and not policy.module_allowed("tests")
    (tmp_path / "zoo").mkdir()
    (tmp_path / "zoo-evil").mkdir()
    (tmp_path / "zoo" / "link").symlink_to(tmp_path / "zoo-evil")
    assert policy.directory_allowed(tmp_path / "zoo" / "a") and not policy.directory_allowed(tmp_path / "zoo-evil")
    assert not policy.directory_allowed(tmp_path / "zoo" / "link")  # a link out of the root is out of it
    restrict(policy)
    assert type(load_agent("tests.agents.test_scripted:EchoAgent")).__name__ == "EchoAgent"
    with pytest.raises(AgentSpecError, match="IBTS_AGENT_ROOTS"):
        load_agent(ZOO_POLICY)
    restrict(None)
    assert load_agent(ZOO_POLICY) is not None  # unrestricted again: the CLIs load anything
