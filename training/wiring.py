"""The wiring of each method's chain of stages: how a setting's tables become `Node`s.

Each method is a fixed chain of stages (the wiring is code, the numbers are data):
* `sp`: the self-play pool `sp/<s>` (`training.mappo`); its teams export as `sp`, `sp-heldout-3`, ...;
* `fcp`: a best response `fcp/<s>` to the SP pool's first teams (needs `sp`);
* `mep`: the MEP pool `mep_pool/<s>`, then its best response `mep/<s>`;
* `gamma`: the VAE `gamma_vae/<s>` on the MEP pool, then the best response `gamma/<s>` (needs `mep`);
* `ibts`: the pool `ibts_pool/<s>`, the predictor `predictor/<s>`, one teacher `teacher/<s>/seat<i>` per
  seat, the student bundle `distill/<s>`;
* `ppo_bc`: a best response `ppo_bc/<s>` to the behaviour-cloned human model in the zoo.
Every policy then gets `export/<s>/<name>` (into the zoo) and `heldout/<s>/<name>` (`training.heldout`).
Extra pools (`pool/<s>/<name>`) and a population comparison (`ablation/<s>`) serve ablations.

A setting with `seeds = [...]` is built once per seed, as replicates: `<s>` is then `<setting>/seed<k>`,
every stage's seed is derived from k, and instead of exports each policy gets `evaluate/<s>/<name>`
(`training.fair_eval`), straight from its run. What each stage runs and takes is `training.stages`.
A named variant (`[variants.<name>]`, `training.variants`) listed in such a setting's methods adds its
method's best-response nodes once more, with its flags and its name: `fcp/<s>/<variant>`,
`teacher/<s>/<variant>/seat<i>`, `distill/<s>/<variant>`, `evaluate/<s>/<variant>`, on the method's pools.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents.specs import AgentSpecError, load_agent
from overcooked.layouts import get_layout
from overcooked.rules import RulesConfig
from training.mappo import PRESETS as MAPPO_PRESETS
from training.mappo import MappoConfig
from training.nodes import POOL_RUNS, Node, Setting, scope_id
from training.stages import (
    HELDOUT_PARTNER,
    HUMAN_PROXY,
    METHODS,
    NAME,
    NEEDS,
    ONLY_FOR,
    PARTNERS,
    REPLICATE_STRIDE,
    SEED_OFFSETS,
    SETTING_KEYS,
    STAGES,
    SWEEP_KEYS,
    ExperimentError,
    check_flag,
    derived_seed,
    distill_env_steps,
    stage_default,
    to_flags,
)
from training.variants import Variant, parse_variants, setting_variants


def table_of(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ExperimentError(f"{where}: expected a table, got {value!r}")
    return value


@dataclass(frozen=True)
class Scope:
    """Where the builder is: a setting, its layout, and the replicate (None for a setting without seeds)."""

    setting: str
    layout: str
    n_agents: int
    replicate: int | None = None

    @property
    def id(self) -> str:
        return scope_id(self.setting, self.replicate)


class Builder:
    """Turns the file's tables into nodes, one setting (and replicate) at a time."""

    def __init__(self, data: dict[str, Any], file: Path, runs: Path, zoo: Path, repo: Path) -> None:
        self.file, self.runs, self.zoo, self.repo = file, runs, zoo, repo
        self.defaults = table_of("defaults", data.get("defaults", {}))
        self.recipes = table_of("stages", data.get("stages", {}))
        for stage in self.recipes:
            if stage not in STAGES:
                raise ExperimentError(f"{file}: [stages.{stage}]: unknown stage (stages: {', '.join(STAGES)})")
        shown = file.relative_to(repo) if file.is_relative_to(repo) else file
        self.sweep_command = f"python -m training.sweep {shown}"
        self.variants = parse_variants(file, data.get("variants", {}))
        self.nodes: list[Node] = []
        self.afters: dict[str, list[str]] = {}
        self.settings: dict[str, Setting] = {}

    def resolve(self, scope: Scope, stage: str, table: dict[str, Any], budget: int | None,
                where: str, variant: Variant | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
        """(trainer flags, sweep keys) of a stage: defaults < budget < [stages.X] < the setting's table < a variant's.

        A variant's flags are those of `in_setting`: its own, then the setting's for it. In a replicate the
        stage's seed is derived (`derived_seed`), the same for a variant's stage as for its method's; a seed
        from the file is refused there.
        """
        spec = STAGES[stage]
        fields = {f.name for f in dataclasses.fields(spec.options)}
        flags = {k: v for k, v in self.defaults.items() if k in fields}
        if spec.budget and budget is not None:
            flags["total_env_steps"] = budget
        sweep: dict[str, Any] = {}
        recipe = table_of(f"[stages.{stage}]", self.recipes.get(stage, {}))
        sources = [(f"[stages.{stage}]", recipe), (where, table)]
        if variant is not None:
            sources.append((f"[variants.{variant.name}.{stage}]", variant.table(stage)))
        for source, values in sources:
            for key, value in values.items():
                if key in SWEEP_KEYS:
                    if stage not in ONLY_FOR.get(key, {stage}):
                        raise ExperimentError(f"{self.file}: {source}: {key!r} is for the stages "
                                              f"{sorted(ONLY_FOR[key])} only")
                    sweep[key] = value
                else:
                    check_flag(f"{self.file}: {source}", spec, key, value)
                    flags[key] = value
        if scope.replicate is not None and "seed" in fields:
            for source, values in [("[defaults]", self.defaults), *sources]:
                if "seed" in values:
                    raise ExperimentError(f"{self.file}: {source}: seed = {values['seed']!r}, but the setting has "
                                          f"seeds = [...]: every stage's seed is derived from the replicate's "
                                          f"({REPLICATE_STRIDE} * seed + {SEED_OFFSETS[stage]} for {stage}); "
                                          "remove it")
            flags["seed"] = derived_seed(scope.replicate, stage)
        return flags, sweep

    def sets(self, stage: str, table: dict[str, Any], key: str, variant: Variant | None = None) -> bool:
        """Whether the file itself sets a flag of a stage ([defaults], [stages.X], the setting's or the variant's)."""
        own = variant.table(stage) if variant is not None else {}
        return any(key in values for values in (self.defaults, self.recipes.get(stage, {}), table, own))

    def add(self, scope: Scope, stage: str, table: dict[str, Any], budget: int | None, *,
            wiring: dict[str, Any], deps: list[str], suffix: str = "", where: str = "",
            flags_extra: dict[str, Any] | None = None, variant: Variant | None = None) -> Node:
        """Make the node of one stage of one setting (or replicate): `<stage>/<scope>[/<variant>][/<suffix>]`."""
        spec = STAGES[stage]
        node_id = "/".join([stage, scope.id, *([variant.name] if variant else []), *([suffix] if suffix else [])])
        flags, sweep = self.resolve(scope, stage, table, budget, where or f"[settings.{scope.setting}.{stage}]",
                                    variant)
        flags.update(flags_extra or {})
        run_dir = self.runs / node_id
        fields = {f.name for f in dataclasses.fields(spec.options)}
        prefix = []
        if spec.options is MappoConfig:
            preset = sweep.get("preset", "study")
            if preset not in MAPPO_PRESETS:
                raise ExperimentError(f"{self.file}: {node_id}: preset {preset!r}, expected one of "
                                      f"{list(MAPPO_PRESETS)}")
            prefix = [preset]
            wiring = {"layout": scope.layout, **wiring}
        if "run_dir" in fields:  # every trainer writes its run into the node's own directory, never a default
            wiring = {**wiring, "run_dir": str(run_dir), "progress": False}
        gpus = float(sweep.get("gpus", 0))
        if gpus and not spec.gpu:
            raise ExperimentError(f"{self.file}: {node_id}: gpus = {gpus}, but {spec.module} runs on the CPU only")
        node = Node(id=node_id, stage=stage, setting=scope.setting, layout=scope.layout, module=spec.module,
                    argv=tuple(prefix + to_flags(wiring) + to_flags(flags)), run_dir=run_dir, marker=spec.marker,
                    deps=tuple(deps), cpus=float(sweep.get("cpus", flags.get("threads", 1))), gpus=gpus,
                    budget_env_steps=flags.get("total_env_steps") if spec.budget else None, flags=flags,
                    replicate=scope.replicate, variant=variant.name if variant else None)
        after = sweep.get("after", [])
        if not isinstance(after, list) or not all(isinstance(a, str) for a in after):
            raise ExperimentError(f"{self.file}: {node_id}: after = {after!r}, expected a list of node ids")
        self.afters[node_id] = after
        self.nodes.append(node)
        return node

    def stage(self, scope: Scope, stage: str, table: dict[str, Any], budget: int | None, **kwargs: Any) -> Node:
        """`add` one stage of a method with the setting's table of that stage ([settings.<s>.<stage>])."""
        where = f"[settings.{scope.setting}.{stage}]"
        return self.add(scope, stage, table_of(where, table.get(stage, {})), budget, **kwargs)

    def setting(self, name: str, table: dict[str, Any]) -> None:
        """Add every node of one setting: one pipeline, or one per seed of `seeds`."""
        where = f"{self.file}: [settings.{name}]"
        if not NAME.match(name):
            raise ExperimentError(f"{where}: a setting's name may hold letters, digits and _ . + - only")
        unknown = set(table) - SETTING_KEYS - set(STAGES)
        if unknown:
            raise ExperimentError(f"{where}: unknown key(s) {sorted(unknown)} (keys: {sorted(SETTING_KEYS)}, or a "
                                  f"stage's table: {', '.join(STAGES)})")
        layout_name = table.get("layout", name)
        try:
            layout = get_layout(layout_name)
        except KeyError as error:
            raise ExperimentError(f"{where}: unknown layout {layout_name!r} ({error.args[0]})") from None
        budget = table.get("env_steps")
        if budget is not None and (not isinstance(budget, int) or isinstance(budget, bool) or budget <= 0):
            raise ExperimentError(f"{where}: env_steps = {budget!r}, expected a positive integer [env-steps]")
        methods = table.get("methods", [])
        if not isinstance(methods, list) or not methods:
            raise ExperimentError(f"{where}: methods = {methods!r}, expected a list such as [\"sp\", \"fcp\"]")
        for method in methods:
            if method in self.variants:
                continue  # checked by setting_variants
            if method not in METHODS:
                known = f"; variants of the file: {', '.join(self.variants)}" if self.variants else ""
                raise ExperimentError(f"{where}: unknown method {method!r} (methods: {', '.join(METHODS)}{known})")
            if method in NEEDS and NEEDS[method] not in methods:
                raise ExperimentError(f"{where}: missing dependency: method {method!r} trains on the pool of "
                                      f"{NEEDS[method]!r}; add {NEEDS[method]!r} to methods")
        if not isinstance(table.get("human_proxy", False), bool):
            raise ExperimentError(f"{where}: human_proxy = {table['human_proxy']!r}, expected true or false")
        seeds = self.seeds(where, table)
        variants = setting_variants(self.variants, where, methods, table.get("variants", {}))
        methods = [m for m in methods if m not in self.variants]
        if variants and not seeds:
            raise ExperimentError(f"{where}: variant(s) {[v.name for v in variants]} in a setting without seeds: "
                                  "variants are compared over seeds = [...] and never exported into the zoo, which "
                                  "holds the paper's methods only")
        evaluation_stages = ("evaluate",) if seeds else ("export", "heldout", "heldout_hproxy", "ablation")
        for stage in STAGES:
            if stage in table and not any(stage in METHODS[m] for m in methods) and stage not in evaluation_stages:
                hint = ""
                if stage in ("evaluate", "export", "heldout", "heldout_hproxy", "ablation"):
                    hint = (" (a setting with seeds is evaluated by the evaluate stage, without exports)" if seeds
                            else " (the evaluate stage is for settings with seeds)")
                raise ExperimentError(f"{where}: [settings.{name}.{stage}] is not a stage of the setting's methods "
                                      f"{methods}{hint}")
        if not seeds:
            scope = Scope(name, layout.name, layout.n_agents)
            policies = self.methods(scope, methods, table, budget)
            for pool, pool_table in table_of(f"{where}.pools", table.get("pools", {})).items():
                if not NAME.match(pool):
                    raise ExperimentError(f"{where}.pools.{pool}: a pool's name may hold letters, digits and "
                                          "_ . + - only")
                self.add(scope, "pool", table_of(f"{where}.pools.{pool}", pool_table), budget, wiring={},
                         deps=[], suffix=pool, where=f"[settings.{name}.pools.{pool}]")
            if "ablation" in table:
                self.ablation(scope, table_of(f"{where}.ablation", table["ablation"]))
            self.evaluations(scope, table, policies)
            evaluated = {p: m for p, (_, m, _) in policies.items() if not p.startswith(HELDOUT_PARTNER)}
            self.settings[name] = Setting(name, layout.name, tuple(methods), (), evaluated)
            return
        for key in ("pools", "human_proxy"):
            if key in table:
                raise ExperimentError(f"{where}: {key!r} is not for a setting with seeds (the evaluate stage's "
                                      "partners name the human proxy)")
        partners: tuple[str, ...] = ()
        for seed in seeds:
            scope = Scope(name, layout.name, layout.n_agents, seed)
            policies = self.methods(scope, methods, table, budget)
            for variant in variants:  # after the paper's methods, on their pools
                if variant.name in policies:
                    raise ExperimentError(f"{where}: variant {variant.name!r} has the name of a policy the SP stage "
                                          "exports; rename one")
                policies[variant.name] = (self.best_response(scope, variant.method, table, budget, variant),
                                          variant.method, 0)
            partners = self.replicate_evaluations(scope, table, policies)
        evaluated = {p: m for p, (_, m, _) in policies.items() if not p.startswith(HELDOUT_PARTNER)}
        self.settings[name] = Setting(name, layout.name, tuple(methods + [v.name for v in variants]), tuple(seeds),
                                      evaluated, partners, {v.name: v for v in variants})

    def seeds(self, where: str, table: dict[str, Any]) -> list[int]:
        """The setting's `seeds`: distinct non-negative integers; [] without the key."""
        if "seeds" not in table:
            return []
        seeds = table["seeds"]
        if not isinstance(seeds, list) or not seeds or not all(
                isinstance(s, int) and not isinstance(s, bool) and 0 <= s for s in seeds):
            raise ExperimentError(f"{where}: seeds = {seeds!r}, expected a list of non-negative integers such as "
                                  "[0, 1, 2]")
        if len(set(seeds)) != len(seeds):
            raise ExperimentError(f"{where}: seeds = {seeds!r} names a seed twice")
        return seeds

    def methods(self, scope: Scope, methods: list[str], table: dict[str, Any],
                budget: int | None) -> dict[str, tuple[Node, str, int]]:
        """The training nodes of a setting's methods; returns {policy name: (node, export method, team)}."""
        name, s = scope.setting, scope.id
        run = self.pool_runs(scope)
        policies: dict[str, tuple[Node, str, int]] = {}
        if "sp" in methods:
            sp = self.stage(scope, "sp", table, budget, wiring={}, deps=[])
            _, sweep = self.resolve(scope, "sp", table.get("sp", {}), budget, f"[settings.{name}.sp]")
            exports = sweep.get("exports", {"sp": 0})
            for policy, team in table_of(f"{self.file}: sp exports", exports).items():
                if not NAME.match(policy):
                    raise ExperimentError(f"{self.file}: {sp.id}: exports {policy!r}: a policy's name may hold "
                                          "letters, digits and _ . + - only")
                if not isinstance(team, int) or not 0 <= team < int(sp.flags.get("teams", 1)):
                    raise ExperimentError(f"{self.file}: {sp.id}: exports {policy} = {team!r}, but the pool has "
                                          f"teams 0..{int(sp.flags.get('teams', 1)) - 1}")
                policies[policy] = (sp, "sp", team)
        if "fcp" in methods:
            policies["fcp"] = (self.best_response(scope, "fcp", table, budget), "fcp", 0)
        if "mep" in methods:
            self.stage(scope, "mep_pool", table, budget, wiring={}, deps=[])
            policies["mep"] = (self.best_response(scope, "mep", table, budget), "mep", 0)
        if "gamma" in methods:
            self.stage(scope, "gamma_vae", table, budget, wiring={"pool_run": run["mep_pool"], "out": run["gamma_vae"]},
                       deps=[f"mep_pool/{s}"])
            policies["gamma"] = (self.best_response(scope, "gamma", table, budget), "gamma", 0)
        if "ibts" in methods:
            self.stage(scope, "ibts_pool", table, budget, wiring={}, deps=[])
            self.stage(scope, "predictor", table, budget, deps=[f"ibts_pool/{s}"],
                       wiring={"pool_run": run["ibts_pool"], "out": run["predictor"]})
            policies["ibts"] = (self.best_response(scope, "ibts", table, budget), "ibts", 0)
        if "ppo_bc" in methods:
            policies["ppo_bc"] = (self.best_response(scope, "ppo_bc", table, budget), "ppo_bc", 0)
        return policies

    def pool_runs(self, scope: Scope) -> dict[str, str]:
        """{stage: run directory} of the scope's pools, VAE and predictor (a variant reads its method's)."""
        return {stage: str(self.runs / f"{stage}/{scope.id}") for stage in POOL_RUNS}

    def best_response(self, scope: Scope, method: str, table: dict[str, Any], budget: int | None,
                      variant: Variant | None = None) -> Node:
        """The node of a method's best-response stage (IBTS's: the distillation after its teachers), after its pools.

        A variant's nodes are its method's, with the variant's flags added and its name in their ids
        (`fcp/<s>/<variant>`); they read the method's pools, in the same scope.
        """
        s, run = scope.id, self.pool_runs(scope)
        if method == "fcp":
            return self.stage(scope, "fcp", table, budget, wiring={"pool_run": run["sp"], "method": "fcp"},
                              deps=[f"sp/{s}"], variant=variant)
        if method == "mep":
            return self.stage(scope, "mep", table, budget, wiring={"pool_run": run["mep_pool"], "method": "mep"},
                              deps=[f"mep_pool/{s}"], variant=variant)
        if method == "gamma":
            return self.stage(scope, "gamma", table, budget, wiring={
                "pool_run": run["mep_pool"], "method": "gamma", "gamma_vae": run["gamma_vae"]},
                deps=[f"mep_pool/{s}", f"gamma_vae/{s}"], variant=variant)
        if method == "ibts":
            return self.ibts(scope, table, budget, run, variant)
        _, sweep = self.resolve(scope, "ppo_bc", table.get("ppo_bc", {}), budget, f"[settings.{scope.setting}.ppo_bc]",
                                variant)
        partner = self.path(str(sweep.get("partner", "{zoo}/{layout}/bc")), scope.layout)
        return self.stage(scope, "ppo_bc", table, budget, wiring={"pool_run": str(partner), "method": "bc"}, deps=[],
                          variant=variant)

    def ibts(self, scope: Scope, table: dict[str, Any], budget: int | None, run: dict[str, str],
             variant: Variant | None = None) -> Node:
        """One steering teacher per seat (on the pool and predictor) -> the distilled student bundle.

        IBTS's best-response stage is its teachers and the distillation's rollouts together: a teacher whose
        `total_env_steps` the file does not set gets an equal share of the setting's `env_steps` less those
        rollouts (the first seats one env-step more where it does not divide).
        """
        name, s = scope.setting, scope.id
        teacher_table, distill_table = table.get("teacher", {}), table.get("distill", {})
        flags, _ = self.resolve(scope, "teacher", teacher_table, budget, f"[settings.{name}.teacher]", variant)
        distill_flags, _ = self.resolve(scope, "distill", distill_table, budget, f"[settings.{name}.distill]", variant)
        teacher = STAGES["teacher"]
        games = stage_default(teacher, flags, "pool_teams") * stage_default(teacher, flags, "games_per_slot")
        episodes = stage_default(STAGES["distill"], distill_flags, "episodes")
        rollouts = distill_env_steps([games] * scope.n_agents, episodes, RulesConfig().horizon)
        shares: list[dict[str, Any]] = [{} for _ in range(scope.n_agents)]
        if budget is not None and not self.sets("teacher", teacher_table, "total_env_steps", variant):
            if rollouts >= budget:
                raise ExperimentError(f"{self.file}: [settings.{name}]: env_steps = {budget:,}, but IBTS's "
                                      f"distillation alone plays {rollouts:,} env-steps (give the teachers "
                                      "total_env_steps, or fewer distill episodes)")
            share, extra = divmod(budget - rollouts, scope.n_agents)
            shares = [{"total_env_steps": share + (seat < extra)} for seat in range(scope.n_agents)]
        teachers = []
        for seat in range(scope.n_agents):
            teachers.append(self.stage(scope, "teacher", table, budget, suffix=f"seat{seat}", variant=variant,
                                       deps=[f"ibts_pool/{s}", f"predictor/{s}"],
                                       wiring={"pool_run": run["ibts_pool"], "method": "mep", "seat": seat,
                                               "predictor": run["predictor"]},
                                       flags_extra={"seed": int(flags.get("seed", 0)) + seat, **shares[seat]}))
        distill = "/".join(["distill", s, *([variant.name] if variant else [])])
        bundle = self.runs / distill / "bundle"
        # the bundle's card is what the zoo ships (its export copies it): it names the node that rebuilds the
        # zoo's copy; a replicate's bundle stays in its run folder, and its own node rebuilds it
        rebuilt_by = distill if scope.replicate is not None else f"export/{name}/ibts"
        node = self.stage(scope, "distill", table, budget, deps=[t.id for t in teachers], variant=variant,
                          wiring={"teacher": [str(t.run_dir) for t in teachers], "out": str(bundle),
                                  "command": f"{self.sweep_command} --only {rebuilt_by}"})
        self.nodes[-1] = node = dataclasses.replace(node, budget_env_steps=rollouts)
        return node

    def ablation(self, scope: Scope, table: dict[str, Any]) -> None:
        """Self-play scores of every team of some pools (`training.ablation`): `runs = {NAME = "node id"}`."""
        name = scope.setting
        runs = table_of(f"{self.file}: [settings.{name}.ablation] runs", table.get("runs", {}))
        if not runs:
            raise ExperimentError(f"{self.file}: [settings.{name}.ablation]: runs = {{NAME = \"pool node id\"}} "
                                  "is empty")
        arguments = [f"{label}={self.runs / str(node_id)}" for label, node_id in runs.items()]
        self.add(scope, "ablation", table, None, deps=[str(n) for n in runs.values()],
                 wiring={"run": arguments, "out": str(self.runs / f"ablation/{name}/ablation.json")},
                 where=f"[settings.{name}.ablation]")

    def evaluations(self, scope: Scope, table: dict[str, Any], policies: dict[str, tuple[Node, str, int]]) -> None:
        """Export every policy into the zoo, then evaluate it with the held-out partners."""
        name, layout = scope.setting, scope.layout
        exports = {}
        for policy, (trained, method, team) in policies.items():
            target = self.zoo / layout / policy
            node_table = table_of(f"[settings.{name}.export]", table.get("export", {}))
            if method == "ibts":
                node = self.add(scope, "export", node_table, None, suffix=policy, deps=[trained.id], wiring={})
                node = dataclasses.replace(node, copy_from=trained.run_dir / "bundle", zoo=self.zoo,
                                           zoo_target=target, argv=())
            else:
                node = self.add(scope, "export", node_table, None, suffix=policy, deps=[trained.id], wiring={
                    "run": str(trained.run_dir), "out": str(target), "method": method, "team": team,
                    "command": f"{self.sweep_command} --only export/{name}/{policy}"})
                node = dataclasses.replace(node, zoo=self.zoo, zoo_target=target)
            self.nodes[-1] = node
            exports[policy] = node
        partners = [n.id for p, n in exports.items() if p.startswith(HELDOUT_PARTNER)]
        lock = self.runs / "heldout.lock"
        for policy, export in exports.items():
            if policy.startswith(HELDOUT_PARTNER):
                continue
            wiring: dict[str, Any] = {"layout": [layout], "methods": [policy], "zoo": str(self.zoo)}
            held = self.add(scope, "heldout", table_of("heldout", table.get("heldout", {})), None,
                            suffix=policy, deps=[export.id, *partners], wiring=wiring)
            self.nodes[-1] = dataclasses.replace(held, zoo=self.zoo, zoo_target=self.zoo / "heldout.json", lock=lock)
            if table.get("human_proxy", False):
                proxy = self.add(scope, "heldout_hproxy", table_of("hproxy", table.get("heldout_hproxy", {})),
                                 None, suffix=policy, deps=[held.id], wiring={**wiring, "partners": ["hproxy"]})
                self.nodes[-1] = dataclasses.replace(proxy, zoo=self.zoo, zoo_target=self.zoo / "heldout.json",
                                                     lock=lock)

    def replicate_evaluations(self, scope: Scope, table: dict[str, Any],
                              policies: dict[str, tuple[Node, str, int]]) -> tuple[str, ...]:
        """One evaluate node per policy of a replicate, straight from its run; returns the partner names.

        The partners are the SP teams named `sp-heldout-*` in the SP stage's `exports` (of this replicate's own
        pool), then the stage's `partners`: agent specs, and `hproxy` where the shipped zoo has the layout's.
        """
        where = f"[settings.{scope.setting}.evaluate]"
        eval_table = table_of(where, table.get("evaluate", {}))
        _, sweep = self.resolve(scope, "evaluate", eval_table, None, where)
        heldout = {p: (node, team) for p, (node, _, team) in policies.items() if p.startswith(HELDOUT_PARTNER)}
        for policy, (_, team) in heldout.items():
            if policy != f"{HELDOUT_PARTNER}{team}":
                raise ExperimentError(f"{self.file}: [stages.sp] exports: {policy} = {team}: in a setting with seeds "
                                      f"a held-out team is named {HELDOUT_PARTNER}<team> ({HELDOUT_PARTNER}{team})")
        for trainer, (fcp, method, _) in policies.items():  # FCP and its variants
            if method != "fcp":
                continue
            trained_with = int(stage_default(STAGES["fcp"], fcp.flags, "pool_teams"))
            for policy, (_, team) in heldout.items():
                if team < trained_with:
                    raise ExperimentError(f"{self.file}: [settings.{scope.setting}]: {policy} is team {team} of the "
                                          f"SP pool, which {'FCP' if trainer == 'fcp' else trainer} trains with "
                                          f"(pool_teams = {trained_with}): not a held-out partner")
        for policy, (_, method, team) in policies.items():
            if method == "sp" and policy not in heldout and team in {t for _, t in heldout.values()}:
                raise ExperimentError(f"{self.file}: [settings.{scope.setting}]: {policy} is team {team} of the SP "
                                      "pool, which is also a held-out partner")
        names = [*heldout]
        others = []
        listed = sweep.get("partners", list(PARTNERS))
        if not isinstance(listed, list) or not all(isinstance(p, str) for p in listed):
            raise ExperimentError(f"{self.file}: {where}: partners = {listed!r}, expected a list of agent specs")
        for spec in listed:
            if spec == HUMAN_PROXY:
                proxy = self.repo / "agents" / "zoo" / scope.layout / HUMAN_PROXY
                if (proxy / "meta.json").exists():
                    names.append(HUMAN_PROXY)
                    others.append(f"{HUMAN_PROXY}={proxy}")
                continue
            try:
                load_agent(spec)
            except AgentSpecError as error:
                raise ExperimentError(f"{self.file}: {where}: partners: {error}") from None
            names.append(spec)
            others.append(spec)
        if len(set(names)) != len(names):
            raise ExperimentError(f"{self.file}: {where}: partners = {names!r} names a partner twice")
        pool = next(iter(heldout.values()))[0] if heldout else None
        for policy, (trained, method, team) in policies.items():
            if policy in heldout:
                continue
            run = trained.run_dir / "bundle" if method == "ibts" else trained.run_dir
            wiring: dict[str, Any] = {"layout": scope.layout, "policy": str(run), "method": method, "team": team}
            if pool is not None:
                wiring.update(pool_run=str(pool.run_dir), heldout_team=[team for _, team in heldout.values()])
            node_id = f"evaluate/{scope.id}/{policy}"
            wiring.update(partner=others, out=str(self.runs / node_id / "evaluation.json"))
            node = self.add(scope, "evaluate", eval_table, None, suffix=policy, where=where, wiring=wiring,
                            deps=list(dict.fromkeys([trained.id, *([pool.id] if pool else [])])))
            self.nodes[-1] = dataclasses.replace(node, variant=trained.variant)
        return tuple(names)

    def path(self, text: str, layout: str) -> Path:
        """A path of the file: `{zoo}`, `{runs}` and `{layout}` filled in, relative ones from the repository root."""
        try:
            path = Path(text.format(zoo=self.zoo, runs=self.runs, layout=layout)).expanduser()
        except (KeyError, IndexError, ValueError):
            raise ExperimentError(f"{self.file}: path {text!r}: only {{zoo}}, {{runs}} and {{layout}} are filled "
                                  "in") from None
        return path if path.is_absolute() else self.repo / path
