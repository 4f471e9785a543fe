"""Named variants: a method's best-response stage once more, with extra flags, on the method's own pools."""

import dataclasses
import json
import re
from pathlib import Path

import pytest
import tyro

from overcooked.layouts import get_layout
from tests.training.tiny import tiny_toml
from training.algorithms.best_response import BestResponseConfig
from training.algorithms.distill import DistillConfig
from training.evaluation.fair_eval import EvaluationConfig
from training.evaluation.fair_report import collect, render
from training.experiments.budgets import budget_problems, budget_table, method_budgets
from training.experiments.experiment import ExperimentError, load, parse, select
from training.experiments.methods import derived_seed
from training.experiments.variants import describe_flags

ROOT = Path(__file__).resolve().parents[2]
FAIR = ROOT / "experiments" / "fair.toml"
METHODS = '["sp", "fcp", "mep", "gamma", "ibts"]'
VARIANTS = ["fcp-warmup", "mep-warmup", "gamma-warmup", "ibts-warmup"]
WARMUP = """
[variants.fcp-warmup]
method = "fcp"
description = "FCP, its first 40% of env-steps with uniformly random partners (outside the paper)"

[variants.mep-warmup]
method = "mep"
mep = { warmup_env_steps = 2_000_000 }

[variants.gamma-warmup]
method = "gamma"
gamma = { warmup_env_steps = 2_000_000 }

[variants.ibts-warmup]
method = "ibts"
teacher = { warmup_env_steps = 974_400 }

[settings.pipeline.variants]
fcp-warmup = { fcp = { warmup_env_steps = 2_000_000 } }

[settings.forced_coordination_3.variants]
fcp-warmup = { fcp = { warmup_env_steps = 1_200_000 } }
mep-warmup = { mep = { warmup_env_steps = 1_200_000 } }
gamma-warmup = { gamma = { warmup_env_steps = 1_200_000 } }
ibts-warmup = { teacher = { warmup_env_steps = 374_400 } }
"""
"""The warm-up variants of every best response: 40% of each best-response node's budget, per setting."""


WITH_VARIANTS = '["sp", "fcp", "mep", "gamma", "ibts", ' + ", ".join(f'"{v}"' for v in VARIANTS) + "]"


def paper_only() -> str:
    """experiments/fair.toml without its named variants: the paper's five methods alone."""
    text = FAIR.read_text()
    start, end = text.index("# ---- named variants"), text.index("# ---- the settings where")
    text = text[:start] + text[end:]
    start, end = text.index("# ---- HSP"), text.index("[stages.evaluate]")  # a method outside the paper
    outside = (r',\s*"(?:(?:[a-z]+-)?(?:warmup-)?hsp|[a-z]+-self(?:play|warmup)|ibts-warmup-gentle|'  # the other
               r'ibts-shared-warmup|ibts-hsp-own|[a-z]+-(?:randstart|noise|shuffle|warmup-noisy))"')  # variants' names
    text = re.sub(outside, "", text[:start] + text[end:])
    text = re.sub(r"\n\[settings\.[a-z_0-9]+\.variants\][^\n]*\n(?:[^\n\[]+\n)*", "\n", text)
    assert text.count(f"methods = {WITH_VARIANTS}") == 2 and "variants" not in text.split("# ---- the settings")[1]
    return text.replace(f"methods = {WITH_VARIANTS}", f"methods = {METHODS}")


def with_variants(extra: str = WARMUP, methods: str = WITH_VARIANTS) -> str:
    return paper_only().replace(f"methods = {METHODS}", f"methods = {methods}") + extra


@pytest.fixture
def fair(tmp_path):
    return parse(paper_only(), FAIR, runs=tmp_path)


def test_the_shipped_file_runs_the_warmup_variants_of_every_method(tmp_path, varied):
    """experiments/fair.toml's variants are the ones these tests describe (WARMUP), node for node."""
    shipped = load(FAIR, runs=tmp_path)
    # HSP and the variants that play its pool (tests/training/test_mixed_pool.py) or copies of their learner
    # (tests/training/test_self_copy.py)
    others = ("-hsp", "-hsp-own", "-selfplay", "-selfwarmup", "-gentle", "-shared-warmup", "-randstart", "-noise",
              "-shuffle", "-warmup-noisy")
    hsp = {node_id for node_id, node in shipped.nodes.items() if node.stage in ("hsp_pool", "hsp")
           or node_id.endswith("/hsp") or (node.variant or "").endswith(others)}
    assert [n for n in shipped.nodes if n not in hsp] == list(varied.nodes)
    for node_id, node in varied.nodes.items():
        assert (node.command, node.deps, node.flags) == (shipped.nodes[node_id].command,
                                                         shipped.nodes[node_id].deps,
                                                         shipped.nodes[node_id].flags), node_id


@pytest.mark.parametrize(("suffix", "flag", "value"), [("-randstart", "--random-starts", "0.3"),
                                                       ("-noise", "--partner-noise", "0.3"),
                                                       ("-shuffle", "--counter-shuffle", "0.1")])
def test_the_fc3_variants_are_their_method_with_one_flag_only(tmp_path, suffix, flag, value):
    """fair.toml's *-randstart, *-noise and *-shuffle nodes: the method's own best response plus one flag (FC-3)."""
    shipped = load(FAIR, runs=tmp_path)
    variants = {node_id: node for node_id, node in shipped.nodes.items() if (node.variant or "").endswith(suffix)
                and node.stage in ("mep", "gamma", "teacher")}
    assert len(variants) == 3 * (1 + 1 + 3)  # three seeds of MEP, GAMMA and IBTS's three teachers
    for node_id, node in variants.items():
        assert node.setting == "forced_coordination_3", node_id
        plain = shipped.nodes[node_id.replace(f"/{node.variant}", "")]
        argv, base = list(node.argv), list(plain.argv)
        at = argv.index(flag)
        assert argv[at + 1] == value
        del argv[at:at + 2]
        run = argv.index("--run-dir") + 1
        assert argv[run] == base[run].replace(plain.id.split("/", 1)[1], node.id.split("/", 1)[1])
        argv[run] = base[run]
        assert argv == base, node_id


@pytest.fixture
def varied(tmp_path):
    return parse(with_variants(), FAIR, runs=tmp_path)


def parsed(node):
    config = {"training.algorithms.best_response": BestResponseConfig, "training.algorithms.distill": DistillConfig,
              "training.evaluation.fair_eval": EvaluationConfig}[node.module]
    return tyro.cli(config, args=list(node.argv))


def test_the_paper_methods_nodes_are_untouched_by_variants(fair, varied):
    """Every node of the file without variants is there, with the same id, command, dependencies and flags."""
    for node_id, node in fair.nodes.items():
        other = varied.nodes[node_id]
        assert (other.command, other.deps, other.flags, other.variant) == (node.command, node.deps, node.flags, None)
    added = {node_id for node_id in varied.nodes if node_id not in fair.nodes}
    assert all(varied.nodes[node_id].variant in VARIANTS for node_id in added)
    assert list(fair.nodes) == [n for n in varied.nodes if n in fair.nodes]  # the same order, variants after
    assert budget_problems(varied) == []


def test_a_variant_runs_its_methods_best_response_on_its_pools_with_its_flags_only(varied):
    nodes = varied.nodes
    for setting, budget in (("pipeline", 5_000_000), ("forced_coordination_3", 3_000_000)):
        n_agents = get_layout(setting).n_agents
        for seed in (0, 1, 2):
            scope = f"{setting}/seed{seed}"
            seats = [f"seat{s}" for s in range(n_agents)]
            expected = {"fcp-warmup": {f"fcp/{scope}/fcp-warmup": f"fcp/{scope}"},
                        "mep-warmup": {f"mep/{scope}/mep-warmup": f"mep/{scope}"},
                        "gamma-warmup": {f"gamma/{scope}/gamma-warmup": f"gamma/{scope}"},
                        "ibts-warmup": {**{f"teacher/{scope}/ibts-warmup/{s}": f"teacher/{scope}/{s}" for s in seats},
                                        f"distill/{scope}/ibts-warmup": f"distill/{scope}"}}
            for variant, pairs in expected.items():
                pairs[f"evaluate/{scope}/{variant}"] = f"evaluate/{scope}/{variant.split('-')[0]}"
                assert {n for n, node in nodes.items() if node.variant == variant and node.scope == scope} == set(pairs)
                for ours, theirs in pairs.items():
                    mine, base = nodes[ours], nodes[theirs]
                    # the pools are the method's own, in the same replicate; the variant's own nodes chain
                    pools = [dep for dep in base.deps if nodes[dep].variant is None and dep not in pairs.values()]
                    assert [d for d in mine.deps if d not in pairs] == pools, ours
                    assert all(nodes[d].variant in (None, variant) for d in mine.deps)
                    a, b = dataclasses.asdict(parsed(mine)), dataclasses.asdict(parsed(base))
                    differ = {k for k in a if a[k] != b[k]}
                    if mine.stage in ("fcp", "mep", "gamma", "teacher"):  # the same seed: only its flag differs
                        assert differ == {"run_dir", "warmup_env_steps"}, ours
                        share = base.budget_env_steps if mine.stage == "teacher" else budget
                        assert a["warmup_env_steps"] == 0.4 * share and a["seed"] == b["seed"]
                    elif mine.stage == "distill":  # of its own teachers, into its own bundle
                        assert differ == {"teacher", "out", "command"}
                        assert a["command"].endswith(f"--only distill/{scope}/ibts-warmup")
                    else:  # played as its method, from its own run, in the same games
                        assert differ == {"policy", "out"}
                        assert a["method"] == b["method"] and a["seed"] == derived_seed(seed, "evaluate")
                        trained = nodes[mine.deps[0]].run_dir
                        assert a["policy"] == str(trained / "bundle" if variant == "ibts-warmup" else trained)
                    assert mine.run_dir == varied.runs / ours
    assert not any(node.variant for node in nodes.values() if node.stage in ("sp", "mep_pool", "gamma_vae",
                                                                               "ibts_pool", "predictor"))


def test_a_variant_is_a_method_of_its_own_in_the_budgets(varied, tmp_path):
    budgets = method_budgets(varied)["forced_coordination_3/seed2"]
    assert list(budgets) == ["sp", "fcp", "mep", "gamma", "ibts", *VARIANTS]
    assert budgets["ibts-warmup"].stage == {**{f"teacher/forced_coordination_3/seed2/ibts-warmup/seat{s}": 936_000
                                               for s in range(3)}, "distill/forced_coordination_3/seed2/ibts-warmup":
                                            192_000}
    assert budgets["ibts"].total == budgets["ibts-warmup"].total == 3_000_000
    assert budgets["gamma-warmup"].pool == "mep_pool/forced_coordination_3/seed2"
    table = budget_table(varied, {"pipeline/seed0"})  # what --dry-run prints, in columns
    assert "\n    sp           best-response stage none;" in table
    assert "\n    gamma-warmup best-response stage 5,000,000; pool 5,000,000 per team (mep_pool/" in table
    shorter = "mep = { warmup_env_steps = 2_000_000, total_env_steps = 4_000_000 }"
    unequal = parse(with_variants(WARMUP.replace("mep = { warmup_env_steps = 2_000_000 }", shorter)), FAIR,
                    runs=tmp_path)
    problems = budget_problems(unequal)  # its own flag: in both settings, every seed
    assert len(problems) == 6 and all(re.match(r"(pipeline|forced_coordination_3)/seed\d: the best-response stages "
                                               r"differ: .*; mep [35],000,000;.* mep-warmup 4,000,000; gamma-warmup", p)
                                      for p in problems), problems


def test_only_a_variant_selects_its_nodes_and_the_pools_they_need(varied):
    chosen = {node.id for node in select(varied, ["gamma-warmup"])}
    scopes = [f"{s}/seed{k}" for s in ("pipeline", "forced_coordination_3") for k in (0, 1, 2)]
    assert chosen == {f"{stage}/{scope}{tail}" for scope in scopes for stage, tail in (
        ("mep_pool", ""), ("gamma_vae", ""), ("gamma", "/gamma-warmup"), ("sp", ""), ("evaluate", "/gamma-warmup"))}
    assert {n.id for n in select(varied, ["*/pipeline/seed1/ibts-warmup*"])} == {
        "ibts_pool/pipeline/seed1", "predictor/pipeline/seed1", "teacher/pipeline/seed1/ibts-warmup/seat0",
        "teacher/pipeline/seed1/ibts-warmup/seat1", "distill/pipeline/seed1/ibts-warmup", "sp/pipeline/seed1",
        "evaluate/pipeline/seed1/ibts-warmup"}


ONE = """
[variants.v]
method = "fcp"
fcp = { warmup_env_steps = 1 }
"""


@pytest.mark.parametrize(("extra", "methods", "message"), [
    (ONE.replace("warmup_env_steps", "warmup_steps"), "v", r"fair.toml: \[variants.v\].fcp: unknown flag "
                                                           r"'warmup_steps' for training.algorithms.best_response"),
    (ONE.replace("= 1 }", "= 1.5 }"), "v", r"\[variants.v\].fcp: warmup_env_steps = 1.5 is not a int"),
    (ONE.replace('"fcp"', '"vdn"'), "v", r"\[variants.v\]: method = 'vdn': a variant varies one of the paper's"),
    (ONE.replace('"fcp"', '"sp"'), "v", r"method = 'sp': .* \(SP has no best-response stage to vary\)"),
    (ONE + "sp = { teams = 3 }\n", "v", r"\[variants.v\]: 'sp' is not a stage of fcp: a variant of fcp sets "
                                        r"flags of fcp only"),
    (ONE.replace('"fcp"', '"ibts"').replace("fcp = ", "ibts_pool = "), "v",
     r"'ibts_pool' is a pool stage of ibts, which a variant shares and never varies: a variant of ibts sets flags "
     r"of teacher_warmup, teacher, distill only"),
    (ONE.replace('"fcp"', '"gamma"').replace("fcp = ", "gamma_vae = "), "v", r"'gamma_vae' is a pool stage"),
    (ONE.replace('"fcp"', '"ibts"').replace("fcp = ", "predictor = "), "v", r"'predictor' is a pool stage"),
    (ONE.replace("warmup_env_steps = 1", "cpus = 2"), "v", r"\[variants.v\].fcp: 'cpus' is read by the sweep"),
    (ONE.replace("warmup_env_steps = 1", "seed = 5"), "v", r"\[variants.v.fcp\]: seed = 5, but the setting has "
                                                           r"seeds"),
    (ONE.replace("warmup_env_steps = 1", "run_dir = \"x\""), "v", r"'run_dir' is set by the graph"),
    (ONE.replace("fcp = { warmup_env_steps = 1 }", ""), "v", r"\[settings.pipeline\].variants.v: variant 'v' sets "
                                                             r"no flag of fcp here: it would train fcp itself"),
    (ONE.replace("[variants.v]", "[variants.mep]"), "mep", r"\[variants.mep\]: a variant needs a name of its own"),
    (ONE.replace("[variants.v]", "[variants.sp-heldout-9]"), "sp-heldout-9", r"a variant needs a name of its own"),
    (ONE.replace("[variants.v]", '[variants."a b"]'), "a b", r"a variant's name may hold letters"),
    (ONE + "descripton = \"x\"\n", "v", r"unknown key 'descripton' \(a variant of fcp takes description, method, "
                                         r"partner_pool, and tables of flags of fcp\)"),
    (ONE, "w", r"\[settings.pipeline\]: unknown method 'w' \(methods: .*; variants of the file: v\)"),
    (ONE + "[settings.pipeline.variants.w]\nfcp = { epochs = 2 }\n", "v",
     r"\[settings.pipeline\].variants.w: not a variant among the setting's methods"),
    (ONE + "[settings.pipeline.variants.v]\nmep = { epochs = 2 }\n", "v",
     r"\[settings.pipeline\].variants.v: 'mep' is not a stage of fcp"),
    (ONE.replace("[variants.v]", "[variants.sp2]"), "sp2", None),
])
def test_bad_variants_are_named(tmp_path, extra, methods, message):
    text = with_variants(extra, methods=f'["sp", "fcp", "mep", "gamma", "ibts", "{methods}"]')
    if message is None:  # a variant named as a policy the SP stage exports
        text = text.replace('exports = { sp = 0,', 'exports = { sp = 0, sp2 = 1,')
        message = r"variant 'sp2' has the name of a policy the SP stage exports"
    with pytest.raises(ExperimentError, match=message) as error:
        parse(text, FAIR, runs=tmp_path)
    assert str(error.value).startswith(str(FAIR))


def test_a_variant_needs_its_method_and_seeds(tmp_path):
    without_fcp = with_variants(ONE, methods='["sp", "mep", "v"]')
    with pytest.raises(ExperimentError, match=r"\[settings.pipeline\]: missing dependency: variant 'v' varies 'fcp' "
                                              r"and trains on its pools; add 'fcp' to methods"):
        parse(without_fcp, FAIR, runs=tmp_path)
    unseeded = 'name = "t"\n[settings.cramped_room]\nmethods = ["sp", "fcp", "v"]\n' + ONE
    with pytest.raises(ExperimentError, match=r"\[settings.cramped_room\]: variant\(s\) \['v'\] in a setting without "
                                              r"seeds: variants are compared over seeds"):
        parse(unseeded, Path("t.toml"), runs=tmp_path)
    parse(unseeded.replace('"fcp", "v"', '"fcp"'), Path("t.toml"), runs=tmp_path)  # defined, unused: fine
    held = with_variants(ONE.replace("warmup_env_steps = 1", "pool_teams = 4"), methods='["sp", "fcp", "v"]')
    with pytest.raises(ExperimentError, match=r"sp-heldout-3 is team 3 of the SP pool, which v trains with "
                                              r"\(pool_teams = 4\): not a held-out partner"):
        parse(held, FAIR, runs=tmp_path)


def _write(path: Path, payload: dict) -> None:
    path.mkdir(parents=True, exist_ok=True)
    (path / "result.json").write_text(json.dumps(payload))


def test_the_report_shows_a_variant_after_the_methods_with_its_note(varied, fair):
    setting = varied.settings["pipeline"]
    assert list(setting.policies) == ["sp", "fcp", "mep", "gamma", "ibts", *VARIANTS]
    assert setting.policies["ibts-warmup"] == "ibts" and setting.variants["fcp-warmup"].flags == {
        "fcp": {"warmup_env_steps": 2_000_000}}
    partners = list(setting.partners)
    for seed in (0, 1):
        scope = f"pipeline/seed{seed}"
        _write(varied.runs / f"sp/{scope}", {"env_steps": 4_992_000, "wall_time_s": 1000.0})
        _write(varied.runs / f"fcp/{scope}", {"env_steps": 4_982_400, "wall_time_s": 70.0})  # not the variant's
        _write(varied.runs / f"fcp/{scope}/fcp-warmup", {"env_steps": 4_982_400, "wall_time_s": 80.0 + seed})
        _write(varied.runs / f"evaluate/{scope}/fcp-warmup", {"scores": dict.fromkeys(partners, 10.0 + seed)})
    summary = collect(varied, setting)
    row = summary["policies"]["fcp-warmup"]
    assert row["method"] == "fcp" and row["seeds_finished"] == [0, 1]
    assert row["per_seed"]["1"]["stage_env_steps"] == 4_982_400 and row["per_seed"]["1"]["wall_time_s"] == 1081.0
    assert row["partners"]["greedy"]["mean"] == 10.5 and row["budget"] == {"pool_per_team": 5_000_000,
                                                                           "stage": 5_000_000}
    assert summary["variants"]["ibts-warmup"] == {"method": "ibts", "description": "",
                                                  "flags": {"teacher": {"warmup_env_steps": 974_400}}}
    table = render(json.loads(json.dumps(summary)))
    rows = [line.split(" | ")[0] for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    assert rows == ["| method", "| sp", "| fcp", "| mep", "| gamma", "| ibts", *(f"| {v}" for v in VARIANTS)]
    assert table.splitlines()[9].startswith("| fcp-warmup | 2/3 (partial) | 4,992,000 | 4,982,400 | 0.30 | 10.5 ± 0.5")
    assert ("* fcp-warmup: fcp with fcp warmup_env_steps = 2,000,000. FCP, its first 40% of env-steps with uniformly "
            "random partners (outside the paper)\n") in table
    assert "* ibts-warmup: ibts with teacher warmup_env_steps = 974,400\n" in table
    assert "variants" not in collect(fair, fair.settings["pipeline"])  # a file without variants: as it was
    assert describe_flags({"distill": {"epochs": 3}, "teacher": {"steer_alpha": 0.25}}) == (
        "distill epochs = 3; teacher steer_alpha = 0.25")


TINY = tiny_toml(methods=("sp", "fcp", "fcp-warmup"), variants="""
[variants.fcp-warmup]
method = "fcp"
description = "half of it with random partners"
fcp = { warmup_env_steps = 450 }
""")


def test_a_tiny_variant_trains_on_its_methods_pool_and_is_evaluated_and_reported(tmp_path):
    """The SP pool, then the FCP variant on it and its evaluation, each run as the sweep's task runs it."""
    from training.experiments.sweep import run_node

    experiment = parse(TINY, tmp_path / "tiny.toml", runs=tmp_path)
    chosen = select(experiment, ["evaluate/*/fcp-warmup"])
    assert [node.id for node in chosen] == ["sp/forced_coordination/seed0", "fcp/forced_coordination/seed0/fcp-warmup",
                                            "evaluate/forced_coordination/seed0/fcp-warmup"]
    results = [run_node(node, str(ROOT), False) for node in chosen]
    trained = json.loads((chosen[1].run_dir / "config.json").read_text())["config"]
    assert (trained["warmup_env_steps"], trained["seed"], trained["pool_run"]) == (450, 10, str(chosen[0].run_dir))
    assert results[1]["env_steps"] == 900 and set(results[2]["scores"]) == {"sp-heldout-3", "greedy"}
    summary = collect(experiment, experiment.settings["forced_coordination"])
    rows = summary["policies"]
    assert rows["fcp-warmup"]["seeds_finished"] == [0] and rows["fcp"]["seeds_finished"] == []
    table = render(summary)
    assert "| fcp-warmup | 1/1 | 800 | 900 |" in table
    assert "* fcp-warmup: fcp with fcp warmup_env_steps = 450. half of it with random partners\n" in table
