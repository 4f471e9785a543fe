"""The experiment graph: settings and stages from a TOML file, the method registry, and the sweep that runs them.

`experiment.load` builds the graph (`nodes`, `stages`, `wiring`, `variants`); `methods` is the registry that every
place naming methods reads; `sweep` runs the graph as Ray tasks with resume and archives (`sweep_plan`, `archive`);
`budgets` checks that methods compared fairly had equal env-steps.
"""
