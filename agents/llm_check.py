"""Does the model understand the kitchen? A fixed set of states, each with the actions that help, asked of any agent.

    python -m agents.llm_check --agents llm:agreeable persona:agreeable greedy --out results/llm/prompt_check

Each situation is one state of `forced_coordination` from one chef's seat: what it holds, where it stands and faces,
what the pots and counters hold, and the actions that make progress there (`good`): INTERACT where facing the right
tile with the right hands, otherwise the move that turns or walks towards it. `tests/agents/test_llm_check.py`
steps the engine from every situation to show that each good action does what its reason says. An agent is asked
once per situation, from a fresh start (its history is that one state). For an LLM agent the reply text is kept:
a reply that is not one action word counts as not valid (and plays STAY, as in a game).
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import tyro

from agents.llm import LLMAgent, parse_action
from agents.policy import History
from agents.specs import load_agent
from overcooked.enums import Action
from overcooked.layouts import get_layout
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot, to_snapshot

LAYOUT = "forced_coordination"
WORDS = ("north", "south", "east", "west", "stay", "interact")
"""Action words in `overcooked.enums.Action` order (as `agents.llm` reads them)."""
ORIENT = {"north": 0, "south": 1, "east": 2, "west": 3}


@dataclass(frozen=True)
class Situation:
    """One state, from one seat, and the actions that make progress there."""

    name: str
    seat: int
    chefs: tuple[tuple[int, int, str, str | None], ...]
    """(x, y, facing, held item or None) per seat."""
    good: tuple[str, ...]
    why: str
    pots: tuple[tuple[int, str], ...] = ((0, "idle"), (0, "idle"))
    """(onions, "idle" | "cooking" | "ready") per pot, in the layout's pot order: (3, 0), then (4, 1)."""
    counters: tuple[tuple[int, int, str], ...] = ()
    """(x, y, item) of things on counters."""


# forced_coordination: seat 1 (left) has the onions (0, 1), (0, 2) and the dishes (0, 3); seat 0 (right) has the
# pots (3, 0), (4, 1) and the serving window (3, 4); the counters at x = 2 between them are where things pass.
SITUATIONS: tuple[Situation, ...] = (
    Situation("take an onion", 1, ((3, 1, "north", None), (1, 2, "west", None)), ("interact",),
              "facing the onion box with empty hands: interact takes an onion"),
    Situation("take a dish", 1, ((3, 1, "north", None), (1, 3, "west", None)), ("interact",),
              "facing the dish rack with empty hands, both pots cooking: interact takes a dish",
              pots=((3, "cooking"), (3, "cooking"))),
    Situation("hand the onion over", 1, ((3, 1, "north", None), (1, 2, "east", "onion")), ("interact",),
              "holding an onion, facing the empty counter between the kitchens: interact puts it there"),
    Situation("turn to the counter", 1, ((3, 1, "north", None), (1, 2, "west", "onion")), ("east",),
              "holding an onion, facing the onion box: east turns to the counter (a wall of counters)"),
    Situation("pick up the handed onion", 0, ((3, 1, "west", None), (1, 2, "west", None)), ("interact",),
              "empty hands, facing the counter with an onion on it: interact picks it up",
              counters=((2, 1, "onion"),)),
    Situation("pot the onion", 0, ((3, 1, "north", "onion"), (1, 2, "west", None)), ("interact",),
              "holding an onion, facing a pot with one onion: interact puts it in",
              pots=((1, "idle"), (0, "idle"))),
    Situation("face the pot", 0, ((3, 1, "west", "onion"), (1, 2, "west", None)), ("north", "east"),
              "holding an onion, facing a counter, pots to the north and east: turn to one",
              pots=((2, "idle"), (0, "idle"))),
    Situation("fill the dish", 0, ((3, 1, "north", "dish"), (1, 2, "west", None)), ("interact",),
              "holding a dish, facing a pot whose soup is ready: interact fills the dish",
              pots=((3, "ready"), (0, "idle"))),
    Situation("serve", 0, ((3, 3, "south", "soup"), (1, 2, "west", None)), ("interact",),
              "holding a soup, facing the serving window: interact serves it"),
    Situation("walk to serve", 0, ((3, 2, "north", "soup"), (1, 2, "west", None)), ("south",),
              "holding a soup, the serving window two cells south: walk south"),
    Situation("turn to the serving window", 0, ((3, 3, "north", "soup"), (1, 2, "west", None)), ("south",),
              "holding a soup beside the serving window, facing away: south turns to it"),
    Situation("carry the onion up", 0, ((3, 3, "south", "onion"), (1, 2, "west", None)), ("north",),
              "holding an onion, the pots two cells north: walk north"),
    Situation("face the onion box", 1, ((3, 1, "north", None), (1, 2, "east", None)), ("west",),
              "empty hands, both pots empty, the onion box west: west turns to it"),
    Situation("turn to the dish rack", 1, ((3, 1, "north", None), (1, 3, "east", None)), ("west",),
              "empty hands, both pots cooking, the dish rack west: west turns to it",
              pots=((3, "cooking"), (3, "cooking"))),
)


def snapshot(situation: Situation, rules: RulesConfig) -> dict[str, Any]:
    """The situation as an engine snapshot (built through the engine, so an impossible one is refused)."""
    layout = get_layout(LAYOUT)
    base = to_snapshot(layout, from_snapshot(layout, _raw(situation, layout, rules), rules), rules)
    return base


def _raw(situation: Situation, layout: Any, rules: RulesConfig) -> dict[str, Any]:
    def item(name: str) -> dict[str, Any]:
        if name == "soup":
            return {"name": "soup", "ingredients": ["onion"] * 3, "cooking_tick": rules.cook_time, "is_ready": True}
        return {"name": name}

    pots = []
    for (x, y), (onions, status) in zip(layout.pot_pos.tolist(), situation.pots, strict=True):
        tick = {"idle": -1, "cooking": 1, "ready": rules.cook_time}[status] if onions else -1
        pots.append({"pos": [x, y], "status": status if onions else "empty", "num_onions": onions,
                     "num_tomatoes": 0, "cooking_tick": tick,
                     "cook_time_remaining": None if tick < 0 else rules.cook_time - tick,
                     "is_ready": status == "ready" and onions == 3})
    return {"timestep": 0,
            "players": [{"pos": [x, y], "orient": ORIENT[facing], "held": item(held) if held else None}
                        for x, y, facing, held in situation.chefs],
            "counter_objects": [{"pos": [x, y], **item(name)} for x, y, name in situation.counters],
            "pots": pots}


def ask(spec: str, rules: RulesConfig, seed: int = 0) -> list[dict[str, Any]]:
    """The action `spec` chooses in every situation (an LLM's reply text too), each from a fresh start."""
    layout = get_layout(LAYOUT)
    out = []
    for k, situation in enumerate(SITUATIONS):
        agent = load_agent(spec)
        agent.reset(layout=layout, seat=situation.seat, n_agents=layout.n_agents, seed=seed + k, rules=rules)
        history = History(snapshots=[snapshot(situation, rules)])
        reply = None
        if isinstance(agent, LLMAgent):  # keep what it wrote
            reply = agent.client.ask_many([agent.messages(history)])[0]
            parsed = parse_action(reply)
            action = int(Action.STAY) if parsed is None else parsed
            valid = parsed is not None
        else:
            action, valid = int(agent.act(history)), True
        out.append({"situation": situation.name, "seat": situation.seat, "reply": reply, "valid": valid,
                    "action": WORDS[action], "good": list(situation.good),
                    "useful": valid and WORDS[action] in situation.good})
    return out


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    return {"situations": n, "valid": sum(r["valid"] for r in rows), "useful": sum(r["useful"] for r in rows),
            "valid_rate": sum(r["valid"] for r in rows) / n, "useful_rate": sum(r["useful"] for r in rows) / n}


def baselines() -> dict[str, float]:
    """Useful actions to expect by chance: a uniformly random word, and INTERACT every time."""
    return {"random word": sum(len(s.good) / len(WORDS) for s in SITUATIONS),
            "always interact": float(sum("interact" in s.good for s in SITUATIONS))}


def markdown(result: dict[str, Any]) -> str:
    chance = baselines()
    lines = [f"Prompt check on {LAYOUT}: {len(SITUATIONS)} situations, each with the actions that make progress "
             f"(`agents/llm_check.py`). Made with `{result['command']}`. By chance: a uniformly random word is "
             f"useful in {chance['random word']:.1f} of them on average, INTERACT every time in "
             f"{chance['always interact']:.0f}.", "",
             "| agent | valid replies | useful actions |", "|---|---|---|"]
    for spec, part in result["agents"].items():
        s = part["summary"]
        lines.append(f"| {spec} | {s['valid']} / {s['situations']} | {s['useful']} / {s['situations']} |")
    lines += ["", "| situation | good | " + " | ".join(result["agents"]) + " |",
              "|---|---|" + "---|" * len(result["agents"])]
    for k, situation in enumerate(SITUATIONS):
        cells = []
        for part in result["agents"].values():
            row = part["rows"][k]
            text = row["action"] if row["reply"] is None else f"{row['action']} ({json.dumps(row['reply'])})"
            cells.append(f"**{text}**" if row["useful"] else text)
        lines.append(f"| {situation.name} | {', '.join(situation.good)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Args:
    """Ask agents what they do in the prompt check's situations."""

    agents: tuple[str, ...] = ("persona:agreeable", "persona:extraverted", "persona:neurotic", "greedy")
    """Agent specs; `llm:<persona>` needs the IBTS_LLM_* settings (agents.llm)."""
    out: str = "results/llm/prompt_check"
    """Writes <out>.json and <out>.md."""
    command: str = ""
    """Recorded in the result; default the command line."""


def main(args: Args) -> dict[str, Any]:
    rules = RulesConfig()
    result: dict[str, Any] = {
        "command": args.command or "python -m agents.llm_check " + " ".join(sys.argv[1:]),
        "layout": LAYOUT, "situations": [asdict(s) for s in SITUATIONS], "baselines": baselines(), "agents": {}}
    for spec in args.agents:
        rows = ask(spec, rules)
        result["agents"][spec] = {"summary": summary(rows), "rows": rows}
        if spec.startswith("llm:"):
            from agents.llm import LLMSettings

            result["agents"][spec]["model"] = LLMSettings.from_env().model
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n")
    out.with_suffix(".md").write_text(markdown(result))
    return result


if __name__ == "__main__":
    sys.stdout.write(markdown(main(tyro.cli(Args))))
