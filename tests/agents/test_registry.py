"""The agent registry: names, module paths and file paths; one-line errors."""

from __future__ import annotations

import pytest

from agents.api import AutonomousAgent
from agents.registry import (
    AGENTS,
    AgentNotFoundError,
    agent_label,
    agent_names,
    canonical_spec,
    resolve_agent,
)

AGENT_FILE = """
from agents.api import AutonomousAgent, VehicleControl

class Straight(AutonomousAgent):
    def run_step(self, input_data, timestamp):
        return VehicleControl(throttle=0.3)

class NotAnAgent:
    pass
"""


def test_builtin_names_are_lazy_import_paths():
    assert agent_names() == ("expert", "rule-based", "interactionnet", "interactionnet-I",
                             "interactionnet-II", "interactionnet-III")
    assert all(":" in target for target in AGENTS.values())


def test_file_path_agent(tmp_path):
    path = tmp_path / "my_agent.py"
    path.write_text(AGENT_FILE)
    cls = resolve_agent(f"{path}:Straight")
    assert issubclass(cls, AutonomousAgent) and cls.__name__ == "Straight"
    assert cls().run_step({}, 0.0).throttle == 0.3
    assert resolve_agent(f"{path}:Straight") is cls  # same file, same module


def test_module_path_agent_must_be_concrete():
    with pytest.raises(AgentNotFoundError, match="does not implement run_step"):
        resolve_agent("agents.api:AutonomousAgent")


@pytest.mark.parametrize("spec, match", [
    ("expertt", "unknown agent 'expertt'; valid names: expert, rule-based, interactionnet"),
    ("no_such_module_xyz:Agent", "importing module 'no_such_module_xyz' failed"),
    ("agents.api:Nope", "agents.api has no class 'Nope'"),
    ("agents.api:Track", "Track is not a subclass of agents.api.AutonomousAgent"),
    ("missing/dir/agent.py:A", "file missing/dir/agent.py does not exist"),
])
def test_bad_specs_are_one_clear_line(spec, match):
    with pytest.raises(AgentNotFoundError, match=match) as info:
        resolve_agent(spec)
    assert "\n" not in str(info.value)


def test_file_agent_errors(tmp_path):
    path = tmp_path / "my_agent.py"
    path.write_text(AGENT_FILE)
    with pytest.raises(AgentNotFoundError, match="has no class 'Curvy'; agent classes there: "
                                                 "Straight"):
        resolve_agent(f"{path}:Curvy")
    with pytest.raises(AgentNotFoundError, match="NotAnAgent is not a subclass"):
        resolve_agent(f"{path}:NotAnAgent")
    broken = tmp_path / "broken.py"
    broken.write_text("raise RuntimeError('boom at import')\n")
    with pytest.raises(AgentNotFoundError, match="RuntimeError: boom at import"):
        resolve_agent(f"{broken}:X")


def test_canonical_spec_and_label(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert canonical_spec("expert") == "expert"
    assert canonical_spec("pkg.mod:Cls") == "pkg.mod:Cls"
    assert canonical_spec("a/b.py:Cls") == f"{tmp_path}/a/b.py:Cls"
    assert agent_label("rule-based") == "rule-based"
    assert agent_label("a/b.py:Cls") == "Cls"
