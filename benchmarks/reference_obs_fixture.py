"""Build tests/data/reference_obs.npz: overcooked-ai's lossless_state_encoding of trace states.

Run with the reference venv (see benchmarks/make_ref_venv.sh):

    .venv-ref/bin/python benchmarks/reference_obs_fixture.py

overcooked-ai (PyPI 1.1.0) is used here as a test-time reference only.  For each sampled
state of the 2-player engine traces it stores, for sample i:
    grid_{i}      JSON string of the header grid rows (digits = player start cells)
    snapshot_{i}  JSON string of the trace state dict, exactly as in the trace
    obs_{i}       uint8 (2, 26, H, W) = reference obs[player] ([x, y, channel]) -> [channel, y, x]
plus `count` (number of samples) and `meta` (JSON string describing the source).
"""

from __future__ import annotations

import argparse
import gzip
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from overcooked_ai_py.mdp.actions import Direction
from overcooked_ai_py.mdp.overcooked_mdp import (
    ObjectState,
    OvercookedGridworld,
    OvercookedState,
    PlayerState,
    SoupState,
)

ROOT = Path(__file__).resolve().parent.parent
TRACES = ROOT / "tests" / "data" / "engine-traces"
LAYOUTS = ("cramped_room", "asymmetric_advantages", "forced_coordination", "pipeline")
HORIZON = 400
EVERY = 10  # take every 10th step record
# Extra timesteps per episode: 360 is the last non-urgent one (400 - 360 = 40, not < 40),
# 361 the first urgent one, 400 the final state.
EXTRA_TIMESTEPS = (360, 361, 400)

Json = dict[str, Any]


def read_trace(layout: str) -> tuple[Json, list[Json]]:
    """Header and the step records of one trace."""
    with gzip.open(TRACES / f"{layout}.jsonl.gz", "rt") as f:
        lines = [json.loads(line) for line in f]
    return lines[0], [r for r in lines[1:] if r["type"] == "step"]


def make_mdp(header: Json) -> OvercookedGridworld:
    params = dict(header["mdp_params"])
    # PyPI 1.1.0 has no `old_dynamics` flag (the traces came from GitHub HEAD, which does);
    # 1.1.0 would silently forward it into Recipe.configure, so drop it explicitly.  The
    # encoding does not depend on the dynamics; only cook_time (via Recipe) matters here.
    params.pop("old_dynamics", None)
    return OvercookedGridworld.from_grid(header["grid"], params)


def make_soup(pos: tuple[int, int], ingredients: list[str], cooking_tick: int) -> SoupState:
    # Ingredients must be ObjectStates at the soup's position; pass a fresh list (the
    # constructor's default `ingredients=[]` is a shared mutable).
    return SoupState(pos, [ObjectState(n, pos) for n in ingredients], cooking_tick)


def make_object(pos: tuple[int, int], d: Json) -> ObjectState:
    if d["name"] == "soup":
        return make_soup(pos, d["ingredients"], d["cooking_tick"])
    return ObjectState(d["name"], pos)


def make_state(snap: Json) -> OvercookedState:
    players = []
    for p in snap["players"]:
        pos = tuple(p["pos"])
        held = None if p["held"] is None else make_object(pos, p["held"])
        players.append(PlayerState(pos, Direction.INDEX_TO_DIRECTION[p["orient"]], held))
    objects: dict[tuple[int, int], ObjectState] = {}
    for o in snap["counter_objects"]:
        objects[tuple(o["pos"])] = make_object(tuple(o["pos"]), o)
    for pot in snap["pots"]:
        if pot["status"] == "empty":  # an empty pot has no soup object at all
            continue
        ings = ["onion"] * pot["num_onions"] + ["tomato"] * pot["num_tomatoes"]
        objects[tuple(pot["pos"])] = make_soup(tuple(pot["pos"]), ings, pot["cooking_tick"])
    return OvercookedState(players, objects, timestep=snap["timestep"])


def check_state(mdp: OvercookedGridworld, state: OvercookedState, snap: Json) -> None:
    """Assert the reference state's to_dict()-level facts match the trace snapshot."""
    d = state.to_dict()
    assert d["timestep"] == snap["timestep"]
    for rp, tp in zip(d["players"], snap["players"], strict=True):
        assert rp["position"] == tuple(tp["pos"])
        assert Direction.DIRECTION_TO_INDEX[rp["orientation"]] == tp["orient"]
        held = rp["held_object"]
        assert (held and held["name"]) == (tp["held"] and tp["held"]["name"])
        if held is not None:
            assert held["position"] == rp["position"]
        if held is not None and held["name"] == "soup":
            assert held["is_ready"] == tp["held"]["is_ready"]
            assert sorted(i["name"] for i in held["_ingredients"]) == sorted(tp["held"]["ingredients"])
    ref_objs = {o["position"]: o for o in d["objects"]}
    pots = set(mdp.get_pot_locations())
    want = {tuple(o["pos"]): o["name"] for o in snap["counter_objects"]}
    want.update({tuple(p["pos"]): "soup" for p in snap["pots"] if p["status"] != "empty"})
    assert {k: o["name"] for k, o in ref_objs.items()} == want
    for o in snap["counter_objects"]:
        assert tuple(o["pos"]) not in pots
    for p in snap["pots"]:
        assert tuple(p["pos"]) in pots
        if p["status"] == "empty":
            continue
        soup = state.objects[tuple(p["pos"])]
        names = soup.ingredients
        assert (names.count("onion"), names.count("tomato")) == (p["num_onions"], p["num_tomatoes"])
        assert soup._cooking_tick == p["cooking_tick"]
        status = "ready" if soup.is_ready else "cooking" if soup.is_cooking else "idle"
        assert status == p["status"] and soup.is_ready == p["is_ready"], (status, p)
        if p["cook_time_remaining"] is not None:
            assert soup.cook_time_remaining == p["cook_time_remaining"]


def select(steps: list[Json]) -> Iterator[Json]:
    """Every EVERY-th step record, the EXTRA_TIMESTEPS states, and the first counter soup."""
    seen_counter_soup = False
    for k, r in enumerate(steps):
        s = r["state"]
        counter_soup = any(o["name"] == "soup" for o in s["counter_objects"])
        if k % EVERY == 0 or s["timestep"] in EXTRA_TIMESTEPS or (counter_soup and not seen_counter_soup):
            seen_counter_soup |= counter_soup
            yield s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "tests" / "data" / "reference_obs.npz")
    args = ap.parse_args()

    arrays: dict[str, Any] = {}  # Any: mypy matches **arrays against savez's allow_pickle: bool
    i = 0
    per_layout: dict[str, int] = {}
    for layout in LAYOUTS:
        header, steps = read_trace(layout)
        assert header["num_players"] == 2
        mdp = make_mdp(header)
        grid_json = json.dumps(header["grid"])
        n0 = i
        for snap in select(steps):
            state = make_state(snap)
            check_state(mdp, state, snap)
            # Reference returns one int array per player, shape (width, height, 26) = [x, y, c].
            per_player = mdp.lossless_state_encoding(state, horizon=HORIZON)
            obs = np.stack([np.transpose(o, (2, 1, 0)) for o in per_player])  # -> [p, c, y, x]
            assert obs.shape == (2, 26, header["height"], header["width"])
            assert obs.min() >= 0 and obs.max() <= 255, (obs.min(), obs.max())
            arrays[f"obs_{i}"] = obs.astype(np.uint8)
            arrays[f"grid_{i}"] = np.array(grid_json)
            arrays[f"snapshot_{i}"] = np.array(json.dumps(snap, separators=(",", ":")))
            i += 1
        per_layout[layout] = i - n0
    meta = {
        "source": "overcooked-ai==1.1.0 (PyPI) OvercookedGridworld.lossless_state_encoding",
        "horizon": HORIZON,
        "obs_layout": "[player, channel, y, x]",
        "per_layout": per_layout,
    }
    arrays["count"] = np.array(i)
    arrays["meta"] = np.array(json.dumps(meta))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, **arrays)
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes, {i} samples: {per_layout})")


if __name__ == "__main__":
    main()
