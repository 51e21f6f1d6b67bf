"""Running route records in parallel: worker processes (``--workers N``) or Ray tasks
(``--backend ray``).

Each record is a pure function of (route, repetition, config), so results do not depend on
the worker count, the backend or the order of completion.

Process backend: N long-lived worker processes (``fork`` start method), one record at a
time each, talking to the parent over a pipe. A worker that dies (segfault, ``os._exit``,
OOM kill) or goes silent for ``silence_limit_s`` is replaced, and its record is retried
once; a second death records ``Failed - Simulation crashed``. Workers ignore SIGINT; the
parent stops them when it is interrupted.

Every worker (process or Ray task) caps its native thread pools at ``native_threads``
(:mod:`harness.runner.threads`) before it runs a record, so that N workers on N cores do not
contend for cores inside BLAS and OpenCV calls, and checks the run's kernel mode
(:func:`harness.runner.kernels.enter_kernels`); a worker that cannot run them fails each of
its records with the reason.

Ray backend: one Ray task per record (``max_retries`` = one retry on a worker death), on a
local Ray started with ``num_cpus = workers`` or on the cluster at ``ray_address``.
"""

from __future__ import annotations

import enum
import multiprocessing as mp
import signal
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait

from harness.runner.episode import (
    EpisodeConfig,
    EpisodeProgress,
    EpisodeTask,
    ReportFn,
    failed_result,
    run_episode,
)
from harness.runner.kernels import PORTABLE_ENV, KernelMode, enter_kernels
from harness.runner.threads import limit_native_threads
from metrics.records import RouteResult, RouteStatus

WorkFn = Callable[[EpisodeTask, EpisodeConfig, ReportFn | None], RouteResult]
ResultFn = Callable[[EpisodeTask, RouteResult], None]
ProgressFn = Callable[[EpisodeProgress], None]


class Backend(enum.Enum):
    """Where records run."""

    PROCESS = "process"
    RAY = "ray"


@dataclass(frozen=True)
class PoolConfig:
    """How records are spread over workers.

    Attributes:
        workers: parallel workers (processes, or the CPUs of a local Ray), >= 1.
        backend: process pool or Ray.
        ray_address: an existing Ray cluster (``ray.init(address=...)``); None starts a
            local Ray with ``num_cpus=workers``.
        max_attempts: tries per record when its worker dies (2: retried once).
        silence_limit_s: a process worker that sends nothing (no progress, no result) for
            this long is killed as dead; None derives
            ``max(setup_timeout, 3 * step_timeout) + 60`` s.
        start_method: multiprocessing start method of the process backend.
        native_threads: threads of each worker's BLAS, OpenMP and OpenCV pools
            (:func:`harness.runner.threads.limit_native_threads`); None leaves the
            libraries' defaults (one thread per core in each pool of each worker).
    """

    workers: int = 1
    backend: Backend = Backend.PROCESS
    ray_address: str | None = None
    max_attempts: int = 2
    silence_limit_s: float | None = None
    start_method: str = "fork"
    native_threads: int | None = 1

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        if self.max_attempts < 1:
            raise ValueError(f"max_attempts must be >= 1, got {self.max_attempts}")
        if self.native_threads is not None and self.native_threads < 1:
            raise ValueError(f"native_threads must be >= 1 or None, got {self.native_threads}")


def _crash(task: EpisodeTask, why: str) -> RouteResult:
    return failed_result(task, RouteStatus.SIMULATION_CRASHED, why)


def _kernel_refusal(config: EpisodeConfig) -> str | None:
    """Why this worker cannot run the run's kernels (:func:`enter_kernels`), or None."""
    try:
        enter_kernels(config.kernels)
    except Exception as e:
        return f"worker set-up failed: {type(e).__name__}: {e}"
    return None


def _guarded(work_fn: WorkFn, task: EpisodeTask, config: EpisodeConfig,
             report: ReportFn | None) -> RouteResult:
    """``work_fn`` with an internal error turned into a crashed record."""
    try:
        return work_fn(task, config, report)
    except Exception as e:
        return _crash(task, f"runner error: {type(e).__name__}: {e} | "
                            + traceback.format_exc().replace("\n", " | "))


def _worker_main(conn: Connection, work_fn: WorkFn, config: EpisodeConfig,
                 threads: int | None) -> None:
    """A process worker: run tasks from ``conn`` until told to stop (``None``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides on interrupts
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if threads is not None:
        limit_native_threads(threads)
    refusal = _kernel_refusal(config)  # if any, every task of this worker fails with it
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        result = (_crash(task, refusal) if refusal else
                  _guarded(work_fn, task, config, lambda p: conn.send(("progress", p))))
        conn.send(("result", result))


class _Worker:
    def __init__(self, ctx, work_fn: WorkFn, config: EpisodeConfig, threads: int | None):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, work_fn, config, threads),
                                name="ib-eval-worker")
        self.proc.start()
        child.close()
        self.task: EpisodeTask | None = None
        self.heard = time.monotonic()

    def assign(self, task: EpisodeTask) -> None:
        self.task = task
        self.heard = time.monotonic()
        self.conn.send(task)

    def stop(self, timeout: float = 2.0) -> None:
        try:
            self.conn.send(None)
        except (OSError, ValueError):
            pass
        self.proc.join(timeout)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(timeout)
        self.conn.close()

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5.0)
        self.conn.close()


PRELOAD = ("harness.world.world", "harness.world.scenarios", "harness.criteria",
           "harness.sensors.rig", "harness.sensors.privileged", "agents.registry")
"""Modules imported in the parent before workers fork, so that every worker inherits
them instead of importing them again (highway-env alone takes seconds)."""


def _preload() -> None:
    import importlib

    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except Exception:  # a worker reports the real error in its record
            pass


class _ProcessPool:
    def __init__(self, pool: PoolConfig, config: EpisodeConfig, work_fn: WorkFn,
                 on_result: ResultFn, on_progress: ProgressFn | None):
        self.ctx = mp.get_context(pool.start_method)
        self.pool, self.config, self.work_fn = pool, config, work_fn
        self.on_result, self.on_progress = on_result, on_progress
        self.silence = (pool.silence_limit_s if pool.silence_limit_s is not None else
                        max(config.setup_timeout_s, 3.0 * config.step_timeout_s) + 60.0)
        self.attempts: dict[tuple[int, int], int] = {}
        self.pending: deque[EpisodeTask] = deque()
        self.workers: list[_Worker] = []

    def _spawn(self) -> _Worker:
        return _Worker(self.ctx, self.work_fn, self.config, self.pool.native_threads)

    def run(self, tasks: Iterable[EpisodeTask]) -> None:
        self.pending.extend(tasks)
        n = min(self.pool.workers, len(self.pending))
        if self.pool.start_method == "fork" and self.work_fn is run_episode:
            _preload()
        try:
            self.workers = [self._spawn() for _ in range(n)]
            while self.pending or any(w.task for w in self.workers):
                for w in self.workers:
                    if w.task is None and self.pending:
                        w.assign(self.pending.popleft())
                self._poll()
        except BaseException:
            for w in self.workers:
                w.kill()
            self.workers = []
            raise
        for w in self.workers:
            w.stop()

    def _poll(self) -> None:
        busy = [w for w in self.workers if w.task is not None]
        ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], 0.5))
        for w in busy:
            alive = self._drain(w) if w.conn in ready else True
            if w.task is None:
                continue
            if not alive or w.proc.sentinel in ready:
                w.proc.join(5.0)  # reap it, for its exit code
                self._died(w, f"worker process died (exit code {w.proc.exitcode})")
            elif time.monotonic() - w.heard > self.silence:
                self._died(w, f"worker process silent for {self.silence:g} s (killed)")

    def _drain(self, w: _Worker) -> bool:
        """Handle every message waiting on ``w``; False when its pipe is closed."""
        try:
            while w.conn.poll():
                kind, payload = w.conn.recv()
                w.heard = time.monotonic()
                if kind == "progress" and self.on_progress is not None:
                    self.on_progress(payload)
                elif kind == "result":
                    task, w.task = w.task, None
                    self.on_result(task, payload)
        except (EOFError, OSError):
            return False
        return True

    def _died(self, w: _Worker, why: str) -> None:
        task = w.task
        w.kill()
        self.workers.remove(w)
        tries = self.attempts.get(task.key, 0) + 1
        self.attempts[task.key] = tries
        if tries < self.pool.max_attempts:
            self.pending.appendleft(task)
        else:
            self.on_result(task, _crash(task, f"{why}; {tries} attempt(s)"))
        if self.pending:
            self.workers.append(self._spawn())


def _ray_task(work_fn: WorkFn, task: EpisodeTask, config: EpisodeConfig,
              threads: int | None) -> RouteResult:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if threads is not None:
        limit_native_threads(threads)
    if refusal := _kernel_refusal(config):
        return _crash(task, refusal)
    return _guarded(work_fn, task, config, None)


def _run_ray(tasks: list[EpisodeTask], pool: PoolConfig, config: EpisodeConfig,
             work_fn: WorkFn, on_result: ResultFn) -> None:
    import ray

    started = False
    if not ray.is_initialized():
        kwargs = {"include_dashboard": False, "log_to_driver": False}
        if pool.ray_address is None:
            kwargs["num_cpus"] = pool.workers
        if config.kernels is KernelMode.PORTABLE:  # for workers of a cluster too
            kwargs["runtime_env"] = {"env_vars": dict(PORTABLE_ENV)}
        ray.init(address=pool.ray_address, **kwargs)
        started = True
    refs: dict = {}
    try:
        remote = ray.remote(num_cpus=1, max_retries=pool.max_attempts - 1)(_ray_task)
        refs = {remote.remote(work_fn, t, config, pool.native_threads): t for t in tasks}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1, timeout=1.0)
            for ref in done:
                task = refs.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as e:
                    first = str(e).strip().splitlines()[0] if str(e).strip() else ""
                    result = _crash(task, f"Ray task failed: {type(e).__name__}: {first}")
                on_result(task, result)
    except BaseException:
        for ref in list(refs):
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


def run_tasks(tasks: Iterable[EpisodeTask], config: EpisodeConfig, pool: PoolConfig,
              on_result: ResultFn, on_progress: ProgressFn | None = None,
              work_fn: WorkFn = run_episode) -> None:
    """Run every task and hand each record to ``on_result`` (in the calling process, in
    completion order) as it finishes.

    Args:
        tasks: the records to run.
        config: the episode settings, the same for every task.
        pool: workers and backend.
        on_result: called once per task with its record (a worker that died twice gives a
            ``Failed - Simulation crashed`` record).
        on_progress: live progress of running records (process backend only).
        work_fn: what runs one task (default :func:`~harness.runner.episode.run_episode`).

    Raises:
        KeyboardInterrupt: after stopping every worker; records already handed to
            ``on_result`` are the finished ones.
    """
    tasks = list(tasks)
    if not tasks:
        return
    if pool.backend is Backend.RAY:
        _run_ray(tasks, pool, config, work_fn, on_result)
    else:
        _ProcessPool(pool, config, work_fn, on_result, on_progress).run(tasks)
