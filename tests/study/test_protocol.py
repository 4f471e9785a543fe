import dataclasses

import pytest

from study.protocol import (
    DEMO_CONFIG,
    PAPER_CONFIG,
    ConfigError,
    Phase,
    Progress,
    agent_problem,
    blocking_reason,
    load_config,
    next_phase,
    phases,
)


def demo_text():
    return DEMO_CONFIG.read_text()


def _in_2h1a(text, old, new):
    """Replace `old` in the 2h1a condition's part of a config only."""
    head, mark, tail = text.partition("[conditions.2h1a]")
    assert old in tail
    return head + mark + tail.replace(old, new, 1)


@pytest.mark.parametrize("path", [DEMO_CONFIG, PAPER_CONFIG])
def test_shipped_configs_validate_with_every_agent_loading(path):
    config = load_config(path, agent_check=agent_problem)
    assert set(config.conditions) == {"1h1a", "2h1a"} and config.partner_labels == ("MEP", "GAMMA", "IBTS")


def test_paper_config_follows_the_protocol():
    config = load_config(PAPER_CONFIG)
    assert config.horizon == 400
    assert config.conditions["1h1a"].layouts == ("forced_coordination", "pipeline", "asymmetric_advantages")
    assert config.conditions["2h1a"].layouts == ("forced_coordination_3", "pipeline_3", "asymmetric_advantages_3")
    assert {c.target_n for c in config.conditions.values()} == {10}
    assert config.conditions["1h1a"].seat_of_ai("pipeline") == 1
    assert config.conditions["2h1a"].seat_of_ai("pipeline_3") == 2


@pytest.mark.parametrize("edit, expected", [
    (lambda t: t.replace('"forced_coordination", "pipeline"', '"forced_coordination_3", "pipeline"', 1),
     "conditions.1h1a.layouts: 'forced_coordination_3' has 3 seats; this condition needs 2"),
    (lambda t: t.replace('"pipeline", "asymmetric_advantages"]\ntarget',
                         '"kitchen_9", "asymmetric_advantages"]\ntarget'),
     "conditions.1h1a.practice_layouts: unknown layout 'kitchen_9'"),
    (lambda t: _in_2h1a(t, 'IBTS = "agents/zoo/{layout}/ibts"', 'IBTS = "agents/zoo/{layout}/nothing"'),
     "conditions.2h1a.partners.IBTS on forced_coordination_3: unknown agent spec"),
    (lambda t: t.replace('GAMMA = "agents/zoo/{layout}/gamma"', 'GAMMA = "agents/zoo/pipeline/mep"', 1),
     "conditions.1h1a.partners.GAMMA on forced_coordination: agents/zoo/pipeline/mep: trained for 'pipeline'"),
    (lambda t: _in_2h1a(t, 'IBTS = "agents/zoo/{layout}/ibts"', 'TOM = "greedy"'), "conditions.2h1a.partners: labels"),
    (lambda t: t.replace('"nasa_tlx"]\n\n[conditions.1h1a.partners]',
                         '"nasa_tlx", "big_six"]\n\n[conditions.1h1a.partners]'),
     "conditions.1h1a.after_block: unknown instrument 'big_six'"),
    (lambda t: t.replace('after_block = ["team_effectiveness", "nasa_tlx"]',
                         'after_block = ["team_effectiveness_teammate"]'), "asks about a human teammate"),
    (lambda t: t.replace("n_humans = 1", "n_humans = 1\nai_seat = {pipeline = 5}"),
     "conditions.1h1a.ai_seat.pipeline: seat 5 does not exist"),
    (lambda t: t.replace('horizon = 60\n', 'horizon = "long"\n', 1), "horizon: Input should be a valid integer"),
    (lambda t: t.replace("seed = 7", "seed = 7\ncolour = 'red'"), "colour: Unexpected keyword argument"),
    (lambda t: t.replace('partial = "DEMO-PARTIAL"', 'partial = "DEMO-DONE"'), "completion_codes: complete, no_match"),
    (lambda t: t.replace('kind = "choice"\noptions = ["Woman", "Man", "Non-binary", "Prefer not to say"]',
                         'kind = "choice"'), "demographics.gender: a choice question needs options"),
    (lambda t: t + "\n[oops", "not valid TOML"),
    (lambda t: t.replace("stale_s = 10", "stale_s = 10\ngrace_s = -1"), "grace_s: must be between 0 and 3600 s"),
    (lambda t: t.replace("stale_s = 10", "stale_s = 10\ngrace_s = 7200"), "grace_s: must be between 0 and 3600 s"),
    (lambda t: t.replace("stale_s = 10", "stale_s = 10\ngrace_s = 'soon'"), "grace_s: Input should be a valid number"),
])
def test_validation_names_what_is_wrong(edit, expected):
    with pytest.raises(ConfigError) as error:
        load_config(edit(demo_text()), agent_check=agent_problem)
    assert any(expected in problem for problem in error.value.problems), error.value.problems


def test_every_problem_is_reported_at_once():
    text = demo_text().replace('"forced_coordination", "pipeline"', '"nowhere", "pipeline"', 1).replace(
        "n_humans = 2", "n_humans = 3")
    with pytest.raises(ConfigError) as error:
        load_config(text)
    assert len(error.value.problems) >= 2


def test_phase_sequences_follow_the_protocol():
    config = load_config(DEMO_CONFIG)
    one = [p.name for p in phases(config, "1h1a")]
    assert one[:4] == ["consent", "demographics", "instructions", "practice"]
    assert one[4:9] == ["game:1:1", "game:1:2", "game:1:3", "questionnaire:1:team_effectiveness",
                        "questionnaire:1:nasa_tlx"]
    assert one[-3:] == ["questionnaire:final:mini_ipip", "final", "complete"]
    assert sum(name.startswith("game:") for name in one) == 9
    two = [p.name for p in phases(config, "2h1a")]
    assert two[4] == "waiting" and "questionnaire:3:team_effectiveness_teammate" in two
    bare = dataclasses.replace(config, demographics=(), final_questions=())
    assert "demographics" not in [p.name for p in phases(bare, "1h1a")]


def test_phase_transitions_obey_the_completion_rules():
    sequence = (Phase("consent"), Phase("waiting"), Phase("game", block=0, game=0, layout="pipeline"),
                Phase("questionnaire", block=0, instrument="nasa_tlx"), Phase("complete"))
    with pytest.raises(ValueError, match="consent has not been given"):
        next_phase(sequence, 0, Progress())
    assert next_phase(sequence, 0, Progress(has_consented=True)) == 1
    assert blocking_reason(sequence[1], Progress()) == "no teammate yet"
    assert next_phase(sequence, 1, Progress(is_matched=True)) == 2
    assert blocking_reason(sequence[2], Progress()) == "the game is not finished"
    assert next_phase(sequence, 2, Progress(is_game_finished=True)) == 3
    assert "mental" in blocking_reason(sequence[3], Progress(missing_answers=("mental",)))
    with pytest.raises(ValueError, match="complete"):
        next_phase(sequence, 4, Progress())


def test_the_grace_period_defaults_to_the_server_and_can_be_set():
    assert load_config(demo_text()).grace_s is None
    assert load_config(demo_text().replace("stale_s = 10", "stale_s = 10\ngrace_s = 45")).grace_s == 45


def test_an_llm_partner_in_a_config_needs_the_llm_settings(monkeypatch):
    for name in ("IBTS_LLM_MODEL", "IBTS_LLM_BASE_URL", "IBTS_LLM_CACHE"):
        monkeypatch.delenv(name, raising=False)
    text = DEMO_CONFIG.read_text().replace('MEP = "agents/zoo/{layout}/mep"', 'MEP = "llm:agreeable"')
    with pytest.raises(ConfigError, match="llm:agreeable.*IBTS_LLM_MODEL is not set"):
        load_config(text, agent_check=agent_problem)
    monkeypatch.setenv("IBTS_LLM_MODEL", "m")
    monkeypatch.setenv("IBTS_LLM_BASE_URL", "http://127.0.0.1:9/v1")  # not reached: loading asks nothing
    assert load_config(text, agent_check=agent_problem).conditions["1h1a"].partners["MEP"] == "llm:agreeable"
