"""``ib-eval`` bad input: one clear line, exit code 2, nothing left behind."""

from __future__ import annotations

import json
import os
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


def test_missing_or_corrupt_checkpoint_is_bad_input(capsys, files):
    out = files["tmp"] / "run"
    err = _fails(["--routes", files["routes"], "--agent", "interactionnet",
                  "--agent-config", str(files["routes"]), "--out", str(out)], capsys)
    assert "agent interactionnet cannot be set up:" in err
    assert not out.exists()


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
    (["--kernels", "fast"], "argument --kernels: invalid choice: 'fast'"),
    (["--world", "v0"], "argument --world: invalid choice: 'v0'"),
    (["--resume"], "--resume needs --out DIR"),
    (["--rerun-crashed"], "--rerun-crashed needs --resume --out DIR"),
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


def test_portable_kernels_that_cannot_run_are_bad_input_and_leave_nothing(capsys, files,
                                                                           monkeypatch):
    from harness.runner import kernels

    monkeypatch.setattr(kernels, "portable_problem", lambda: None)  # any CPU
    monkeypatch.setenv("MKL_CBWR", "AUTO")
    out = files["tmp"] / "run"
    err = _fails(["--routes", files["routes"], "--agent", files["agent"], "--kernels",
                  "portable", "--out", str(out)], capsys)
    assert err == ("ib-eval: error: --kernels portable sets MKL_CBWR=COMPATIBLE,STRICT, but "
                   "MKL_CBWR=AUTO is set; unset it")
    assert not out.exists() and kernels._mode is kernels.KernelMode.NATIVE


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


# --------------------------------------------------------------------------- real runs

FAULTS = ROOT / "tests" / "harness" / "runner" / "fault_agents.py"
RUN_FILES = ("results.json", "routes.csv", "summary.csv", "tables.csv", "run.json")


def _run(argv: list[str]) -> int:
    with pytest.raises(SystemExit) as info:
        eval_main(argv)
    return info.value.code


def _records(out: Path, strip_wall: bool = True) -> list[dict]:
    data = json.loads((out / "results.json").read_text())
    records = data["_ib"]["records"]  # our typed records beside the CARLA ones
    if strip_wall:
        for r in records:
            r["duration_system_s"] = 0.0
            r["extras"] = {k: v for k, v in r["extras"].items() if not k.startswith("wall_")}
    return records


def test_smoke_suite_subprocess_writes_valid_files(tmp_path):
    """``ib-eval --suite smoke --agent expert``, as ``AGENT=expert make eval`` runs it."""
    from metrics.io import read_run
    from metrics.records import RouteStatus

    out = tmp_path / "run"
    exe = Path(sys.executable).parent / "ib-eval"
    proc = subprocess.run([str(exe), "--suite", "smoke", "--agent", "expert", "--workers", "2",
                           "--out", str(out), "--junit", str(tmp_path / "junit.xml")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert all((out / f).is_file() for f in RUN_FILES + ("ib-eval.json",))
    results, meta = read_run(out)
    assert [r.record_name for r in results] == [f"RouteScenario_{i}_rep0" for i in range(3)]
    assert meta.suite == "smoke" and meta.agent == "expert" and meta.total_routes == 3
    assert all(isinstance(r.status, RouteStatus) and r.duration_game_s > 0 for r in results)
    assert "DS" in proc.stdout and "3/3 records (lb1)" in proc.stdout
    assert (tmp_path / "junit.xml").read_text().count("<testcase ") == 3
    data = json.loads((out / "results.json").read_text())
    assert data["_checkpoint"]["progress"] == [3, 3]
    assert [r["route_id"] for r in data["_checkpoint"]["records"]] == [
        f"RouteScenario_{i}_rep0" for i in range(3)]
    lines = (out / "routes.csv").read_text().splitlines()
    assert len(lines) == 4 and lines[0].startswith("route_id,repetition,town")


def test_workers_1_and_2_give_the_same_records(tmp_path):
    base = ["--suite", "smoke", "--agent", f"{FAULTS}:Straight", "--quiet", "--seed", "3"]
    assert _run(base + ["--out", str(tmp_path / "w1"), "--workers", "1"]) == 0
    assert _run(base + ["--out", str(tmp_path / "w2"), "--workers", "2"]) == 0
    assert _records(tmp_path / "w1") == _records(tmp_path / "w2")
    assert (tmp_path / "w1" / "routes.csv").read_text().count("\n") == 4


def test_fail_under_exits_1_after_writing_every_file(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--suite", "smoke", "--route-ids", "1", "--agent", f"{FAULTS}:Straight",
            "--quiet", "--out", str(out), "--fail-under", "90"]
    assert _run(argv) == 1  # the straight agent leaves the turning route 1
    assert "below --fail-under 90" in capsys.readouterr().err
    assert all((out / f).is_file() for f in RUN_FILES)


def test_a_dying_worker_is_retried_then_simulation_crashed(tmp_path):
    out = tmp_path / "run"
    argv = ["--suite", "smoke", "--route-ids", "0,2", "--agent", f"{FAULTS}:KillWorker",
            "--quiet", "--out", str(out), "--workers", "2"]
    assert _run(argv) == 0  # route failures are not process failures
    records = _records(out)
    assert [r["status"] for r in records] == ["Failed - Simulation crashed"] * 2
    assert all("2 attempt(s)" in r["extras"]["failure"] for r in records)


def test_rerun_crashed_mends_the_crashed_records_of_a_run(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    argv = ["--suite", "smoke", "--route-ids", "0,2", "--agent",
            f"{FAULTS}:KillWorkerWhileFlagged", "--quiet", "--out", str(out)]
    monkeypatch.setenv("IB_TEST_KILL_WORKER", "1")  # the workers inherit it
    assert _run(argv) == 0
    err = capsys.readouterr().err
    assert "2 record(s) ended 'Failed - Simulation crashed'" in err
    assert f"--resume --rerun-crashed --out {out}" in err
    monkeypatch.delenv("IB_TEST_KILL_WORKER")
    assert _run(argv + ["--resume"]) == 0  # a plain resume keeps them
    assert [r["status"] for r in _records(out)] == ["Failed - Simulation crashed"] * 2
    capsys.readouterr()
    assert _run(argv + ["--resume", "--rerun-crashed"]) == 0
    err = capsys.readouterr().err
    assert ("drove again 2 crashed record(s): RouteScenario_0_rep0, RouteScenario_2_rep0"
            in err) and "ended 'Failed" not in err
    straight = tmp_path / "straight"
    assert _run(["--suite", "smoke", "--route-ids", "0,2", "--agent", f"{FAULTS}:Straight",
                 "--quiet", "--out", str(straight)]) == 0
    assert _records(out) == _records(straight)  # the records a healthy run drives
    assert _run(argv + ["--resume", "--rerun-crashed"]) == 0
    assert "--rerun-crashed: no kept record had crashed" in capsys.readouterr().err


def test_world_v2_is_named_in_the_identity_and_the_records(tmp_path):
    argv = ["--suite", "smoke", "--route-ids", "0", "--agent", f"{FAULTS}:Straight", "--quiet"]
    assert _run(argv + ["--out", str(tmp_path / "v1")]) == 0
    assert _run(argv + ["--out", str(tmp_path / "v2"), "--world", "v2"]) == 0
    for name in ("v1", "v2"):
        assert json.loads((tmp_path / name / "ib-eval.json").read_text())["world"] == name
    assert "world" not in _records(tmp_path / "v1")[0]["extras"]  # v1 records as before
    assert _records(tmp_path / "v2")[0]["extras"]["world"] == "v2"


def test_sigkill_mid_suite_then_resume(tmp_path):
    import os
    import signal
    import time

    out = tmp_path / "run"
    exe = Path(sys.executable).parent / "ib-eval"
    argv = [str(exe), "--suite", "smoke", "--agent", f"{FAULTS}:SlowStraight", "--quiet",
            "--out", str(out)]
    proc = subprocess.Popen(argv, cwd=tmp_path, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "results.json").exists() and len(_records(out)) >= 1:
                break
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(10)
    before = _records(out, strip_wall=False)
    assert 1 <= len(before) < 3, "the kill should land mid-suite"
    assert _run(argv[1:] + ["--resume"]) == 0
    after = _records(out, strip_wall=False)
    assert [r["route_id"] for r in after] == ["0", "1", "2"]
    assert after[:len(before)] == before  # kept as they were, byte for byte


def test_sigint_stops_cleanly_keeping_finished_records(tmp_path):
    import os
    import signal
    import time

    exe = Path(sys.executable).parent / "ib-eval"
    for attempt in range(3):  # on a starved machine the suite may end before Ctrl-C lands
        out = tmp_path / f"run{attempt}"
        argv = [str(exe), "--suite", "smoke", "--agent", f"{FAULTS}:SlowStraight", "--quiet",
                "--out", str(out), "--workers", "2"]
        # A shell's background job ignores SIGINT and its children inherit that (Python keeps
        # an inherited SIG_IGN): give ib-eval the default disposition, as a terminal would.
        proc = subprocess.Popen(argv, cwd=tmp_path, start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "results.json").exists() and len(_records(out)) >= 1:
                break
            time.sleep(0.05)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the runner and its workers
        stdout, stderr = proc.communicate(timeout=60)
        # A whole suite written with exit 0: it ended before Ctrl-C could land (seen on a
        # starved machine, even after the poll above). Try again; a runner that ignores
        # Ctrl-C ends so every time and fails below.
        if not (proc.returncode == 0 and len(_records(out)) == 3):
            break  # the signal landed mid-suite (or something else went wrong: checked below)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "--resume" in stderr
    kept = _records(out)
    assert 1 <= len(kept) < 3
    assert all(r["status"] == "Completed" or r["status"].startswith("Failed - Agent")
               for r in kept), "an interrupted record must not be written as a failure"
    assert _run(argv[1:] + ["--resume"]) == 0
    assert [r["route_id"] for r in _records(out)] == ["0", "1", "2"]


def test_ray_backend_matches_the_process_backend(tmp_path):
    base = ["--suite", "smoke", "--route-ids", "0", "--agent", f"{FAULTS}:Straight",
            "--quiet"]
    assert _run(base + ["--out", str(tmp_path / "p")]) == 0
    assert _run(base + ["--out", str(tmp_path / "r"), "--backend", "ray", "--workers",
                        "1"]) == 0
    assert _records(tmp_path / "p") == _records(tmp_path / "r")


@pytest.mark.slow
def test_ray_backend_full_smoke_suite_two_workers(tmp_path):
    base = ["--suite", "smoke", "--agent", f"{FAULTS}:Straight", "--quiet", "--repetitions",
            "2"]
    assert _run(base + ["--out", str(tmp_path / "p"), "--workers", "2"]) == 0
    assert _run(base + ["--out", str(tmp_path / "r"), "--backend", "ray", "--workers",
                        "2"]) == 0
    assert _records(tmp_path / "p") == _records(tmp_path / "r")


def test_resume_says_so_when_kept_records_came_from_other_kernels(tmp_path, files, capsys):
    out = tmp_path / "run"
    argv = ["--routes", files["routes"], "--agent", f"{FAULTS}:Straight", "--quiet",
            "--out", str(out)]
    assert _run(argv) == 0
    assert "note:" not in capsys.readouterr().err  # a fresh run: one machine's kernels
    assert _run(argv + ["--resume", "--repetitions", "2"]) == 0
    assert "note:" not in capsys.readouterr().err  # kept on this machine too
    data = json.loads((out / "results.json").read_text())
    data["_ib"]["records"][0]["extras"]["kernels"]["cpu"] = "another machine's CPU"
    (out / "results.json").write_text(json.dumps(data))
    assert _run(argv + ["--resume", "--repetitions", "3"]) == 0
    err = capsys.readouterr().err
    assert "ib-eval: note: 1 of 3 driven records are not known to come from this" in err
    assert "(1 name others, 0 name none)" in err


def test_a_portable_run_names_its_kernels_and_resumes_only_as_portable(tmp_path, files):
    from harness.runner.kernels import PORTABLE_ENV, portable_problem

    if (problem := portable_problem()) is not None:
        pytest.skip(problem)
    out = tmp_path / "run"
    exe = Path(sys.executable).parent / "ib-eval"
    env = {k: v for k, v in os.environ.items() if k not in PORTABLE_ENV}
    argv = [str(exe), "--routes", files["routes"], "--agent", f"{FAULTS}:Straight", "--quiet",
            "--out", str(out)]
    proc = subprocess.run(argv + ["--kernels", "portable"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "ib-eval.json").read_text())["kernels"] == "portable"
    fp = _records(out)[0]["extras"]["kernels"]
    assert fp["mode"] == "portable" and {k: fp["env"][k] for k in PORTABLE_ENV} == PORTABLE_ENV
    proc = subprocess.run(argv + ["--resume"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith("was run with other kernels; use the same options or "
                                        "another --out")
