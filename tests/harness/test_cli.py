"""``ib-eval`` bad input: one clear line, exit code 2, nothing left behind."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli import eval_main

ROOT = Path(__file__).resolve().parents[2]
AGENT = """
from agents.api import AutonomousAgent, VehicleControl

class Idle(AutonomousAgent):
    def run_step(self, input_data, timestamp):
        return VehicleControl(brake=1.0)
"""
ROUTES = {
    "version": 1, "suite": "mine", "default_profile": "lb1",
    "routes": [{"route_id": "0", "town": "town01", "keypoints": [[0, 0], [50, 0]],
                "weather": "Clear", "daytime": "Noon", "traffic_density": 0.0,
                "pedestrian_density": 0.0, "seed": 1}],
}


@pytest.fixture
def files(tmp_path):
    agent = tmp_path / "idle.py"
    agent.write_text(AGENT)
    routes = tmp_path / "routes.json"
    routes.write_text(json.dumps(ROUTES))
    return {"agent": f"{agent}:Idle", "routes": str(routes), "tmp": tmp_path}


def _fails(argv: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as info:
        eval_main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ib-eval: error: ")
    assert "\n" not in err and "Traceback" not in err
    return err


def test_unknown_suite_lists_the_suites(capsys, files):
    err = _fails(["--suite", "nosuch", "--agent", files["agent"]], capsys)
    assert "unknown suite 'nosuch'; choose one of:" in err


def test_unknown_agent_lists_the_names(capsys, files):
    err = _fails(["--routes", files["routes"], "--agent", "expret"], capsys)
    assert "unknown agent 'expret'; valid names: expert, rule-based, interactionnet" in err


def test_malformed_route_file_names_file_route_and_field(capsys, files):
    bad = json.loads(json.dumps(ROUTES))
    bad["routes"][0]["daytime"] = "Midnight"
    path = files["tmp"] / "bad.json"
    path.write_text(json.dumps(bad))
    err = _fails(["--routes", str(path), "--agent", files["agent"]], capsys)
    assert f"{path}: route '0': field 'daytime': 'Midnight' is not one of" in err
    path.write_text("{not json")
    assert "not valid JSON" in _fails(["--routes", str(path), "--agent", files["agent"]],
                                      capsys)


def test_unwritable_out_dir_leaves_nothing_behind(capsys, files):
    blocker = files["tmp"] / "a_file"
    blocker.write_text("x")
    err = _fails(["--routes", files["routes"], "--agent", files["agent"],
                  "--out", str(blocker / "run")], capsys)
    assert "is not writable" in err
    err = _fails(["--routes", files["routes"], "--agent", files["agent"],
                  "--out", str(blocker)], capsys)
    assert "is a file, not a directory" in err
    err = _fails(["--routes", files["routes"], "--agent", files["agent"], "--out",
                  str(files["tmp"] / "new" / "run"), "--junit", str(blocker / "j.xml")], capsys)
    assert "--junit folder" in err
    assert not (files["tmp"] / "new").exists(), "validation must not leave an out dir"


@pytest.mark.parametrize("extra, match", [
    (["--route-ids", "0,7"], "unknown route id(s) 7; valid ids: 0"),
    (["--profile", "lb3"], "unknown scoring profile 'lb3'; choose one of: lb1"),
    (["--fail-on", "red_light,speeding"], "unknown infraction kind 'speeding'"),
    (["--repetitions", "0"], "--repetitions"),
    (["--step-timeout", "-1"], "--step-timeout"),
    (["--fail-under", "120"], "--fail-under"),
    (["--backend", "slurm"], "--backend"),
    (["--ray-address", "auto"], "--ray-address needs --backend ray"),
    (["--resume"], "--resume needs --out DIR"),
    (["--agent-config", "/no/such/config.yaml"], "--agent-config /no/such/config.yaml"),
])
def test_bad_options(capsys, files, extra, match):
    assert match in _fails(["--routes", files["routes"], "--agent", files["agent"], *extra],
                           capsys)


def test_missing_source_and_both_sources(capsys, files):
    assert "one of the arguments --suite --routes is required" in _fails(
        ["--agent", files["agent"]], capsys)
    assert "not allowed with argument" in _fails(
        ["--suite", "smoke", "--routes", files["routes"], "--agent", files["agent"]], capsys)


def test_existing_run_needs_resume(capsys, files):
    out = files["tmp"] / "run"
    out.mkdir()
    (out / "results.json").write_text("{}")
    err = _fails(["--routes", files["routes"], "--agent", files["agent"], "--out", str(out)],
                 capsys)
    assert "already holds a run" in err


def test_console_script_exits_2_with_one_line():
    exe = Path(sys.executable).parent / "ib-eval"
    proc = subprocess.run([str(exe), "--suite", "nosuch", "--agent", "expert"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ib-eval: error: unknown suite")
