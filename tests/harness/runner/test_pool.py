"""The process pool: every task gets exactly one record, dead workers are retried once."""

from __future__ import annotations

import os
import time

import pytest

from harness.runner.episode import EpisodeConfig, EpisodeProgress, EpisodeTask
from harness.runner.kernels import PORTABLE_ENV, KernelMode
from harness.runner.pool import Backend, PoolConfig, run_tasks
from metrics.records import RouteResult, RouteStatus
from routes.spec import RouteSpec

CONFIG = EpisodeConfig(agent="unused")


def _tasks(n: int, reps: int = 1) -> list[EpisodeTask]:
    return [EpisodeTask(i, k, RouteSpec(route_id=str(i), town="town01",
                                        keypoints=((0.0, 0.0), (30.0, 40.0))))
            for i in range(n) for k in range(reps)]


def _ok(task, config, report) -> RouteResult:
    if report is not None:
        report(EpisodeProgress(task.key, 50.0, 1.0, 0.1))
    return RouteResult(task.route.route_id, task.repetition, RouteStatus.COMPLETED, (),
                       100.0, 50.0, 1.0 + task.index, 0.0, "town01", "Clear", "Noon",
                       extras={"pid": os.getpid()})


def _threads(task, config, report) -> RouteResult:
    from harness.runner.threads import native_threads

    result = _ok(task, config, report)
    result.extras["threads"] = native_threads()
    return result


def _die_on_route_1(task, config, report) -> RouteResult:
    if task.index == 1:
        os._exit(3)
    return _ok(task, config, report)


def _die_first_attempt(task, config, report) -> RouteResult:
    marker = os.environ["IB_TEST_MARKER"] + f".{task.index}"
    if task.index == 0 and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(4)
    return _ok(task, config, report)


def _hang(task, config, report) -> RouteResult:
    if task.index == 0:
        time.sleep(60)
    return _ok(task, config, report)


def _strip_wall(r: RouteResult) -> RouteResult:
    """The record without its wall times (the only fields that may differ between runs)."""
    return r.reproducible_part()


TWO = PoolConfig(workers=2)


def _collect(tasks, work_fn, pool=TWO, progress=None):
    got: dict[tuple[int, int], RouteResult] = {}

    def on_result(task, result):
        assert task.key not in got, "a record was delivered twice"
        got[task.key] = result

    run_tasks(tasks, CONFIG, pool, on_result, progress, work_fn=work_fn)
    return got


def test_every_task_once_across_two_workers():
    seen = []
    got = _collect(_tasks(5, reps=2), _ok, progress=seen.append)
    assert sorted(got) == [(i, k) for i in range(5) for k in range(2)]
    assert all(r.status is RouteStatus.COMPLETED for r in got.values())
    assert {r.extras["pid"] for r in got.values()} - {os.getpid()}, "ran in the parent"
    assert seen and all(isinstance(p, EpisodeProgress) for p in seen)


def test_worker_death_twice_is_simulation_crashed_and_suite_goes_on():
    got = _collect(_tasks(3), _die_on_route_1)
    assert sorted(got) == [(0, 0), (1, 0), (2, 0)]
    crashed = got[(1, 0)]
    assert crashed.status is RouteStatus.SIMULATION_CRASHED
    assert "exit code 3" in crashed.extras["failure"]
    assert "2 attempt(s)" in crashed.extras["failure"]
    assert crashed.route_completion == 0.0
    assert crashed.route_length_m == pytest.approx(50.0)  # keypoint polyline 3-4-5
    assert got[(0, 0)].status is RouteStatus.COMPLETED


def test_a_worker_without_the_runs_kernels_fails_each_record_with_the_reason(monkeypatch):
    for key in PORTABLE_ENV:  # as a worker started outside select_kernels' process
        monkeypatch.delenv(key, raising=False)
    got: dict = {}
    run_tasks(_tasks(2), EpisodeConfig(agent="unused", kernels=KernelMode.PORTABLE), TWO,
              lambda t, r: got.setdefault(t.key, r), work_fn=_ok)
    assert sorted(got) == [(0, 0), (1, 0)]
    for r in got.values():
        assert r.status is RouteStatus.SIMULATION_CRASHED
        assert r.extras["failure"] == ("worker set-up failed: KernelModeError: portable "
                                       "kernels: this worker lacks ATEN_CPU_CAPABILITY, "
                                       "MKL_CBWR (start it from select_kernels' process)")


def test_worker_death_once_is_retried(tmp_path, monkeypatch):
    monkeypatch.setenv("IB_TEST_MARKER", str(tmp_path / "died"))
    got = _collect(_tasks(2), _die_first_attempt, PoolConfig(workers=1))
    assert got[(0, 0)].status is RouteStatus.COMPLETED
    assert (tmp_path / "died.0").exists()


def test_silent_worker_is_killed():
    pool = PoolConfig(workers=2, silence_limit_s=1.0, max_attempts=1)
    start = time.monotonic()
    got = _collect(_tasks(2), _hang, pool)
    assert time.monotonic() - start < 20
    assert got[(0, 0)].status is RouteStatus.SIMULATION_CRASHED
    assert "silent" in got[(0, 0)].extras["failure"]
    assert got[(1, 0)].status is RouteStatus.COMPLETED


def test_workers_cap_native_threads_at_one_by_default():
    import numpy  # noqa: F401  (loads OpenBLAS in the parent, before the workers fork)

    from harness.runner.threads import native_threads

    if max(native_threads().values()) == 1:
        pytest.skip("this machine's libraries already run one thread per pool")
    got = _collect(_tasks(2), _threads)
    for result in got.values():
        counts = result.extras["threads"]
        assert {"blas", "opencv"} <= set(counts) and set(counts.values()) == {1}, counts
    free = _collect(_tasks(1), _threads, pool=PoolConfig(workers=1, native_threads=None))
    assert max(free[(0, 0)].extras["threads"].values()) > 1


def test_the_thread_cap_changes_no_record_of_the_shipped_sensor_agent():
    """InteractionNet (torch, numpy, OpenCV) on smoke route 0 for 7 game s in a worker with
    the libraries' default pools and in one capped at 1 thread: the same record."""
    from routes import load_suite

    task = EpisodeTask(0, 0, load_suite("smoke").routes[0])
    config = EpisodeConfig(agent="interactionnet", profile="lb1", max_game_s=7.0)
    got: list[RouteResult] = []
    for threads in (None, 1):
        run_tasks([task], config, PoolConfig(workers=1, native_threads=threads),
                  lambda _t, r: got.append(r))
    records = [_strip_wall(r) for r in got]
    assert len(records) == 2
    assert records[0].duration_game_s == pytest.approx(7.0, abs=0.1)
    assert records[0].extras["summary"]["n_predictions"] > 0
    assert records[0] == records[1]


def test_ray_backend_gives_the_records_of_the_process_pool():
    """``--backend ray`` on a local Ray: the expert on two smoke routes for 5 game s each, the
    same records as the process pool's (only wall times may differ)."""
    pytest.importorskip("ray")
    from routes import load_suite

    tasks = [EpisodeTask(i, 0, r) for i, r in enumerate(load_suite("smoke").routes[:2])]
    config = EpisodeConfig(agent="expert", profile="lb1", max_game_s=5.0)
    runs = []
    for backend in (Backend.PROCESS, Backend.RAY):
        got: dict[tuple[int, int], RouteResult] = {}
        run_tasks(tasks, config, PoolConfig(workers=2, backend=backend),
                  lambda t, r, got=got: got.__setitem__(t.key, r))
        runs.append({k: _strip_wall(r) for k, r in got.items()})
    assert sorted(runs[1]) == [(0, 0), (1, 0)]
    assert all(r.duration_game_s == pytest.approx(5.0, abs=0.1) for r in runs[1].values())
    assert runs[0] == runs[1]


def test_pool_config_rejects_zero_workers():
    with pytest.raises(ValueError):
        PoolConfig(workers=0)
    with pytest.raises(ValueError):
        PoolConfig(native_threads=0)
    assert Backend("ray") is Backend.RAY
