"""Finding agents by name.

``--agent`` takes one of:

- a registered name (:data:`AGENTS`): ``expert``, ``rule-based``, ``interactionnet`` and
  its ablations ``interactionnet-I`` / ``-II`` / ``-III`` (each with its shipped checkpoint);
- ``package.module:ClassName``, an importable module;
- ``path/to/file.py:ClassName``, a Python file anywhere on disk.

Registered agents are import paths, imported only when asked for, so listing them or
resolving one never imports the others (``interactionnet`` needs torch).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import sys
from pathlib import Path

from agents.api import AutonomousAgent

AGENTS: dict[str, str] = {
    "expert": "agents.expert:ExpertAgent",
    "rule-based": "agents.rule_based:RuleBasedAgent",
    "interactionnet": "agents.interactionnet.agent:InteractionNetAgent",
    "interactionnet-I": "agents.interactionnet.agent:InteractionNetIAgent",
    "interactionnet-II": "agents.interactionnet.agent:InteractionNetIIAgent",
    "interactionnet-III": "agents.interactionnet.agent:InteractionNetIIIAgent",
}
"""Registered agent names -> ``module:Class`` import paths."""


class AgentNotFoundError(ValueError):
    """An ``--agent`` value that names no loadable agent (one-line message)."""


def agent_names() -> tuple[str, ...]:
    """The registered agent names."""
    return tuple(AGENTS)


def _choices() -> str:
    return (f"valid names: {', '.join(AGENTS)}; or path/to/file.py:ClassName or "
            "package.module:ClassName")


def _load_file_module(path: Path, spec_text: str):
    """Import a Python file under a stable private module name (same file, same name)."""
    digest = hashlib.sha1(str(path).encode()).hexdigest()[:12]
    name = f"_ib_user_agent_{path.stem}_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise AgentNotFoundError(f"agent {spec_text!r}: cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as e:
        del sys.modules[name]
        raise AgentNotFoundError(
            f"agent {spec_text!r}: importing {path} failed: {type(e).__name__}: {e}"
        ) from None
    return module


def _import_module(module_name: str, spec_text: str):
    try:
        return importlib.import_module(module_name)
    except Exception as e:
        raise AgentNotFoundError(
            f"agent {spec_text!r}: importing module {module_name!r} failed: "
            f"{type(e).__name__}: {e}"
        ) from None


def resolve_agent(spec: str) -> type[AutonomousAgent]:
    """The agent class that ``spec`` names.

    Args:
        spec: a registered name, ``package.module:ClassName`` or ``path/file.py:ClassName``.

    Raises:
        AgentNotFoundError: unknown name, unimportable module or file, missing class, or a
            class that is not an :class:`~agents.api.AutonomousAgent` subclass. The message
            is one line and lists the valid names.
    """
    target = AGENTS.get(spec, spec)
    module_part, sep, class_name = target.rpartition(":")
    if not sep or not module_part or not class_name:
        raise AgentNotFoundError(f"unknown agent {spec!r}; {_choices()}")
    if _is_path(module_part):
        path = Path(module_part).expanduser().resolve()
        if not path.is_file():
            raise AgentNotFoundError(f"agent {spec!r}: file {module_part} does not exist; "
                                     f"{_choices()}")
        module = _load_file_module(path, spec)
    else:
        module = _import_module(module_part, spec)
    cls = getattr(module, class_name, None)
    if cls is None:
        found = sorted(n for n, v in vars(module).items()
                       if inspect.isclass(v) and issubclass(v, AutonomousAgent)
                       and v is not AutonomousAgent)
        raise AgentNotFoundError(
            f"agent {spec!r}: {module_part} has no class {class_name!r}"
            + (f"; agent classes there: {', '.join(found)}" if found else "")
        )
    if not (inspect.isclass(cls) and issubclass(cls, AutonomousAgent)):
        raise AgentNotFoundError(
            f"agent {spec!r}: {class_name} is not a subclass of agents.api.AutonomousAgent"
        )
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(cls.__abstractmethods__))
        raise AgentNotFoundError(f"agent {spec!r}: {class_name} does not implement {missing}")
    return cls


def _is_path(module_part: str) -> bool:
    return module_part.endswith(".py") or "/" in module_part or "\\" in module_part


def canonical_spec(spec: str) -> str:
    """``spec`` with a file path made absolute, so other processes resolve the same agent."""
    if spec in AGENTS:
        return spec
    module_part, sep, class_name = spec.rpartition(":")
    if sep and _is_path(module_part):
        return f"{Path(module_part).expanduser().resolve()}:{class_name}"
    return spec


def agent_label(spec: str) -> str:
    """A short name for file paths and tables: the registered name, else the class name."""
    if spec in AGENTS:
        return spec
    return spec.rpartition(":")[2] or spec
