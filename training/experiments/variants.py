"""Named variants of the paper's methods: the `[variants.<name>]` tables of an experiments file.

A variant is one of the paper's methods with extra flags on its best-response stage (docs/experiments.md,
"Named variants"): FCP's, MEP's, GAMMA's or PPO_BC's best response, or IBTS's teachers and distillation. Its
pools (the SP or MEP pool, GAMMA's VAE, the IBTS pool and predictor) are never trained again: the variant's
nodes read those of its method, in the same setting and replicate, and its stages get the same seeds as the
method's. A setting with seeds lists a variant in its `methods` beside its method, and may give it flags of
its own (`[settings.<s>.variants.<name>]`, over the variant's); `training.experiments.wiring` builds the nodes,
`training.evaluation.fair_report` reports the variant as a row of its own, after the paper's methods.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from training.experiments.methods import METHODS, STAGES, sweep_keys
from training.experiments.stages import HELDOUT_PARTNER, NAME, ExperimentError, check_flag


def varied_stages() -> dict[str, tuple[str, ...]]:
    """The stages a variant of each method may give flags to (SP has no best-response stage, so no variant)."""
    return {name: method.best_response for name, method in METHODS.items() if method.best_response}


VARIANT_KEYS = {"method", "description", "partner_pool"}


def is_policy_directory(partner_pool: str) -> bool:
    """Whether a `partner_pool` names a policy directory (a path, e.g. `{zoo}/{layout}/bc`) rather than a method."""
    return "/" in partner_pool


def check_partner_pool(where: str, value: Any) -> str:
    """A `partner_pool` value: a method that trains a pool, or a policy directory's path (`is_policy_directory`).

    A directory plays every partner seat of its share of the slots as one fixed policy (`--mix-pool-run` takes a
    bc model's directory: `{zoo}/{layout}/bc`, the train split's human clones); `{zoo}`, `{runs}` and `{layout}`
    are filled in as in every path of the file.

    Raises:
        ExperimentError: anything else, named.
    """
    if value == "" or (isinstance(value, str) and is_policy_directory(value)):
        return value
    if not isinstance(value, str) or value not in METHODS or METHODS[value].pool is None:
        pooled = ", ".join(m for m, record in METHODS.items() if record.pool is not None)
        raise ExperimentError(f"{where}: partner_pool = {value!r}: a method that trains a pool ({pooled}), or a "
                              "policy directory such as \"{zoo}/{layout}/bc\"")
    return value


@dataclass(frozen=True)
class Variant:
    """A named variant: a method of the paper, and the flags it adds to its best-response stage."""

    name: str
    method: str
    """The paper's method it varies: whose pools it reuses and whose chain of stages it runs."""
    description: str = ""
    flags: dict[str, dict[str, Any]] = field(default_factory=dict)
    """{stage: {flag: value}}: added to (and winning over) what the file gives the method's stage."""
    partner_pool: str = ""
    """A method whose pool's final teams also partner the variant's learners (`--mix-pool-run`, in the share its
    stages' `mix_pool_share` flag gives; the setting must list that method, which trains the pool), or a policy
    directory that plays those slots (`check_partner_pool`)."""

    def table(self, stage: str) -> dict[str, Any]:
        """The variant's own flags of one stage ({} where it sets none)."""
        return self.flags.get(stage, {})


def describe_flags(flags: dict[str, dict[str, Any]]) -> str:
    """The flags of a variant as one line, as the report's note writes them.

    Examples:
        >>> describe_flags({"teacher": {"warmup_env_steps": 974_400, "steer_alpha": 0.25}})
        'teacher warmup_env_steps = 974,400, steer_alpha = 0.25'
    """
    def shown(value: Any) -> str:
        return f"{value:,}" if isinstance(value, int) and not isinstance(value, bool) else repr(value)

    return "; ".join(f"{stage} " + ", ".join(f"{key} = {shown(value)}" for key, value in values.items())
                     for stage, values in flags.items())


def stage_flags(where: str, method: str, table: dict[str, Any], keys: set[str]) -> dict[str, dict[str, Any]]:
    """{stage: {flag: value}} of a variant's table (beside `keys`): flags of its method's best-response stage only.

    Raises:
        ExperimentError: a stage outside the method's best-response stage, a key the sweep reads, an unknown
            flag or a flag of the wrong type (`check_flag`).
    """
    flags: dict[str, dict[str, Any]] = {}
    for stage, values in table.items():
        if stage in keys:
            continue
        if stage not in varied_stages()[method]:
            varied = ", ".join(varied_stages()[method])
            if stage in METHODS[method].stages:
                raise ExperimentError(f"{where}: {stage!r} is a pool stage of {method}, which a variant shares and "
                                      f"never varies: a variant of {method} sets flags of {varied} only")
            if stage in STAGES:
                raise ExperimentError(f"{where}: {stage!r} is not a stage of {method}: a variant of {method} sets "
                                      f"flags of {varied} only")
            raise ExperimentError(f"{where}: unknown key {stage!r} (a variant of {method} takes "
                                  f"{''.join(f'{k}, ' for k in sorted(keys))}and tables of flags of {varied})")
        if not isinstance(values, dict):
            raise ExperimentError(f"{where}: {stage} = {values!r}, expected a table of flags such as "
                                  f"{stage} = {{ warmup_env_steps = 1_000_000 }}")
        for key, flag in values.items():
            if key in sweep_keys():
                raise ExperimentError(f"{where}.{stage}: {key!r} is read by the sweep, not a trainer flag; a "
                                      "variant's nodes take the setting's (a variant differs only in flags)")
            check_flag(f"{where}.{stage}", STAGES[stage], key, flag)
        flags[stage] = dict(values)
    return flags


def parse_variants(file: Path, value: Any) -> dict[str, Variant]:
    """The file's `[variants.<name>]` tables, checked: a known method, flags of its best-response stage only.

    Raises:
        ExperimentError: a bad name, an unknown method or one without a best-response stage, or bad flags
            (`stage_flags`).
    """
    if not isinstance(value, dict):
        raise ExperimentError(f"{file}: variants = {value!r}, expected tables [variants.<name>]")
    variants = {}
    for name, table in value.items():
        where = f"{file}: [variants.{name}]"
        if not isinstance(table, dict):
            raise ExperimentError(f"{where}: expected a table, got {table!r}")
        if not NAME.match(name):
            raise ExperimentError(f"{where}: a variant's name may hold letters, digits and _ . + - only")
        if name in METHODS or name.startswith(HELDOUT_PARTNER):
            raise ExperimentError(f"{where}: a variant needs a name of its own, not a method's or a held-out "
                                  f"partner's ({', '.join(METHODS)}, {HELDOUT_PARTNER}*)")
        method = table.get("method")
        if method not in varied_stages():
            hint = " (SP has no best-response stage to vary)" if method == "sp" else ""
            raise ExperimentError(f"{where}: method = {method!r}: a variant varies one of the paper's methods with "
                                  f"a best-response stage ({', '.join(varied_stages())}){hint}")
        description = table.get("description", "")
        if not isinstance(description, str):
            raise ExperimentError(f"{where}: description = {description!r}, expected a string")
        partner_pool = check_partner_pool(where, table.get("partner_pool", ""))
        flags = stage_flags(where, method, table, VARIANT_KEYS)
        if "mix_pool_run" in {key for values in flags.values() for key in values}:
            raise ExperimentError(f"{where}: mix_pool_run is wired from partner_pool = \"<method>\", not given")
        variants[name] = Variant(name, method, description, flags, partner_pool)
    return variants


def in_setting(variant: Variant, where: str, table: dict[str, Any]) -> Variant:
    """The variant as one setting trains it: its flags, and over them the setting's own for it (`table`).

    `where` names the setting's table (`[settings.<s>.variants.<name>]`) in messages.

    Raises:
        ExperimentError: a bad flag of the setting's table, or a variant left with no flag at all (it would
            train its method a second time).
    """
    own = stage_flags(where, variant.method, table, set())
    flags = {stage: {**variant.table(stage), **own.get(stage, {})} for stage in varied_stages()[variant.method]}
    flags = {stage: values for stage, values in flags.items() if values}
    shares = [stage for stage, values in flags.items() if values.get("mix_pool_share")]
    if variant.partner_pool and not shares:
        raise ExperimentError(f"{where}: variant {variant.name!r} has partner_pool = {variant.partner_pool!r} but no "
                              "stage sets mix_pool_share, the fraction of slots its teams play")
    if shares and not variant.partner_pool:
        raise ExperimentError(f"{where}: mix_pool_share in {shares} needs partner_pool = \"<method>\" (or a "
                              f"policy directory) in [variants.{variant.name}], what plays those slots")
    if not flags:
        raise ExperimentError(f"{where}: variant {variant.name!r} sets no flag of "
                              f"{', '.join(varied_stages()[variant.method])} here: it would train {variant.method} "
                              "itself a second time")
    return dataclasses.replace(variant, flags=flags)


def setting_variants(variants: dict[str, Variant], where: str, methods: list[str], own: Any) -> list[Variant]:
    """The variants among a setting's methods, in their order, each `in_setting` with the setting's `variants`.

    Raises:
        ExperimentError: a variant whose method the setting lacks (it trains on that method's pools), or a
            `[settings.<s>.variants.<name>]` of a variant that the setting does not list.
    """
    if not isinstance(own, dict):
        raise ExperimentError(f"{where}: variants = {own!r}, expected tables [settings.<s>.variants.<name>]")
    for name in own:
        if name not in methods or name not in variants:
            raise ExperimentError(f"{where}.variants.{name}: not a variant among the setting's methods {methods}")
    chosen = []
    for name in dict.fromkeys(m for m in methods if m in variants):
        variant = variants[name]
        if variant.method not in methods:
            raise ExperimentError(f"{where}: missing dependency: variant {name!r} varies {variant.method!r} and "
                                  f"trains on its pools; add {variant.method!r} to methods")
        pool_method = variant.partner_pool and not is_policy_directory(variant.partner_pool)
        if pool_method and variant.partner_pool not in methods:
            raise ExperimentError(f"{where}: missing dependency: variant {name!r} plays the pool of "
                                  f"{variant.partner_pool!r}; add {variant.partner_pool!r} to methods")
        table = own.get(name, {})
        if not isinstance(table, dict):
            raise ExperimentError(f"{where}.variants.{name}: expected a table, got {table!r}")
        chosen.append(in_setting(variant, f"{where}.variants.{name}", table))
    return chosen
