"""The wiring of an experiments file: how a setting's tables become `Node`s.

Each method is a fixed chain of stages, and its record in `training.experiments.methods` wires them (the wiring is
code, the numbers are data): SP's pool `sp/<s>`, whose teams export as `sp`, `sp-heldout-3`, ...; FCP's
best response `fcp/<s>` on it; MEP's pool and best response; GAMMA's VAE and best response on MEP's pool;
IBTS's pool, predictor, one teacher per seat and the student bundle `distill/<s>`; PPO_BC's best response
to the zoo's behaviour-cloned model. `Builder` holds what every method's wiring uses: a stage's flags
resolved from the file (`resolve`), a node added (`add`, `stage`), a pool's run directory (`run_of`).
Every policy then gets `export/<s>/<name>` (into the zoo) and `heldout/<s>/<name>` (`training.evaluation.heldout`).
Extra pools (`pool/<s>/<name>`) and a population comparison (`ablation/<s>`) serve ablations.

A setting with `seeds = [...]` is built once per seed, as replicates: `<s>` is then `<setting>/seed<k>`,
every stage's seed is derived from k, and instead of exports each policy gets `evaluate/<s>/<name>`
(`training.evaluation.fair_eval`), straight from its run. What each stage runs and takes is
`training.experiments.stages`.
A named variant (`[variants.<name>]`, `training.experiments.variants`) listed in such a setting's methods adds its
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
from training.algorithms.mappo import PRESETS as MAPPO_PRESETS
from training.experiments.methods import METHODS, STAGES, Policy, derived_seed, stages_with_key, sweep_keys
from training.experiments.nodes import Node, Setting, scope_id
from training.experiments.stages import (
    EVALUATION_STAGES,
    GENERAL_SWEEP_KEYS,
    HELDOUT_PARTNER,
    HUMAN_PROXY,
    NAME,
    PARTNERS,
    REPLICATE_STRIDE,
    SETTING_KEYS,
    ExperimentError,
    check_flag,
    stage_default,
    table_of,
    to_flags,
)
from training.experiments.variants import (
    Variant,
    check_partner_pool,
    is_policy_directory,
    parse_variants,
    setting_variants,
)


@dataclass(frozen=True)
class Scope:
    """Where the builder is: a setting, its layout, and the replicate (None for a setting without seeds)."""

    setting: str
    layout: str
    n_agents: int
    replicate: int | None = None
    partner_pool: str = ""
    """The setting's `partner_pool`: a method whose pool's teams play the slots a stage's `mix_pool_share` gives, or a
    policy directory that plays them (`training.experiments.variants.check_partner_pool`)."""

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
        self.sweep_command = f"python -m training.experiments.sweep {shown}"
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
                if key in sweep_keys():
                    if key not in GENERAL_SWEEP_KEYS and key not in spec.sweep_keys:
                        raise ExperimentError(f"{self.file}: {source}: {key!r} is for the stages "
                                              f"{sorted(stages_with_key(key))} only")
                    sweep[key] = value
                else:
                    check_flag(f"{self.file}: {source}", spec, key, value)
                    flags[key] = value
        if scope.replicate is not None and "seed" in fields:
            for source, values in [("[defaults]", self.defaults), *sources]:
                if "seed" in values:
                    raise ExperimentError(f"{self.file}: {source}: seed = {values['seed']!r}, but the setting has "
                                          f"seeds = [...]: every stage's seed is derived from the replicate's "
                                          f"({REPLICATE_STRIDE} * seed + {spec.seed_offset} for {stage}); "
                                          "remove it")
            flags["seed"] = derived_seed(scope.replicate, stage)
        return flags, sweep

    def sets(self, stage: str, table: dict[str, Any], key: str, variant: Variant | None = None) -> bool:
        """Whether the file itself sets a flag of a stage ([defaults], [stages.X], the setting's or the variant's)."""
        own = variant.table(stage) if variant is not None else {}
        return any(key in values for values in (self.defaults, self.recipes.get(stage, {}), table, own))

    def add(self, scope: Scope, stage: str, table: dict[str, Any], budget: int | None, *,
            wiring: dict[str, Any], deps: list[str], suffix: str = "", where: str = "",
            flags_extra: dict[str, Any] | None = None, variant: Variant | None = None,
            seat: int | None = None) -> Node:
        """Make the node of one stage of one setting (or replicate): `<stage>/<scope>[/<variant>][/<suffix>]`.

        A best-response stage with `per_seat` makes one node per seat instead (`.../seat<s>`, with `seat` the one
        being made) and returns the last, which names them all (`Node.seat_nodes`).
        """
        spec = STAGES[stage]
        where = where or f"[settings.{scope.setting}.{stage}]"
        node_id = "/".join([stage, scope.id, *([variant.name] if variant else []), *([suffix] if suffix else [])])
        flags, sweep = self.resolve(scope, stage, table, budget, where, variant)
        flags.update(flags_extra or {})
        if "per_seat" in sweep:
            entries = self.per_seat_entries(scope, stage, sweep["per_seat"], where)
            if seat is None:  # one node per seat
                nodes = [self.add(scope, stage, table, budget, wiring=wiring, deps=deps, where=where, seat=s,
                                  suffix="/".join([*([suffix] if suffix else []), f"seat{s}"]),
                                  flags_extra=flags_extra, variant=variant) for s in range(scope.n_agents)]
                self.nodes[-1] = last = dataclasses.replace(nodes[-1], seat_nodes=tuple(n.id for n in nodes))
                return last
            entry = dict(entries[seat])
            if entry.pop("own_seat_only", False):
                wiring = {**wiring, "seat": seat}
            flags.update(entry)
        run_dir = self.runs / node_id
        fields = {f.name for f in dataclasses.fields(spec.options)}
        partner = variant.partner_pool if variant is not None and variant.partner_pool else scope.partner_pool
        if "mix_pool_run" in fields and flags.get("mix_pool_share"):
            if not partner:
                raise ExperimentError(f"{self.file}: {node_id}: mix_pool_share = {flags['mix_pool_share']} needs "
                                      f"partner_pool = \"<method>\" (or a policy directory) in "
                                      f"[settings.{scope.setting}] (or a variant's), what plays those slots")
            if is_policy_directory(partner):  # one fixed policy (a bc model) plays every partner seat of those slots
                wiring = {**wiring, "mix_pool_run": str(self.path(partner, scope.layout))}
            else:
                pool = METHODS[partner].pool
                assert pool is not None  # check_partner_pool refuses a method without one
                wiring = {**wiring, "mix_pool_run": self.run_of(scope, pool)}
                deps = [*deps, f"{pool}/{scope.id}"]
        prefix = []
        if spec.module == "training.algorithms.mappo":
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

    def per_seat_entries(self, scope: Scope, stage: str, entries: Any, where: str) -> list[dict[str, Any]]:
        """A stage's `per_seat`: one table of trainer flags per seat (and `own_seat_only`), checked."""
        if not isinstance(entries, list) or len(entries) != scope.n_agents or \
                not all(isinstance(e, dict) for e in entries):
            raise ExperimentError(f"{self.file}: {where}: per_seat = {entries!r}, expected a list of one table of "
                                  f"flags per seat ({scope.n_agents} for {scope.layout})")
        if scope.replicate is not None:
            raise ExperimentError(f"{self.file}: {where}: per_seat is for settings without seeds (a replicate's "
                                  "evaluate stage reads one run per policy)")
        for seat, entry in enumerate(entries):
            own = entry.get("own_seat_only", False)
            if not isinstance(own, bool):
                raise ExperimentError(f"{self.file}: {where}: per_seat[{seat}]: own_seat_only = {own!r} is not a bool")
            for key, value in entry.items():
                if key != "own_seat_only":
                    check_flag(f"{self.file}: {where}: per_seat[{seat}]", STAGES[stage], key, value)
        return entries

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
            needs = METHODS[method].needs
            if needs is not None and needs not in methods:
                raise ExperimentError(f"{where}: missing dependency: method {method!r} trains on the pool of "
                                      f"{needs!r}; add {needs!r} to methods")
        if not isinstance(table.get("human_proxy", False), bool):
            raise ExperimentError(f"{where}: human_proxy = {table['human_proxy']!r}, expected true or false")
        seeds = self.seeds(where, table)
        partner_pool = check_partner_pool(where, table.get("partner_pool", ""))
        if partner_pool and not is_policy_directory(partner_pool) and partner_pool not in methods:
            raise ExperimentError(f"{where}: missing dependency: partner_pool = {partner_pool!r} plays the pool of "
                                  f"{partner_pool!r}; add {partner_pool!r} to methods")
        variants = setting_variants(self.variants, where, methods, table.get("variants", {}))
        methods = [m for m in methods if m not in self.variants]
        if variants and not seeds:
            raise ExperimentError(f"{where}: variant(s) {[v.name for v in variants]} in a setting without seeds: "
                                  "variants are compared over seeds = [...] and never exported into the zoo, which "
                                  "holds the paper's methods only")
        evaluation_stages = ("evaluate",) if seeds else ("export", "heldout", "heldout_hproxy", "ablation")
        for stage in STAGES:
            if stage in table and not any(stage in METHODS[m].stages for m in methods) and \
                    stage not in evaluation_stages:
                hint = ""
                if stage in EVALUATION_STAGES:
                    hint = (" (a setting with seeds is evaluated by the evaluate stage, without exports)" if seeds
                            else " (the evaluate stage is for settings with seeds)")
                raise ExperimentError(f"{where}: [settings.{name}.{stage}] is not a stage of the setting's methods "
                                      f"{methods}{hint}")
        if not seeds:
            scope = Scope(name, layout.name, layout.n_agents, partner_pool=partner_pool)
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
            scope = Scope(name, layout.name, layout.n_agents, seed, partner_pool=partner_pool)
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
                budget: int | None) -> dict[str, Policy]:
        """The training nodes of a setting's methods, in registry order; returns {policy name: policy}."""
        policies: dict[str, Policy] = {}
        for name, method in METHODS.items():
            if name in methods:
                policies.update(method.build(self, scope, table, budget))
        return policies

    def run_of(self, scope: Scope, stage: str) -> str:
        """The run directory of one of the scope's pools, VAEs or predictors (a variant reads its method's)."""
        return str(self.runs / f"{stage}/{scope.id}")

    def best_response(self, scope: Scope, method: str, table: dict[str, Any], budget: int | None,
                      variant: Variant | None = None) -> Node:
        """The node of a method's best-response stage (IBTS's: the distillation after its teachers), after its pools.

        A variant's nodes are its method's, with the variant's flags added and its name in their ids
        (`fcp/<s>/<variant>`); they read the method's pools, in the same scope.
        """
        wire = METHODS[method].wire
        if wire is None:
            raise ExperimentError(f"{self.file}: method {method!r} has no best-response stage")
        return wire(self, scope, table, budget, variant)

    def ablation(self, scope: Scope, table: dict[str, Any]) -> None:
        """Self-play scores of every team of some pools (`evaluation.ablation`): `runs = {NAME = "node id"}`."""
        name = scope.setting
        runs = table_of(f"{self.file}: [settings.{name}.ablation] runs", table.get("runs", {}))
        if not runs:
            raise ExperimentError(f"{self.file}: [settings.{name}.ablation]: runs = {{NAME = \"pool node id\"}} "
                                  "is empty")
        arguments = [f"{label}={self.runs / str(node_id)}" for label, node_id in runs.items()]
        self.add(scope, "ablation", table, None, deps=[str(n) for n in runs.values()],
                 wiring={"run": arguments, "out": str(self.runs / f"ablation/{name}/ablation.json")},
                 where=f"[settings.{name}.ablation]")

    def evaluations(self, scope: Scope, table: dict[str, Any], policies: dict[str, Policy]) -> None:
        """Export every policy into the zoo, then evaluate it with the held-out partners."""
        name, layout = scope.setting, scope.layout
        exports = {}
        for policy, (trained, method, team) in policies.items():
            target = self.zoo / layout / policy
            node_table = table_of(f"[settings.{name}.export]", table.get("export", {}))
            if METHODS[method].exports == "bundle":  # already a policy directory: the export copies it
                node = self.add(scope, "export", node_table, None, suffix=policy, deps=[trained.id], wiring={})
                node = dataclasses.replace(node, copy_from=METHODS[method].policy_dir(trained.run_dir),
                                           zoo=self.zoo, zoo_target=target, argv=())
            else:
                runs: dict[str, Any] = {"seat_run": [str(self.runs / n) for n in trained.seat_nodes]} \
                    if trained.seat_nodes else {"run": str(trained.run_dir)}
                node = self.add(scope, "export", node_table, None, suffix=policy,
                                deps=list(trained.seat_nodes or [trained.id]), wiring={
                                    **runs, "out": str(target), "method": method, "team": team,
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
                              policies: dict[str, Policy]) -> tuple[str, ...]:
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
        for trainer, (trained, method, _) in policies.items():  # best responses to SP teams (FCP, its variants)
            if METHODS[method].pool != "sp" or method == "sp":
                continue
            trained_with = int(stage_default(STAGES[trained.stage], trained.flags, "pool_teams"))
            for policy, (_, team) in heldout.items():
                if team < trained_with:
                    label = METHODS[method].label if trainer == method else trainer
                    raise ExperimentError(f"{self.file}: [settings.{scope.setting}]: {policy} is team {team} of the "
                                          f"SP pool, which {label} trains with "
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
            run = METHODS[method].policy_dir(trained.run_dir)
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
