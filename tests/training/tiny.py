"""The tiny seeded experiment that the fair-comparison and variant tests train: seconds a node.

An SP pool of four smoke-preset teams on forced_coordination (teams 0-2 for FCP, team 3 the held-out
partner), FCP on it, and an evaluate stage; the tests choose the seeds, partners, methods and variants.
"""

from __future__ import annotations


def tiny_toml(*, seeds: tuple[int, ...] = (0,), methods: tuple[str, ...] = ("sp", "fcp"),
              partners: tuple[str, ...] = ("greedy",), variants: str = "") -> str:
    """The file's text; `variants` is TOML of `[variants.<name>]` tables, placed before the setting."""
    quoted = ", ".join(f'"{name}"' for name in methods)
    listed = ", ".join(f'"{name}"' for name in partners)
    return f"""
name = "tiny"
zoo = "{{runs}}/zoo"
equal_budgets = true

[defaults]
threads = 1

[stages.sp]
preset = "smoke"
teams = 4
total_env_steps = 800
exports = {{ sp = 0, "sp-heldout-3" = 3 }}

[stages.fcp]
pool_teams = 3
rollout_steps = 50
games_per_slot = 1
hidden = 16
minibatch = 100
epochs = 1

[stages.evaluate]
episodes = 1
partners = [{listed}]
{variants}
[settings.forced_coordination]
env_steps = 900
seeds = [{", ".join(map(str, seeds))}]
methods = [{quoted}]
"""
