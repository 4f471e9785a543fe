"""Agent specs: one grammar for CLIs, REST and study configs.

* `greedy`, `random` - the scripted agents;
* a path to a policy directory (holding `meta.json`) - a trained policy, loaded by the loader its meta.json
  names (`loader`: mlp, the actors of any trainer: `agents.checkpoints`; ibts, a distilled bundle:
  `agents.ibts`; bc, a behaviour-cloned human model: `agents.bc`). Directories written before meta.json
  named its loader are read by their `method` (`LEGACY_LOADERS`);
* `llm:<persona>` - a seat played by an OpenAI-compatible LLM endpoint conditioned on a persona
  (agreeable, extraverted, neurotic; settings from `IBTS_LLM_*`, see `agents.llm`). Such `prefix:argument`
  specs are registered in `PREFIXED`, the one place the grammar grows;
* `persona:<name>` - a scripted persona with the same three profiles, offline (`agents.personas`);
* `package.module:ClassName` - bring your own agent: the class is imported and instantiated without
  arguments and must provide `reset(*, layout, seat, n_agents, seed, rules)` and `act(history)`; a class
  whose `reset` takes no `rules` keyword (written before games passed their rules) is refused at load.

A process that loads specs from people it does not trust (the play server) sets a `SpecPolicy` first
(`restrict`): then a plug-in class loads only from its allowed modules, and a policy directory only from below
its allowed roots. Both are checked before anything is imported or read.

Examples:
    >>> type(load_agent("greedy")).__name__
    'GreedyAgent'
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from agents.policy import Agent, takes_rules
from agents.scripted import GreedyAgent, RandomAgent


class AgentSpecError(ValueError):
    """An agent spec that names nothing loadable; the message names the spec."""


@dataclass(frozen=True)
class SpecPolicy:
    """What a restricted process may load: plug-in modules by name, policy directories by root."""

    modules: frozenset[str] = frozenset()
    """Modules whose classes `package.module:ClassName` may name (a module, or any module below a package)."""
    roots: tuple[Path, ...] = ()
    """Folders a policy directory must lie below, after resolving links and `..`."""

    def module_allowed(self, module: str) -> bool:
        return any(module == allowed or module.startswith(allowed + ".") for allowed in self.modules)

    def directory_allowed(self, path: Path) -> bool:
        resolved = path.resolve()
        return any(resolved.is_relative_to(root.resolve()) for root in self.roots)


_policy: SpecPolicy | None = None
"""The process's policy (`restrict`); None: every spec loads (CLIs, training, tests)."""


def restrict(policy: SpecPolicy | None) -> None:
    """Set (or with None, lift) the policy every later `load_agent` in this process obeys."""
    global _policy
    _policy = policy


SCRIPTED: dict[str, Callable[[], Agent]] = {"greedy": GreedyAgent, "random": RandomAgent}
def _load_mlp_policy(path: Path) -> Agent:
    from agents.checkpoints import load_policy  # torch is imported only when a trained policy is asked for

    return load_policy(path)


def _load_ibts(path: Path) -> Agent:
    from agents.ibts import load_ibts

    return load_ibts(path)


def _load_bc(path: Path) -> Agent:
    from agents.bc import load_bc

    return load_bc(path)


POLICY_LOADERS: dict[str, Callable[[Path], Agent]] = {"mlp": _load_mlp_policy, "ibts": _load_ibts, "bc": _load_bc}
"""Loaders of trained-policy directories by their meta.json `loader`: what kind of policy it holds, whichever
method trained it."""
LEGACY_LOADERS = {**{method: "mlp" for method in ("sp", "fcp", "mep", "gamma", "ppo_bc")}, "ibts": "ibts",
                  "bc": "bc", "hproxy": "bc"}
"""The loader of a policy directory whose meta.json names none, by its `method`."""


def policy_loader(meta: object) -> str | None:
    """The `POLICY_LOADERS` key of a policy directory's meta.json (None when it names none that is known).

    Examples:
        >>> policy_loader({"method": "hsp", "loader": "mlp"}), policy_loader({"method": "fcp"})
        ('mlp', 'mlp')
    """
    if not isinstance(meta, dict):
        return None
    loader = meta.get("loader", LEGACY_LOADERS.get(str(meta.get("method"))))
    return loader if loader in POLICY_LOADERS else None


def _load_llm(persona: str) -> Agent:
    from agents.llm import load_llm

    return load_llm(persona)


def _load_persona(name: str) -> Agent:
    from agents.personas import load_persona

    return load_persona(name)


PREFIXED: dict[str, Callable[[str], Agent]] = {"llm": _load_llm, "persona": _load_persona}
"""Loaders of `prefix:argument` specs by prefix; checked before `package.module:ClassName`."""


def load_agent(spec: str) -> Agent:
    """Build the agent a spec names, or raise `AgentSpecError` saying why it cannot."""
    if not isinstance(spec, str) or not spec.strip():
        raise AgentSpecError(f"agent spec must be a non-empty string, got {spec!r}")
    if spec in SCRIPTED:
        return SCRIPTED[spec]()
    prefix, _, argument = spec.partition(":")
    if prefix in PREFIXED:
        try:
            return PREFIXED[prefix](argument)
        except ValueError as error:  # unknown persona, missing settings
            raise AgentSpecError(f"agent spec {spec!r}: {error}") from error
    if ":" in spec and not Path(spec).exists():
        module = spec.partition(":")[0]
        if _policy is not None and not _policy.module_allowed(module):
            allowed = ", ".join(sorted(_policy.modules)) or "none"
            raise AgentSpecError(f"agent spec {spec!r}: module {module!r} is not an allowed plug-in module "
                                 f"(allowed: {allowed}; the server's IBTS_AGENT_MODULES)")
        return _load_class(spec)
    path = Path(spec)
    if _policy is not None and path.exists() and not _policy.directory_allowed(path):
        roots = ", ".join(str(root) for root in _policy.roots) or "none"
        raise AgentSpecError(f"agent spec {spec!r}: policy directories load only from below {roots} "
                             "(the server's IBTS_AGENT_ROOTS)")
    if path.is_dir():
        return _load_directory(spec, path)
    known = ", ".join(sorted(SCRIPTED))
    raise AgentSpecError(
        f"unknown agent spec {spec!r}: expected one of {known}, a policy directory, "
        f"{', '.join(f'{p}:...' for p in PREFIXED)} or package.module:ClassName"
    )


def _load_class(spec: str) -> Agent:
    module_name, _, class_name = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise AgentSpecError(f"agent spec {spec!r}: cannot import module {module_name!r}: {error}") from error
    cls = getattr(module, class_name, None)
    if cls is None:
        raise AgentSpecError(f"agent spec {spec!r}: module {module_name!r} has no attribute {class_name!r}")
    try:
        agent = cls()
    except Exception as error:
        raise AgentSpecError(f"agent spec {spec!r}: {class_name}() failed: {error}") from error
    if not isinstance(agent, Agent):
        raise AgentSpecError(f"agent spec {spec!r}: {class_name} has no reset(...) and act(history) methods")
    if not takes_rules(agent):
        raise AgentSpecError(f"agent spec {spec!r}: {class_name}.reset takes no 'rules' keyword; the interface is "
                             "reset(*, layout, seat, n_agents, seed, rules) (see agents.policy)")
    return agent


def _load_directory(spec: str, path: Path) -> Agent:
    meta_path = path / "meta.json"
    if not meta_path.is_file():
        raise AgentSpecError(f"agent spec {spec!r}: directory has no meta.json, so it is not a policy")
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as error:
        raise AgentSpecError(f"agent spec {spec!r}: meta.json is not valid JSON: {error}") from error
    loader = policy_loader(meta)
    if loader is None:
        method = meta.get("method") if isinstance(meta, dict) else None
        named = meta.get("loader") if isinstance(meta, dict) else None
        known = ", ".join(sorted(POLICY_LOADERS))
        raise AgentSpecError(f"agent spec {spec!r}: no loader for policy method {method!r} (loader {named!r}; "
                             f"known loaders: {known}, or a method of {', '.join(sorted(LEGACY_LOADERS))})")
    try:
        return POLICY_LOADERS[loader](path)
    except ValueError as error:  # PolicyError and friends: corrupt, truncated or mismatched
        raise AgentSpecError(f"agent spec {spec!r}: {error}") from error
