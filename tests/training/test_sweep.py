import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import tyro

from overcooked.layouts import get_layout
from training.algorithms.best_response import BestResponseConfig, outside_the_paper_by_seat
from training.algorithms.distill import TRAINING_PARTNERS_NOTE, DistillConfig
from training.algorithms.export import UNSTUCK_NOTE, ExportConfig
from training.algorithms.gamma import GammaConfig
from training.algorithms.mappo import PRESETS, MappoConfig
from training.experiments.experiment import ExperimentError, Node, load, parse, select, topological
from training.experiments.sweep import NodeError, check_clean, check_resumable, main, run_node

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "experiments" / "study.toml"
SMOKE = ROOT / "experiments" / "smoke.toml"
SETTINGS = ["forced_coordination", "pipeline", "asymmetric_advantages", "forced_coordination_3", "pipeline_3",
            "asymmetric_advantages_3"]
PATHS = {"run_dir", "pool_run", "gamma_vae", "predictor", "progress", "init_from", "mix_pool_run"}
"""Config fields that name where a run lives, not how it trains."""


@pytest.fixture
def study(tmp_path):
    return load(STUDY, runs=tmp_path)


def parsed(node: Node) -> object:
    """The config the node's trainer will run with: its command line parsed as the trainer parses it."""
    if node.module == "training.algorithms.mappo":
        return tyro.cli(MappoConfig, default=PRESETS[node.argv[0]][1], args=list(node.argv[1:]))
    config = {"training.algorithms.best_response": BestResponseConfig, "training.algorithms.gamma": GammaConfig,
              "training.algorithms.distill": DistillConfig}[node.module]
    return tyro.cli(config, args=list(node.argv))


def test_the_study_has_every_setting_and_stage(study):
    nodes = study.nodes
    for setting in SETTINGS:
        n_agents = get_layout(setting).n_agents
        stages = ["sp", "fcp", "mep_pool", "mep", "gamma_vae", "gamma", "ibts_pool", "predictor", "distill"]
        # a best response trained per seat (`per_seat`) is one node a seat
        assert all(f"{stage}/{setting}" in nodes or f"{stage}/{setting}/seat0" in nodes for stage in stages), setting
        assert [n for n in nodes if n.startswith(f"teacher/{setting}/")] == [
            f"teacher/{setting}/seat{seat}" for seat in range(n_agents)]
        for policy in ("sp", "sp-heldout-3", "sp-heldout-4", "fcp", "mep", "gamma", "ibts"):
            assert nodes[f"export/{setting}/{policy}"].zoo_target == ROOT / "agents" / "zoo" / setting / policy
        assert f"heldout/{setting}/fcp" in nodes and f"heldout/{setting}/sp-heldout-3" not in nodes
        # the held-out evaluation waits for the held-out partners' exports
        assert set(nodes[f"heldout/{setting}/ibts"].deps) == {f"export/{setting}/ibts",
                                                              f"export/{setting}/sp-heldout-3",
                                                              f"export/{setting}/sp-heldout-4"}
    # FCP on 3 agents, as being trained now: SP pool seed 0, 5 teams, 3M; FCP on teams 0-2, 3M
    sp, fcp = parsed(nodes["sp/pipeline_3"]), parsed(nodes["fcp/pipeline_3"])
    assert (sp.seed, sp.teams, sp.total_env_steps, sp.threads) == (0, 5, 3_000_000, 1)
    assert (fcp.method, fcp.pool_teams, fcp.total_env_steps, fcp.pool_run) == (
        "fcp", 3, 3_000_000, str(study.runs / "sp" / "pipeline_3"))
    assert {n.id.split("/")[1] for n in nodes.values() if n.stage == "ppo_bc"} == {"forced_coordination",
                                                                                  "asymmetric_advantages"}
    assert "heldout_hproxy/forced_coordination/ibts" in nodes and "heldout_hproxy/pipeline/ibts" not in nodes


def _same(where: str, config: object, recorded: dict, complete: bool = False) -> None:
    """The node's config is the recorded one. Where the record is a trainer's `complete` config, a flag it lacks (newer
    than the policy, which was made without it) must be at its default."""
    values = dataclasses.asdict(config)
    differ = {k: (values[k], v) for k, v in recorded.items() if k in values and k not in PATHS and values[k] != v}
    for f in dataclasses.fields(config) if complete else ():  # type: ignore[arg-type]
        if f.name not in recorded and f.name not in PATHS and f.default is not dataclasses.MISSING and \
                values[f.name] != f.default:
            differ[f.name] = (values[f.name], f"absent: made with the default {f.default!r}")
    assert not differ, f"{where}: (study.toml, shipped): {differ}"


def test_the_study_trains_the_shipped_zoo_as_it_was_made(study):
    """Every shipped policy's recorded recipe is what the study's node would run."""
    nodes, checked = study.nodes, 0
    for meta_file in sorted((ROOT / "agents" / "zoo").glob("*/*/meta.json")):
        setting, policy = meta_file.parent.parent.name, meta_file.parent.name
        export = nodes.get(f"export/{setting}/{policy}")
        meta = json.loads(meta_file.read_text())
        if export is None:
            assert meta["method"] in ("bc", "hproxy") or setting not in SETTINGS, meta_file
            continue
        trained = nodes[export.deps[0]]
        if meta.get("seats"):  # one best response per seat: each seat's run is its node's
            assert len(meta["seats"]) == len(export.deps) == meta["n_agents"], meta_file
            for seat, (recorded, node_id) in enumerate(zip(meta["seats"], export.deps, strict=True)):
                assert node_id.endswith(f"/seat{seat}"), meta_file
                _same(f"{meta_file} seat {seat}", parsed(nodes[node_id]), recorded["train_config"], complete=True)
        if "train_config" in meta:  # sp, fcp, mep, gamma, ppo_bc: the trainer's whole config
            _same(str(meta_file), parsed(trained), meta["train_config"], complete=True)
            assert export.argv[export.argv.index("--team") + 1] == str(meta["seeds"]["team"])
            checked += 1
        if "vae" in meta:
            vae = parsed(nodes[f"gamma_vae/{setting}"])
            assert (vae.episodes, vae.chunk, vae.z_dim, vae.hidden) == (
                meta["vae"]["episodes_per_team"], meta["vae"]["chunk"], meta["vae"]["shape"]["z_dim"],
                meta["vae"]["shape"]["hidden"]), meta_file
        writer = nodes[f"distill/{setting}"] if meta["method"] == "ibts" else export  # the node that writes meta.json
        assert bool(meta.get("unstuck")) == ("--unstuck" in writer.argv), meta_file  # the zoo's play rule, as shipped
        card = (meta_file.parent / "README.md").read_text()
        reproduce = f"Reproduce: `python -m training.experiments.sweep experiments/study.toml --only {export.id}`"
        assert reproduce in card, meta_file
        pool = re.search(r"\(pool: python -m training\.algorithms\.mappo (\w+) ([^;)]*)", card)
        if pool:  # the pool's command, in the card of its best response
            flags = re.sub(r"--run-dir \S+", "", pool.group(2)).split()
            given = {flag[2:].replace("-", "_") for flag in flags if flag.startswith("--")}  # the card's own
            card_config = dataclasses.asdict(tyro.cli(MappoConfig, default=PRESETS[pool.group(1)][1], args=flags))
            pool_node = nodes[trained.deps[0]]
            assert pool_node.stage == {"fcp": "sp", "mep": "mep_pool", "gamma": "mep_pool"}[trained.stage]
            _same(f"{meta_file} pool", parsed(pool_node),
                  {k: v for k, v in card_config.items() if k in given})
            checked += 1
        if meta["method"] == "ibts":
            _same(str(meta_file), parsed(nodes[f"distill/{setting}"]),
                  {k: v for k, v in meta["distillation"]["config"].items() if k not in ("teacher", "out", "command")})
            ibts = meta["distillation"]["config"]["command"].split()  # the command the shipped bundle came from
            pool_config = parsed(nodes[f"ibts_pool/{setting}"])
            assert (pool_config.seed, pool_config.influence_lambda, pool_config.mep_lambda, pool_config.teams) == (
                200, 5.0, 0.01, 5), meta_file
            if "training.experiments.sweep" in ibts:  # made by this file's own node: the pool is the file's
                assert ibts[ibts.index("--only") + 1] == export.id, meta_file
                assert Path(meta["predictor"]["pool_run"]).parts[-2:] == ("ibts_pool", setting), meta_file
            else:  # made before the sweep, by a command that names the pool's flags
                baseline = ibts[ibts.index("--influence-baseline") + 1] if "--influence-baseline" in ibts \
                    else "classifier"
                gate = float(ibts[ibts.index("--shaping-after-score") + 1]) if "--shaping-after-score" in ibts else 0.0
                assert (pool_config.influence_baseline, pool_config.shaping_after_score) == (baseline, gate), meta_file
            seeds = [parsed(nodes[t]).seed for t in nodes if t.startswith(f"teacher/{setting}/")]
            assert seeds[0] == meta["seeds"]["train"] and seeds == list(range(201, 201 + len(seeds)))
            assert meta["env_steps"] == sum(2_992_000 for _ in seeds)  # 3M per teacher, whole updates
            teachers = [dataclasses.asdict(parsed(nodes[t])) for t in nodes if t.startswith(f"teacher/{setting}/")]
            # the same departures, in order (their words name runs whose files this test's runs root lacks)
            distill_argv = nodes[f"distill/{setting}"].argv
            unstuck = [UNSTUCK_NOTE] if "--unstuck" in distill_argv else []
            met = [TRAINING_PARTNERS_NOTE] if "--training-partners" in distill_argv else []
            kinds = [" ".join(change.split()[:2]) for change in [*outside_the_paper_by_seat(teachers), *met, *unstuck]]
            assert kinds == [" ".join(change.split()[:2]) for change in meta.get("outside_the_paper", [])], meta_file
            checked += 1
    assert checked >= 30


@pytest.mark.parametrize("file", [STUDY, SMOKE], ids=lambda p: p.name)
def test_every_node_writes_below_its_own_run_dir_or_the_zoo(file, tmp_path):
    experiment = load(file, runs=tmp_path)
    for node in experiment.nodes.values():
        assert node.run_dir == tmp_path / experiment.name / node.id
        argv = list(node.argv)
        for flag in ("--run-dir", "--out"):
            if flag in argv:
                target = Path(argv[argv.index(flag) + 1])
                assert target.is_relative_to(node.run_dir) or target == node.zoo_target, (node.id, target)
        if node.module in ("training.algorithms.mappo", "training.algorithms.best_response"):
            assert "--run-dir" in argv and "--no-progress" in argv, node.id
    if file == SMOKE:
        assert experiment.zoo == tmp_path / "smoke" / "zoo"


MINIMAL = """
name = "t"
[settings.cramped_room]
env_steps = 1000
methods = ["sp", "fcp"]
"""


@pytest.mark.parametrize(("text", "message"), [
    ("name = \"t\"\n[settings.cramped_room\n", r"not valid TOML"),
    (MINIMAL.replace('"fcp"]', '"fcp", "vdn"]'), r"unknown method 'vdn'"),
    (MINIMAL.replace("cramped_room", "cramped_kitchen"), r"unknown layout 'cramped_kitchen'"),
    (MINIMAL.replace('["sp", "fcp"]', '["fcp"]'), r"missing dependency: method 'fcp' trains on the pool of 'sp'"),
    (MINIMAL + "[settings.cramped_room.fcp]\nafter = [\"mep/cramped_room\"]\n",
     r"fcp/cramped_room: missing dependency: after = 'mep/cramped_room' names no node"),
    (MINIMAL + "[settings.cramped_room.sp]\nafter = [\"export/cramped_room/fcp\"]\n",
     r"cycle: (sp/cramped_room|fcp/cramped_room|export/cramped_room/fcp)( needs [^ ]+)+"),
    (MINIMAL + "[stages.fcp]\npool_size = 3\n",
     r"\[stages.fcp\]: unknown flag 'pool_size' for training.algorithms.best_response"),
    (MINIMAL + "[settings.cramped_room.sp]\nteams = \"five\"\n", r"teams = 'five' is not a int"),
    (MINIMAL + "[settings.cramped_room.sp]\ninfluence_baseline = \"median\"\n", r"expected one of \['classifier'"),
    (MINIMAL + "[stages.fcp]\npool_run = \"elsewhere\"\n", r"'pool_run' is set by the graph"),
    (MINIMAL + "[stages.vdn]\n", r"\[stages.vdn\]: unknown stage"),
    (MINIMAL + "[stages.fcp]\nexports = { fcp = 0 }\n", r"\[stages.fcp\]: 'exports' is for the stages \['sp'\] only"),
    (MINIMAL + "[settings.cramped_room.mep]\npool_teams = 2\n", r"not a stage of the setting's methods"),
    (MINIMAL.replace('name = "t"', 'name = "t"\nteam = 3'), r"unknown top-level key\(s\) \['team'\]"),
    (MINIMAL.replace('name = "t"', ""), r"give the experiment a name"),
    (MINIMAL + "[settings.cramped_room.sp]\ngpus = 1\n[settings.cramped_room.fcp]\ngpus = 1\n",
     r"fcp/cramped_room: gpus = 1.0, but training.algorithms.best_response runs on the CPU only"),
])
def test_bad_files_are_named(text, message, tmp_path):
    with pytest.raises(ExperimentError, match=message) as error:
        parse(text, Path("x.toml"), runs=tmp_path)
    assert str(error.value).startswith("x.toml")


def test_bad_input_exits_2_with_the_problem(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path))
    bad = tmp_path / "bad.toml"
    bad.write_text(MINIMAL.replace('["sp", "fcp"]', '["sp", "fcp", "vdn"]'))
    assert main([str(bad)]) == 2
    assert "error: " in (err := capsys.readouterr().err) and "unknown method 'vdn'" in err
    assert main([str(tmp_path / "missing.toml")]) == 2
    assert "cannot read the experiments file" in capsys.readouterr().err
    assert main([str(SMOKE), "--only", "fcp/nowhere"]) == 2
    assert "--only 'fcp/nowhere' matches no node" in capsys.readouterr().err


def test_a_cycle_among_nodes_is_named():
    def node(name, *deps):
        return Node(name, "sp", "s", "s", "m", (), Path(name), None, deps=deps)

    graph = {"a": node("a", "c"), "b": node("b", "a"), "c": node("c", "b"), "d": node("d")}
    with pytest.raises(ExperimentError, match=r"cycle: (a needs c needs b needs a|b needs a needs c needs b|"
                                              r"c needs b needs a needs c)"):
        topological(graph)
    with pytest.raises(ExperimentError, match=r"missing dependency: a needs z"):
        topological({"a": node("a", "z")})


def test_the_order_puts_dependencies_first_and_only_pulls_them_in(study):
    order = list(study.nodes)
    assert all(order.index(dep) < order.index(node.id) for node in study.nodes.values() for dep in node.deps)
    assert [n.id for n in select(study, ["fcp/pipeline_3"])] == ["sp/pipeline_3", "fcp/pipeline_3"]
    chosen = [n.id for n in select(study, ["heldout/pipeline/ibts"])]
    assert set(chosen) == {"ibts_pool/pipeline", "predictor/pipeline", "teacher_warmup/pipeline",
                           "teacher/pipeline/seat0", "teacher/pipeline/seat1", "distill/pipeline",
                           "export/pipeline/ibts", "sp/pipeline",
                           "export/pipeline/sp-heldout-3", "export/pipeline/sp-heldout-4", "heldout/pipeline/ibts"}
    assert all(chosen.index(dep) < chosen.index(n) for n in chosen for dep in study.nodes[n].deps)
    teachers = select(study, ["teacher"])  # a stage name: every teacher, with pools and predictors
    assert sum(n.stage == "teacher" for n in teachers) == 15 and {n.stage for n in teachers} == {
        "teacher", "ibts_pool", "predictor", "teacher_warmup", "hsp_pool"}  # a stage name: its nodes and what they
    # need (FC's seat-0 teacher plays HSP's teams in half of its slots)
    assert {n.setting for n in select(study, ["pipeline_3"])} == {"pipeline_3"}
    assert len(select(study, [])) == len(study.nodes)


def test_dry_run_prints_the_nodes_their_dependencies_and_commands(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path))
    assert main([str(SMOKE), "--dry-run", "--only", "fcp"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"smoke: 2 nodes, 0 done; runs in {tmp_path / 'smoke'}")
    assert "fcp/forced_coordination  [waiting for sp/forced_coordination]  1 CPU\n    after: sp/forced_coordination\n" \
        in out
    assert (f"$ python -m training.algorithms.best_response --pool-run {tmp_path}/smoke/sp/forced_coordination "
            f"--method fcp "
            f"--run-dir {tmp_path}/smoke/fcp/forced_coordination") in out
    assert "export" not in out and not (tmp_path / "smoke").exists()  # nothing was run or written


def _git(repo, *args):
    subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True)


def test_writing_the_zoo_needs_a_clean_work_tree(tmp_path):
    repo = tmp_path / "repo"
    (repo / "zoo").mkdir(parents=True)
    (repo / "code.py").write_text("x = 1\n")
    _git(repo, "init", "-q")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "add", ".")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    node = Node("export/s/sp", "export", "s", "s", "training.algorithms.export", (), tmp_path / "run", None,
                zoo=repo / "zoo",
                zoo_target=repo / "zoo" / "s" / "sp")
    (repo / "zoo" / "heldout.json").write_text("{}\n")  # what the zoo's own writers leave does not count
    check_clean(node, repo)
    (repo / "code.py").write_text("x = 2\n")
    with pytest.raises(NodeError, match=r"export/s/sp: refusing to write into .*zoo from a dirty work tree; "
                                        r"commit .* \(git status:  M code.py\)"):
        check_clean(node, repo)
    with pytest.raises(NodeError, match="dirty work tree"):  # the task refuses before it starts anything
        run_node(node, str(repo), False)
    assert list((tmp_path / "run").iterdir()) == [] and not (repo / "zoo" / "s").exists()
    check_clean(dataclasses.replace(node, zoo=tmp_path / "outside"), repo)  # a zoo outside the tree: no check


def test_a_run_made_with_other_flags_is_not_continued(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"config": {"total_env_steps": 800, "teams": 5}}))
    node = Node("sp/s", "sp", "s", "s", "training.algorithms.mappo", (), run, "done.json",
                flags={"total_env_steps": 1000, "teams": 5})
    with pytest.raises(NodeError, match=r"sp/s: .* holds a run with other flags: total_env_steps 800 \(file: 1000\)"):
        check_resumable(node)
    check_resumable(dataclasses.replace(node, flags={"total_env_steps": 800, "teams": 5}))


def _wait_for(read, what, timeout=600.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = read()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def _checkpoint_update(run: Path) -> int:
    try:
        return int(torch.load(run / "checkpoint.pt", weights_only=False)["counters"]["update"])
    except (OSError, EOFError, RuntimeError):
        return 0


def _is_dead(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] in ("Z", "X")
    except OSError:
        return True


def _read(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the trainer's death signal is Linux's")
def test_a_killed_node_resumes_on_the_next_sweep_and_finished_nodes_are_skipped(tmp_path):
    """SP pool -> FCP on a local Ray: the pool's task is killed part way; the rerun continues its run."""
    pytest.importorskip("ray")
    env = {**os.environ, "IBTS_RUNS_DIR": str(tmp_path)}
    env.pop("RAY_ADDRESS", None)
    sweep = [sys.executable, "-m", "training.experiments.sweep", str(SMOKE), "--only", "fcp", "--no-progress",
             "--cpus", "2"]
    sp, fcp = tmp_path / "smoke" / "sp" / "forced_coordination", tmp_path / "smoke" / "fcp" / "forced_coordination"
    updates = 10_000 // 200  # smoke.toml: 10k env-steps per team, 4 games x 50 steps per update

    first = subprocess.Popen(sweep, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        task = _wait_for(lambda: _read(sp / "task.json"), "the pool's task to start its trainer")
        trainer = task["trainer_pid"]
        # Freeze the trainer, then let it run in 20 ms slices until a checkpoint holds two updates: it is then
        # stopped part way through its 50 updates however fast or slow this machine is.
        os.kill(trainer, signal.SIGSTOP)
        while (stopped_at := _checkpoint_update(sp)) < 2:
            assert not (sp / "done.json").exists(), "the pool finished before it could be stopped"
            os.kill(trainer, signal.SIGCONT)
            time.sleep(0.02)
            os.kill(trainer, signal.SIGSTOP)
            time.sleep(0.05)
        assert stopped_at < updates
        os.kill(task["worker_pid"], signal.SIGKILL)  # the Ray task dies; its trainer must die with it
        _wait_for(lambda: _is_dead(trainer), "the trainer to die with its task", timeout=30)
        _, err = first.communicate(timeout=600)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert first.returncode == 1, err
    assert re.search(r"failed\s+sp/forced_coordination", err) and "skipped  fcp/forced_coordination" in err, err
    assert not (sp / "done.json").exists() and not (sp / "result.json").exists() and not (fcp / "result.json").exists()
    kept = (sp / "metrics.csv").read_text().splitlines()[:1 + stopped_at]  # the rows the checkpoint covers
    config_written = (sp / "config.json").stat().st_mtime_ns
    first_snapshot = (sp / "snapshots" / "update_00000.pt").stat().st_mtime_ns

    second = subprocess.run(sweep, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert second.returncode == 0, second.stderr
    assert "2 nodes, 0 done, 2 to run" in second.stderr
    rows = (sp / "metrics.csv").read_text().splitlines()
    # resumed, not restarted: the rows before the kill are the very same (wall times and speeds included),
    # config.json and the first snapshot were not written again, and the run went on to its whole budget
    assert rows[:len(kept)] == kept and len(rows) == 1 + updates
    assert [int(r.split(",")[0]) for r in rows[1:]] == list(range(1, updates + 1))
    assert (sp / "config.json").stat().st_mtime_ns == config_written
    assert (sp / "snapshots" / "update_00000.pt").stat().st_mtime_ns == first_snapshot
    assert (sp / "log.txt").read_text().count("# ") == 2  # two attempts, one log
    result = json.loads((sp / "result.json").read_text())
    assert result["env_steps"] == result["budget_env_steps"] == 10_000 and result["config"]["teams"] == 5
    assert result["git_commit"] not in ("", "unknown") and result["wall_time_s"] > 0
    assert "final_score" in result["scores"]
    assert json.loads((fcp / "done.json").read_text())["env_steps"] > 0 and (fcp / "result.json").exists()
    results = {path: (path.read_bytes(), path.stat().st_mtime_ns) for path in (sp / "result.json", fcp / "result.json")}

    third = subprocess.run(sweep, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert third.returncode == 0 and "2 nodes, 2 done, 0 to run" in third.stderr, third.stderr
    assert {path: (path.read_bytes(), path.stat().st_mtime_ns) for path in results} == results


def test_the_status_of_a_node_follows_its_run_dir(tmp_path):
    from training.experiments.sweep import status

    run = tmp_path / "fcp"
    node = Node("fcp/s", "fcp", "s", "s", "training.algorithms.best_response", (), run, "done.json", deps=("sp/s",),
                flags={"total_env_steps": 1000})
    assert status(node, set()) == "waiting for sp/s" and status(node, {"sp/s"}) == "ready"
    run.mkdir()
    (run / "metrics.csv").write_text("update,env_steps,score\n1,200,nan\n2,400,1.5\n")
    assert status(node, {"sp/s"}) == "resumes after update 2 (400 env-steps)"
    (run / "done.json").write_text("{}")
    assert status(node, {"sp/s"}) == "finished, result.json to write"
    (run / "result.json").write_text(json.dumps({"config": {"total_env_steps": 1000}}))
    assert status(node, {"sp/s"}) == "done"
    (run / "result.json").write_text(json.dumps({"config": {"total_env_steps": 500}}))
    assert status(node, {"sp/s"}).startswith("done with other flags")


def test_a_node_done_before_its_inputs_ran_again_says_so_and_is_not_redone_by_itself(tmp_path, capsys,
                                                                                      monkeypatch):
    from training.experiments.sweep import status
    from training.experiments.sweep_plan import outdated_inputs

    pool = Node("sp/s", "sp", "s", "s", "training.algorithms.mappo", (), tmp_path / "sp", "done.json")
    node = Node("fcp/s", "fcp", "s", "s", "training.algorithms.best_response", (), tmp_path / "fcp", "done.json",
                deps=("sp/s",), flags={"total_env_steps": 1000})
    nodes = {"sp/s": pool, "fcp/s": node}
    for run, config in ((pool.run_dir, {}), (node.run_dir, {"total_env_steps": 1000})):
        run.mkdir()
        (run / "result.json").write_text(json.dumps({"config": config}))
    os.utime(pool.run_dir / "result.json", ns=(1, 1))  # the pool finished first
    assert outdated_inputs(node, nodes) == [] and status(node, {"sp/s"}, nodes=nodes) == "done"
    (pool.run_dir / "result.json").unlink()  # the pool is to run again
    assert outdated_inputs(node, nodes) == ["sp/s"]
    (pool.run_dir / "result.json").write_text(json.dumps({"config": {}}))  # and finished after the best response
    assert status(node, {"sp/s"}, nodes=nodes) == "done before sp/s ran again (delete its result.json to redo it)"
    assert outdated_inputs(pool, nodes) == []

    # a sweep names such a node and leaves it as it is
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path / "runs"))
    smoke = load(SMOKE, runs=tmp_path / "runs")
    sp, fcp = smoke.nodes["sp/forced_coordination"], smoke.nodes["fcp/forced_coordination"]
    for run in (fcp.run_dir, sp.run_dir):  # the pool's result is the newer
        run.mkdir(parents=True)
        (run / "result.json").write_text("{}")
    os.utime(fcp.run_dir / "result.json", ns=(1, 1))
    capsys.readouterr()
    assert main([str(SMOKE), "--only", "fcp", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "warning: fcp/forced_coordination is done, but sp/forced_coordination ran again since" in err
    assert (fcp.run_dir / "result.json").read_text() == "{}"


def test_ready_nodes_are_ranked_paper_first_then_by_replicate_then_by_the_work_below_them(tmp_path):
    from training.experiments.sweep_plan import ranked, work

    fair = load(ROOT / "experiments" / "fair.toml", runs=tmp_path)
    order = ranked(fair, list(fair.nodes.values()))
    assert sorted(n.id for n in order) == sorted(fair.nodes)
    paper = [n for n in order if n.variant is None]
    variants = [n for n in order if n.variant is not None]
    assert paper and variants and order == paper + variants  # every paper node before any variant's
    assert {n.stage for n in variants} == {"fcp", "mep", "gamma", "teacher_warmup", "teacher", "distill", "evaluate"}
    scopes = list(dict.fromkeys(n.scope for n in fair.nodes.values()))
    for group in (paper, variants):  # replicate by replicate, in the file's order, within each
        assert [scopes.index(n.scope) for n in group] == sorted(scopes.index(n.scope) for n in group)
    place = {n.id: i for i, n in enumerate(order)}
    assert all(place[dep] < place[n.id] for n in order for dep in n.deps)  # a valid order to run them in
    seed0 = [n for n in paper if n.scope == "pipeline/seed0"]
    # the four pools (5 teams x 5M env-steps each, HSP's too) first; the evaluations, which nothing waits for, last
    assert {n.stage for n in seed0[:4]} == {"sp", "mep_pool", "ibts_pool", "hsp_pool"} and work(seed0[0]) == 25_000_000
    assert {n.stage for n in seed0[-len([n for n in seed0 if n.stage == "evaluate"]):]} == {"evaluate"}
    assert place["fcp/pipeline/seed0"] < place["predictor/pipeline/seed0"]  # 5M below FCP, 2.6M below it


def test_measured_wall_times_rank_a_stage_that_is_slow_per_env_step_first(tmp_path):
    """IBTS's pool has the fewest env-steps below it, but once seed 0 shows it slow, seed 1's starts first."""
    from training.experiments.sweep_plan import ranked

    fair = load(ROOT / "experiments" / "fair.toml", runs=tmp_path)
    pools = [fair.nodes[f"{stage}/pipeline/seed1"] for stage in ("ibts_pool", "sp", "mep_pool")]
    assert ranked(fair, pools)[-1].stage == "ibts_pool"  # by env-steps: 25M + 2.4M below it, 25M + 5M below the others
    for node in fair.nodes.values():
        if node.scope == "pipeline/seed0" and node.variant is None:
            node.run_dir.mkdir(parents=True)
            wall = {"ibts_pool": 9000.0, "sp": 3000.0, "mep_pool": 3000.0}.get(node.stage, 600.0)
            (node.run_dir / "result.json").write_text(json.dumps({"wall_time_s": wall}))
    assert ranked(fair, pools)[0].stage == "ibts_pool"
    (fair.nodes["mep/pipeline/seed0"].run_dir / "result.json").unlink()  # MEP's rate unknown: the trainers' mean
    assert ranked(fair, pools)[0].stage == "ibts_pool"


def _downstream(nodes: list[Node], node_id: str) -> set[str]:
    """The ids of every node that depends on `node_id`, directly or not."""
    found: set[str] = set()
    while True:
        more = {n.id for n in nodes if ({node_id} | found) & set(n.deps)} - found
        if not more:
            return found
        found |= more


def test_the_queue_starts_the_best_ready_node_on_each_free_core_and_skips_what_a_failure_blocks(tmp_path, capsys):
    """The sweep's queue on a real local Ray with fake stages: order, the core limit, failures."""
    ray = pytest.importorskip("ray")
    from training.experiments.sweep import _run_queue
    from training.experiments.sweep_plan import ranked

    smoke = load(SMOKE, runs=tmp_path)
    todo = list(smoke.nodes.values())
    fails = "mep_pool/forced_coordination"
    blocked = _downstream(todo, fails)

    @ray.remote(num_cpus=1)
    def stage(node_id: str) -> str:
        time.sleep(0.05)
        if node_id == fails:
            raise RuntimeError("the pool's trainer exited with 1")
        return node_id

    started: list[str] = []
    refs: list[object] = []

    def submit(node):
        # one core: every task started before has ended (so has every dependency), none is in flight
        _, in_flight = ray.wait(refs, num_returns=len(refs), timeout=0) if refs else ([], [])
        assert not in_flight, f"{node.id} started while another task ran on the one core"
        assert all(dep in started for dep in node.deps), f"{node.id} started before its dependencies"
        started.append(node.id)
        refs.append(stage.remote(node.id))
        return refs[-1]

    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        code = _run_queue(smoke, todo, len(todo), submit, lambda: 1.0, time.time(), progress=False)
    finally:
        ray.shutdown()
    assert code == 1
    err = capsys.readouterr().err
    assert re.search(rf"failed\s+{fails}: .*exited with 1", err)
    assert blocked and all(f"skipped  {node_id}: " in err for node_id in blocked)
    assert fails in started and not blocked & set(started)
    assert set(started) == {n.id for n in todo} - blocked
    rank = [n.id for n in ranked(smoke, todo) if n.id in started]
    assert started == rank  # on one core, a ready node never waits behind a worse one


def test_the_dry_run_estimates_the_work_left_from_the_finished_nodes(tmp_path, capsys, monkeypatch):
    from tests.training.tiny import tiny_toml
    from training.experiments.sweep_plan import estimate

    file = tmp_path / "tiny.toml"
    file.write_text(tiny_toml(seeds=(0, 1)))
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path / "runs"))
    tiny = load(file)
    nodes = tiny.nodes

    def finish(node_id: str, wall: float) -> None:
        nodes[node_id].run_dir.mkdir(parents=True)
        (nodes[node_id].run_dir / "result.json").write_text(json.dumps({"wall_time_s": wall}))

    finish("sp/forced_coordination/seed0", 100.0)
    finish("fcp/forced_coordination/seed0", 40.0)
    finish("evaluate/forced_coordination/seed0/fcp", 10.0)
    left, unknown = estimate(tiny, list(nodes.values()))
    # seed 1: its pool and FCP at seed 0's rates, its evaluations at seed 0's; seed 0's SP evaluation likewise
    assert unknown == [] and left == pytest.approx(100 + 40 + 3 * 10)
    sp1 = nodes["sp/forced_coordination/seed1"]
    sp1.run_dir.mkdir(parents=True)
    (sp1.run_dir / "metrics.csv").write_text("update,env_steps\n1,100\n2,200\n")  # a quarter of its 800 per team
    assert estimate(tiny, list(nodes.values()))[0] == pytest.approx(75 + 40 + 3 * 10)
    assert main([str(file), "--dry-run"]) == 0
    assert "5 node(s) to run: about 2 core-minutes, from the wall times of this experiment's 3 finished nodes" \
        in capsys.readouterr().out  # 75 + 40 + 3 x 10 core-seconds
    (nodes["fcp/forced_coordination/seed0"].run_dir / "result.json").unlink()
    assert estimate(tiny, list(nodes.values()))[1] == ["fcp/forced_coordination/seed0", "fcp/forced_coordination/seed1"]


def test_the_dry_run_says_what_the_paper_methods_need_before_the_variants(tmp_path, capsys, monkeypatch):
    from tests.training.tiny import tiny_toml

    file = tmp_path / "tiny.toml"
    file.write_text(tiny_toml(methods=("sp", "fcp", "fcp-warmup"), variants="""
[variants.fcp-warmup]
method = "fcp"
fcp = { warmup_env_steps = 450 }
"""))
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path / "runs"))
    tiny = load(file)
    for node_id, wall in (("sp/forced_coordination/seed0", 600.0), ("fcp/forced_coordination/seed0", 300.0),
                          ("evaluate/forced_coordination/seed0/fcp", 60.0)):
        tiny.nodes[node_id].run_dir.mkdir(parents=True)
        (tiny.nodes[node_id].run_dir / "result.json").write_text(json.dumps({"wall_time_s": wall}))
    assert main([str(file), "--dry-run"]) == 0
    # left: SP's evaluation (60 s), then the variant's FCP at FCP's rate (300 s) and its evaluation (60 s)
    assert "3 node(s) to run: about 7 core-minutes, from the wall times of this experiment's 3 finished nodes " \
           "(1 core-minute for the paper's methods, then 6 core-minutes for the variants)" in capsys.readouterr().out


def test_a_second_sweep_of_a_running_experiment_is_refused_and_names_the_first(tmp_path, capsys, monkeypatch):
    from tests.training.tiny import tiny_toml
    from training.experiments.sweep import _hold_experiment, running_sweep

    file = tmp_path / "tiny.toml"
    file.write_text(tiny_toml())
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path / "runs"))
    tiny = load(file)
    assert running_sweep(tiny) is None
    first = _hold_experiment(tiny)  # as the first sweep holds it, for as long as it runs
    assert first is not None
    try:
        assert _hold_experiment(tiny) is None
        assert running_sweep(tiny)["pid"] == os.getpid()
        assert main([str(file)]) == 3  # refused before any Ray starts or any node runs
        err = capsys.readouterr().err
        assert f"another sweep is running tiny (pid {os.getpid()} on " in err and "kill <pid>" in err
        assert not any(node.run_dir.exists() for node in tiny.nodes.values())
        assert main([str(file), "--dry-run"]) == 0
        assert f"note: another sweep is running tiny (pid {os.getpid()}" in capsys.readouterr().out
    finally:
        os.close(first)
    assert running_sweep(tiny) is None  # the lock ends with its holder; the file left behind holds nothing
    second = _hold_experiment(tiny)
    assert second is not None
    os.close(second)


def test_a_result_records_the_stages_own_wall_time_when_an_earlier_task_ran_it(tmp_path):
    """A stage that finished before its result.json was written (a killed sweep, a hand run) keeps its time."""
    from tests.training.tiny import tiny_toml

    tiny = parse(tiny_toml(), tmp_path / "tiny.toml", runs=tmp_path)
    node = tiny.nodes["evaluate/forced_coordination/seed0/fcp"]
    node.run_dir.mkdir(parents=True)
    (node.run_dir / "evaluation.json").write_text(json.dumps({"partners": {"greedy": {"mean": 12.5}},
                                                              "wall_time_s": 29.0}))
    result = run_node(node, str(ROOT), False)
    assert result["wall_time_s"] == 29.0 and result["task_seconds"] < 29.0 and result["scores"] == {"greedy": 12.5}
    assert json.loads((node.run_dir / "result.json").read_text())["wall_time_s"] == 29.0


@pytest.mark.skipif(not Path("/proc/self/autogroup").exists(), reason="Linux autogroup only")
def test_a_detached_sweep_gives_its_scheduling_group_its_niceness():
    """Under autogroup, `nice` ranks only within a session: a sweep leading its own session renices its group."""
    code = ("from training.experiments.sweep import yield_as_niced as y; print(y()); "
            "print(open('/proc/self/autogroup').read())")
    run = [sys.executable, "-c", code]
    detached = subprocess.run(["nice", "-n", "7", *run], cwd=ROOT, capture_output=True, text=True, timeout=120,
                              start_new_session=True)
    assert detached.returncode == 0, detached.stderr
    niceness = min(19, os.nice(0) + 7)
    assert detached.stdout.split("\n")[0] == "True" and detached.stdout.rstrip().endswith(f"nice {niceness}")
    # in the test's own session the group also holds other processes: left alone
    inside = subprocess.run(["nice", "-n", "7", *run], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert inside.returncode == 0 and inside.stdout.split("\n")[0] == "False", inside.stderr
    unniced = subprocess.run(run, cwd=ROOT, capture_output=True, text=True, timeout=120, start_new_session=True)
    assert unniced.stdout.split("\n")[0] == str(os.nice(0) > 0)  # a sweep at nice 0 keeps its group at 0


def test_until_leaves_what_would_not_finish_in_time_and_starts_the_next_best_that_would(tmp_path, capsys):
    """`--until`: a ready node expected to run past the deadline stays for a later sweep, with its dependents."""
    ray = pytest.importorskip("ray")
    from training.experiments.sweep import _run_queue

    smoke = load(SMOKE, runs=tmp_path)
    todo = list(smoke.nodes.values())
    late = "mep_pool/forced_coordination"
    after = _downstream(todo, late)

    @ray.remote(num_cpus=1)
    def stage(node_id: str) -> str:
        return node_id

    started: list[str] = []

    def submit(node):
        started.append(node.id)
        return stage.remote(node.id)

    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        code = _run_queue(smoke, todo, len(todo), submit, lambda: 1.0, time.time(), progress=False,
                          fits=lambda node: "about 90 min, and 20 min are left" if node.id == late else None)
    finally:
        ray.shutdown()
    assert code == 0
    err = capsys.readouterr().err
    assert f"later    {late}: about 90 min, and 20 min are left" in err
    assert set(started) == {n.id for n in todo} - after - {late} and after
    assert f"{1 + len(after)} node(s) left for a later sweep, as they would not finish in time: {late}" in err


def test_a_node_fits_the_deadline_by_the_time_its_stage_took_before(tmp_path):
    from datetime import datetime, timedelta

    from tests.training.tiny import tiny_toml
    from training.experiments.sweep_plan import fits_by

    tiny = parse(tiny_toml(seeds=(0, 1)), tmp_path / "tiny.toml", runs=tmp_path)
    sp0, sp1 = tiny.nodes["sp/forced_coordination/seed0"], tiny.nodes["sp/forced_coordination/seed1"]
    now = datetime(2026, 12, 17, 12, 0)
    fits = fits_by(tiny, now + timedelta(minutes=30), clock=lambda: now)
    assert fits(sp1) is None  # no SP pool has finished: nothing to go by, it starts
    sp0.run_dir.mkdir(parents=True)
    (sp0.run_dir / "result.json").write_text(json.dumps({"wall_time_s": 3600.0}))
    assert fits(sp1) == "about 60 min, and 30 min are left before 12:30"
    sp1.run_dir.mkdir(parents=True)
    (sp1.run_dir / "metrics.csv").write_text("update,env_steps\n1,400\n2,600\n")  # 600 of its 800 per team done
    assert fits(sp1) is None  # a quarter left: 15 min
    assert fits_by(tiny, now, clock=lambda: now)(sp1) == "2026-12-17 12:00 has passed"


def test_a_bad_until_is_named(capsys):
    assert main([str(SMOKE), "--dry-run", "--until", "noon"]) == 2
    assert "--until 'noon': give HH:MM or an ISO date and time" in capsys.readouterr().err


PER_SEAT = """
name = "t"
[settings.forced_coordination]
env_steps = 200_000
methods = ["sp", "fcp", "mep", "ibts"]
[settings.forced_coordination.mep]
per_seat = [{ own_seat_only = true, pool_teams = 2 }, { warmup_env_steps = 400, warmup_partners = "self" }]
[settings.forced_coordination.teacher]
per_seat = [{ steer_alpha = 0.05 }, {}]
"""


def test_a_per_seat_recipe_trains_a_run_per_seat_and_exports_them_as_one_policy(tmp_path):
    """`per_seat`: one best-response node per seat with its entry's flags; the export reads every seat's run."""
    experiment = parse(PER_SEAT, tmp_path / "t.toml", runs=tmp_path)
    seat0, seat1 = experiment.nodes["mep/forced_coordination/seat0"], experiment.nodes["mep/forced_coordination/seat1"]
    assert "mep/forced_coordination" not in experiment.nodes
    assert (seat0.flags["pool_teams"], "warmup_env_steps" in seat0.flags) == (2, False)
    assert ["--seat", "0"] == list(seat0.argv[seat0.argv.index("--seat"):][:2]) and "--seat" not in seat1.argv
    assert seat1.flags["warmup_partners"] == "self" and seat1.flags["total_env_steps"] == 200_000
    export = experiment.nodes["export/forced_coordination/mep"]
    assert export.deps == (seat0.id, seat1.id) and "--run" not in export.argv
    assert [export.argv[i + 1] for i, a in enumerate(export.argv) if a == "--seat-run"] == [
        str(seat0.run_dir), str(seat1.run_dir)]
    assert tyro.cli(ExportConfig, args=list(export.argv)).seat_run == [str(seat0.run_dir), str(seat1.run_dir)]
    teachers = [experiment.nodes[f"teacher/forced_coordination/seat{s}"] for s in (0, 1)]
    assert teachers[0].flags["steer_alpha"] == 0.05 and "steer_alpha" not in teachers[1].flags
    assert "teacher/forced_coordination/seat0/seat0" not in experiment.nodes


@pytest.mark.parametrize(("table", "message"), [
    ("per_seat = [{}]", r"per_seat = \[\{\}\], expected a list of one table of flags per seat \(2 for"),
    ("per_seat = [{}, { pool_size = 3 }]", r"per_seat\[1\]: unknown flag 'pool_size'"),
    ("per_seat = [{ seat = 1 }, {}]", r"per_seat\[0\]: 'seat' is set by the graph"),
    ("per_seat = [{ own_seat_only = 1 }, {}]", r"own_seat_only = 1 is not a bool"),
])
def test_a_bad_per_seat_recipe_is_named(table, message, tmp_path):
    text = MINIMAL.replace("cramped_room", "forced_coordination") + f"[settings.forced_coordination.fcp]\n{table}\n"
    with pytest.raises(ExperimentError, match=message):
        parse(text, tmp_path / "t.toml", runs=tmp_path)


def test_a_per_seat_recipe_is_refused_in_a_setting_with_seeds(tmp_path):
    text = MINIMAL + "seeds = [0]\n[settings.cramped_room.fcp]\nper_seat = [{}, {}]\n"
    with pytest.raises(ExperimentError, match="per_seat is for settings without seeds"):
        parse(text, tmp_path / "t.toml", runs=tmp_path)
