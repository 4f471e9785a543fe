"""HSP (hidden-utility self-play, Yu et al., ICLR 2023): a best response to a pool of hidden-utility teams.

Each team of the pool values the engine's events by weights of its own (`training.algorithms.hidden_utility`); the best
response plays the pool's final teams.

A named method outside the paper (docs/partners.md). Where HSP's biased partners earn their hidden utility
alone, ours earn it on top of the task reward; and the best response meets the biased pool only, not an MEP
pool beside it.
"""

from __future__ import annotations

from training.experiments.methods.base import Method
from training.experiments.methods.mep import pool_then_final_teams
from training.experiments.stages import BEST_RESPONSE_WIRED, PER_SEAT, POOL_WIRED, Stage

pools, best_response = pool_then_final_teams("hsp_pool", "hsp")
"""The hidden-utility pool `hsp_pool/<s>`, then `hsp/<s>` on its final teams."""

METHOD = Method(
    name="hsp", label="HSP", colour="#8c564b", pool="hsp_pool", best_response=("hsp",), pools=pools,
    wire=best_response, in_paper=False,
    stages={"hsp_pool": Stage("training.algorithms.mappo", "MappoConfig", POOL_WIRED, "done.json", budget=True,
                              gpu=True,
                              seed_offset=300, sweep_keys=frozenset({"preset"})),
            "hsp": Stage("training.algorithms.best_response", "BestResponseConfig", BEST_RESPONSE_WIRED, "done.json",
                         budget=True, seed_offset=310, sweep_keys=PER_SEAT)})
