"""Training: the agents the study deploys, and the evidence that they are good teammates.

Four layers, each importing only those below it (`lint-imports` checks it):

* `training.evaluation`: what we learn about trained agents: held-out partners, the partner check, the paper's
  evaluations, the fair report over seeds, diagnostics, and the results pages they refill.
* `training.experiments`: the experiment graph: a TOML file's settings and stages, the method registry
  (`training.experiments.methods`), the sweep that runs the graph on Ray, budgets and archives.
* `training.algorithms`: the trainers (MAPPO and its MEP, HSP and influence terms; best responses; GAMMA's VAE;
  IBTS's predictor, teachers and distillation; behaviour cloning), the one rollout loop and partner pools they
  share, and the export of a run as a policy directory with its card.
* `training.evaluate` (scores of agent specs in games) and `training.tracking` (run directories, configs, git,
  metrics): used by every layer above.
"""
