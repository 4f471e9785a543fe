"""Session 23: an evaluation CLI with the unstuck rule exempting STAY for trained policies (tried, not kept).

BC models keep Carroll et al.'s rule. The measurements: `unstuck-except-stay.{md,json}` (the partner check) and
`unstuck-except-stay-heldout.json` (held out, on a copy of the zoo).

    python results/partners/candidates/scripts/s23-stay-exempt.py partner_check --out /tmp/stayok-check
    python results/partners/candidates/scripts/s23-stay-exempt.py heldout --zoo /tmp/zoo-b --layout pipeline
"""

import sys

import tyro

import agents.checkpoints as checkpoints
from agents.bc import BCAgent
from overcooked.enums import Action
from training.evaluation import heldout, partner_check

rule = checkpoints.MLPPolicyAgent.stuck_actions


def stuck_actions(self: checkpoints.MLPPolicyAgent) -> set[int]:
    banned = rule(self)
    return banned if isinstance(self, BCAgent) else banned - {int(Action.STAY)}


checkpoints.MLPPolicyAgent.stuck_actions = stuck_actions  # type: ignore[method-assign]
command, sys.argv = sys.argv[1], [sys.argv[0], *sys.argv[2:]]
if command == "heldout":
    sys.exit(heldout.main(tyro.cli(heldout.HeldoutConfig)))
sys.exit(partner_check.main(tyro.cli(partner_check.PartnerCheckConfig)))
