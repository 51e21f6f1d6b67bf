"""The suite loop: order, resume (also after SIGKILL), nothing lost or duplicated."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import pytest

from harness.runner.episode import EpisodeConfig
from harness.runner.pool import PoolConfig
from harness.runner.suite_runner import ResumeError, RunSpec, plan_tasks, run_suite
from metrics.io import read_run, write_run
from metrics.records import RouteResult, RouteStatus
from routes.load import parse_suite

ROOT = Path(__file__).resolve().parents[3]


def _suite(n: int = 4):
    return parse_suite({
        "version": 1, "suite": "fake", "default_profile": "lb1",
        "routes": [{"route_id": f"r{i}", "town": "town01", "keypoints": [[0, 0], [100, 0]],
                    "weather": "Clear", "daytime": "Noon", "traffic_density": 0.0,
                    "pedestrian_density": 0.0, "seed": 10 * i} for i in range(n)],
    }, "fake.json")


def fake_work(task, config, report):
    """Deterministic in (route, repetition, seed); finishes out of order."""
    time.sleep(0.02 * ((task.index * 7 + task.repetition * 3) % 4))
    seed = task.route.seed + config.seed_offset + task.repetition
    return RouteResult(task.route.route_id, task.repetition, RouteStatus.COMPLETED, (),
                       float(seed % 100), 100.0, float(seed), 0.0, "town01", "Clear", "Noon")


def _spec(out: Path, workers: int = 1, resume: bool = False, reps: int = 2) -> RunSpec:
    return RunSpec(suite=_suite(), agent_name="fake", out_dir=out, profile="lb1",
                   repetitions=reps, resume=resume,
                   episode=EpisodeConfig(agent="fake", profile="lb1"),
                   pool=PoolConfig(workers=workers))


def _records(out: Path) -> list[dict]:
    data = json.loads((out / "results.json").read_text())
    return data["_checkpoint"]["records"]


def test_order_and_records_do_not_depend_on_worker_count(tmp_path):
    one = run_suite(_spec(tmp_path / "w1", workers=1), work_fn=fake_work)
    two = run_suite(_spec(tmp_path / "w2", workers=2), work_fn=fake_work)
    keys = [(r.route_id, r.repetition) for r in one.results]
    assert keys == [(f"r{i}", k) for i in range(4) for k in range(2)]
    assert one.results == two.results
    assert _records(tmp_path / "w1") == _records(tmp_path / "w2")
    assert [r["route_id"] for r in _records(tmp_path / "w1")][:2] == [
        "RouteScenario_r0_rep0", "RouteScenario_r0_rep1"]


def test_resume_runs_only_the_missing_records(tmp_path):
    spec = _spec(tmp_path)
    tasks = plan_tasks(spec.suite, 2)
    done = [fake_work(t, spec.episode, None) for t in tasks[:3]]
    write_run(tmp_path, done, agent="fake", suite="fake", profile="lb1", repetitions=2,
              total_routes=8)
    ran = []
    outcome = run_suite(replace(spec, resume=True),
                        on_result=lambda task, result: ran.append(task.key),
                        work_fn=fake_work)
    assert outcome.kept == 3 and not outcome.interrupted
    assert sorted(ran) == [t.key for t in tasks[3:]]
    results, meta = read_run(tmp_path)
    assert [(r.route_id, r.repetition) for r in results] == [
        (t.route.route_id, t.repetition) for t in tasks]
    assert tuple(results) == outcome.results


def test_rerun_crashed_drives_again_only_the_crashed_records(tmp_path):
    spec = _spec(tmp_path)
    tasks = plan_tasks(spec.suite, 2)
    done = [fake_work(t, spec.episode, None) for t in tasks[:5]]
    crashed = {1: RouteStatus.SIMULATION_CRASHED, 3: RouteStatus.AGENT_CRASHED,
               4: RouteStatus.SIMULATION_CRASHED}
    for i, status in crashed.items():
        done[i] = replace(done[i], status=status, route_completion=0.0, extras={"failure": "x"})
    write_run(tmp_path, done, agent="fake", suite="fake", profile="lb1", repetitions=2,
              total_routes=8)
    ran = []
    kept_only = run_suite(replace(spec, resume=True),
                          on_result=lambda task, result: ran.append(task.key),
                          work_fn=fake_work)  # a plain resume keeps every crash
    assert kept_only.rerun == () and sorted(ran) == [t.key for t in tasks[5:]]
    assert [r.status for r in kept_only.results[:5]] == [d.status for d in done]
    ran.clear()
    outcome = run_suite(replace(spec, resume=True, rerun_crashed=True),
                        on_result=lambda task, result: ran.append(task.key),
                        work_fn=fake_work)
    assert outcome.rerun == ("RouteScenario_r0_rep1", "RouteScenario_r2_rep0")
    assert sorted(ran) == [tasks[1].key, tasks[4].key]
    assert outcome.kept == 6  # 8 stored, 2 driven again
    fresh = [fake_work(t, spec.episode, None) for t in tasks]
    assert outcome.results[1] == fresh[1] and outcome.results[4] == fresh[4]
    assert outcome.results[3].status is RouteStatus.AGENT_CRASHED  # the agent's own result
    assert read_run(tmp_path)[0] == list(outcome.results)
    with pytest.raises(ValueError, match="rerun_crashed needs resume"):
        run_suite(replace(spec, rerun_crashed=True), work_fn=fake_work)


def test_resume_refuses_another_run(tmp_path):
    write_run(tmp_path, [], agent="other", suite="fake", profile="lb1", repetitions=2,
              total_routes=8)
    with pytest.raises(ResumeError, match="agent 'other' there, 'fake' now"):
        run_suite(_spec(tmp_path, resume=True), work_fn=fake_work)


def test_resume_refuses_records_outside_the_run(tmp_path):
    stray = RouteResult("zz", 0, RouteStatus.COMPLETED, (), 100.0, 100.0, 1.0, 0.0,
                        "town01", "Clear", "Noon")
    write_run(tmp_path, [stray], agent="fake", suite="fake", profile="lb1", repetitions=2,
              total_routes=8)
    with pytest.raises(ResumeError, match="RouteScenario_zz_rep0"):
        run_suite(_spec(tmp_path, resume=True), work_fn=fake_work)


def test_resume_adds_routes_and_drives_only_theirs(tmp_path):
    spec = _spec(tmp_path)
    first = run_suite(replace(spec, suite=spec.suite.subset(["r1", "r3"])), work_fn=fake_work)
    ran = []
    outcome = run_suite(replace(spec, resume=True),
                        on_result=lambda task, result: ran.append(task.route.route_id),
                        work_fn=fake_work)
    assert outcome.kept == 4 and sorted(set(ran)) == ["r0", "r2"] and len(ran) == 4
    assert [(r.route_id, r.repetition) for r in outcome.results] == [
        (f"r{i}", k) for i in range(4) for k in range(2)]
    assert {r.route_id: r for r in outcome.results}["r3"] == first.results[-1]
    assert json.loads((tmp_path / "ib-eval.json").read_text())["route_ids"] == [
        "r0", "r1", "r2", "r3"]
    assert read_run(tmp_path)[1].total_routes == 8


def test_resume_never_drops_or_changes_a_route(tmp_path):
    spec = _spec(tmp_path)
    run_suite(replace(spec, suite=spec.suite.subset(["r0", "r1", "r2"])), work_fn=fake_work)
    with pytest.raises(ResumeError, match=r"route_ids, routes_sha256 \(a resume may add"):
        run_suite(replace(spec, suite=spec.suite.subset(["r0", "r1"]), resume=True),
                  work_fn=fake_work)
    routes = list(spec.suite.routes)
    routes[1] = replace(routes[1], seed=11)  # a kept route changed since its records
    changed = replace(spec.suite, routes=tuple(routes))
    with pytest.raises(ResumeError, match="routes_sha256"):
        run_suite(replace(spec, suite=changed, resume=True), work_fn=fake_work)
    assert len(_records(tmp_path)) == 6  # the refused resumes touched nothing


DRIVER = """
import sys, time
sys.path.insert(0, {tests!r})
from pathlib import Path
import test_suite_runner as t
from harness.runner.suite_runner import run_suite

def slow(task, config, report):
    time.sleep(0.4)
    return t.fake_work(task, config, report)

run_suite(t._spec(Path({out!r}), workers=2, resume=True), work_fn=slow)
"""


def test_sigkill_mid_suite_then_resume_loses_and_duplicates_nothing(tmp_path):
    out = tmp_path / "run"
    script = tmp_path / "driver.py"
    script.write_text(textwrap.dedent(DRIVER.format(tests=str(Path(__file__).parent),
                                                    out=str(out))))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, str(script)], cwd=ROOT, env=env,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if (out / "results.json").exists() and len(_records(out)) >= 3:
                break
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)  # the runner and its workers, mid-suite
    finally:
        proc.wait(10)
    before = _records(out)
    assert 3 <= len(before) < 8, "the kill should land mid-suite"
    outcome = run_suite(_spec(out, workers=2, resume=True), work_fn=fake_work)
    after = _records(out)
    assert not list(out.glob(".*.tmp")), "a temp file of the killed writer was left"
    names = [r["route_id"] for r in after]
    assert len(names) == len(set(names)) == 8
    assert outcome.kept == len(before)
    kept = {r["route_id"]: r for r in before}
    assert all(r == kept[r["route_id"]] | {"index": r["index"]} for r in after
               if r["route_id"] in kept)


def test_resume_refuses_other_options(tmp_path):
    run_suite(_spec(tmp_path), work_fn=fake_work)
    other_seed = replace(_spec(tmp_path, resume=True),
                         episode=EpisodeConfig(agent="fake", profile="lb1", seed_offset=5))
    with pytest.raises(ResumeError, match="was run with other seed_offset"):
        run_suite(other_seed, work_fn=fake_work)
    other_routes = replace(_spec(tmp_path, resume=True), suite=_suite().subset(["r0", "r1"]))
    with pytest.raises(ResumeError, match="route_ids, routes_sha256"):
        run_suite(other_routes, work_fn=fake_work)
    outcome = run_suite(_spec(tmp_path, resume=True), work_fn=fake_work)  # same: fine
    assert outcome.kept == 8


def test_resume_with_more_repetitions_drives_only_the_new_ones(tmp_path):
    one = run_suite(_spec(tmp_path, reps=1), work_fn=fake_work)
    ran = []
    three = run_suite(_spec(tmp_path, resume=True, reps=3),
                      on_result=lambda task, result: ran.append(task.key), work_fn=fake_work)
    assert three.kept == 4 and sorted(k for _, k in ran) == [1] * 4 + [2] * 4
    fresh = run_suite(_spec(tmp_path / "fresh", reps=3), work_fn=fake_work)
    assert three.results == fresh.results  # same records as a 3-repetition run
    assert all(r in three.results for r in one.results)
    results, meta = read_run(tmp_path)
    assert meta.repetitions == 3 and meta.total_routes == 12 and len(results) == 12
    assert json.loads((tmp_path / "ib-eval.json").read_text())["repetitions"] == 3


def test_resume_refuses_fewer_repetitions(tmp_path):
    run_suite(_spec(tmp_path, reps=2), work_fn=fake_work)
    with pytest.raises(ResumeError, match="was run with other repetitions"):
        run_suite(_spec(tmp_path, resume=True, reps=1), work_fn=fake_work)
    (tmp_path / "ib-eval.json").unlink()  # the records' own metadata refuses it too
    with pytest.raises(ResumeError, match="repetitions 2 there, 1 now"):
        run_suite(_spec(tmp_path, resume=True, reps=1), work_fn=fake_work)


def _with_config(out: Path, config: Path, resume: bool = False) -> RunSpec:
    return replace(_spec(out, resume=resume), episode=EpisodeConfig(
        agent="fake", profile="lb1", agent_config=str(config)))


def test_resume_counts_the_agent_config_by_its_bytes(tmp_path):
    here, there = tmp_path / "checkout-a" / "c.json", tmp_path / "checkout-b" / "c.json"
    for f in (here, there):
        f.parent.mkdir()
        f.write_text('{"model_every": 4}\n')
    out = tmp_path / "run"
    run_suite(_with_config(out, here), work_fn=fake_work)
    stored = json.loads((out / "ib-eval.json").read_text())
    assert stored["agent_config"] == str(here) and len(stored["agent_config_sha256"]) == 64
    # the same bytes under another path (another checkout): the records stay valid
    assert run_suite(_with_config(out, there, resume=True), work_fn=fake_work).kept == 8
    there.write_text('{"model_every": 2}\n')  # the same path, other bytes: refused
    with pytest.raises(ResumeError, match="was run with other agent_config_sha256"):
        run_suite(_with_config(out, there, resume=True), work_fn=fake_work)


def test_resume_of_an_identity_without_the_hash_compares_the_path(tmp_path):
    config = tmp_path / "c.json"
    config.write_text("{}\n")
    out = tmp_path / "run"
    run_suite(_with_config(out, config), work_fn=fake_work)
    path = out / "ib-eval.json"
    old = json.loads(path.read_text())
    del old["agent_config_sha256"]  # as ib-eval wrote it before the hash
    path.write_text(json.dumps(old))
    assert run_suite(_with_config(out, config, resume=True), work_fn=fake_work).kept == 8
    path.write_text(json.dumps(old))  # the resume wrote the hash; take it out again
    moved = tmp_path / "d.json"
    moved.write_text("{}\n")
    with pytest.raises(ResumeError, match="was run with other agent_config;"):
        run_suite(_with_config(out, moved, resume=True), work_fn=fake_work)


def test_resume_refuses_other_kernels_and_reads_an_identity_without_them_as_native(tmp_path):
    run_suite(_spec(tmp_path), work_fn=fake_work)
    path = tmp_path / "ib-eval.json"
    stored = json.loads(path.read_text())
    assert stored["kernels"] == "native"
    del stored["kernels"]  # as ib-eval wrote it before --kernels
    path.write_text(json.dumps(stored))
    assert run_suite(_spec(tmp_path, resume=True), work_fn=fake_work).kept == 8
    path.write_text(json.dumps({**stored, "kernels": "portable"}))
    with pytest.raises(ResumeError, match="was run with other kernels;"):
        run_suite(_spec(tmp_path, resume=True), work_fn=fake_work)


def test_resume_refuses_another_world_and_reads_an_identity_without_it_as_v1(tmp_path):
    from harness.world.config import WORLD_VERSIONS

    run_suite(_spec(tmp_path), work_fn=fake_work)
    path = tmp_path / "ib-eval.json"
    stored = json.loads(path.read_text())
    assert stored["world"] == "v1"
    del stored["world"]  # as ib-eval wrote it before --world
    path.write_text(json.dumps(stored))
    assert run_suite(_spec(tmp_path, resume=True), work_fn=fake_work).kept == 8
    v2 = _spec(tmp_path, resume=True)
    v2 = replace(v2, episode=replace(v2.episode, world=WORLD_VERSIONS["v2"]))
    with pytest.raises(ResumeError, match="was run with other world;"):
        run_suite(v2, work_fn=fake_work)
    assert json.loads(path.read_text())["world"] == "v1"  # the refusal wrote nothing
