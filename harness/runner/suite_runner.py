"""A suite x repetitions, run to completion or resumed: the loop behind ``ib-eval``.

Records are ordered by (route index in the suite, repetition) in every output, whatever
finished first. After each record the whole run directory is rewritten through
:func:`metrics.io.write_run` (``results.json`` first, atomically), so a SIGKILL at any
moment leaves a valid ``results.json`` holding every record finished so far. ``--resume``
reads it back: its records are kept, the missing ones are run, none is run twice. A resume
may raise ``--repetitions`` and add ``--route-ids``; it never drops or changes a route.
With ``rerun_crashed`` (``--rerun-crashed``), a resume drives again the kept records whose
status is in :data:`RERUN_STATUSES`. SIGINT stops the workers and keeps what finished.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.runner.episode import EpisodeConfig, EpisodeProgress, EpisodeTask, run_episode
from harness.runner.kernels import KernelMode, select_kernels
from harness.runner.pool import PoolConfig, WorkFn, run_tasks
from harness.world.config import world_version
from metrics.io import LeaderboardFormatError, read_run, write_run
from metrics.io.atomic import atomic_write_text
from metrics.records import RouteResult, RouteStatus
from routes.load import Suite
from routes.spec import RouteSpec


class ResumeError(ValueError):
    """``--resume`` on a directory that holds another run (one-line message)."""


RERUN_STATUSES: frozenset[RouteStatus] = frozenset({RouteStatus.SIMULATION_CRASHED})
"""Statuses that ``--resume --rerun-crashed`` drives again: the harness's own failures
(a world, sensor or runner error, a worker that died twice, a worker that could not enter
the run's kernels), not the agent's outcomes. Sources: carla_garage's
``evaluate_routes_slurm.py`` resubmits routes whose status is "Failed - Simulation crashed"
(and "Failed", "Failed - Agent couldn't be set up" and "Failed - Agent crashed", which on
CARLA can come from the simulator's side); leaderboard-2.0's
``RouteIndexer.validate_and_resume`` repeats a route whose entry crashed; transfuser#216
advises deleting failed routes and resuming. Here an agent's crash, timeout or failed
set-up is its own result on a deterministic simulator, so it stays a record."""

IDENTITY_FILE = "ib-eval.json"
"""What a run's records depend on (:func:`run_identity`), written beside results.json;
``--resume`` refuses a directory whose identity differs."""


@dataclass(frozen=True)
class RunSpec:
    """One evaluation run.

    Attributes:
        suite: the (possibly subset) suite.
        agent_name: the agent's label in the run files (``RunMeta.agent``).
        out_dir: the run directory.
        profile: the scoring profile of the run (criteria and scores).
        repetitions: repetitions per route, >= 1.
        resume: continue from ``out_dir/results.json``.
        rerun_crashed: with ``resume``, drive again the kept records whose status is in
            :data:`RERUN_STATUSES` (the new record replaces the old one; the record's log
            file keeps both, as it is appended to).
        episode: how each record is driven (its ``profile`` must equal ``profile``).
        pool: workers and backend.
    """

    suite: Suite
    agent_name: str
    out_dir: Path
    profile: str
    repetitions: int
    resume: bool
    episode: EpisodeConfig
    pool: PoolConfig
    rerun_crashed: bool = False

    @property
    def total(self) -> int:
        """Route records of the whole run."""
        return len(self.suite.routes) * self.repetitions


@dataclass(frozen=True)
class RunOutcome:
    """What a run left behind.

    Attributes:
        results: every record in ``results.json``, ordered by (route index, repetition).
        total: records the run should have.
        kept: records taken over from a resumed ``results.json``.
        interrupted: SIGINT stopped it before every record finished.
        rerun: names of the kept records that ``rerun_crashed`` drove again, in order.
    """

    results: tuple[RouteResult, ...]
    total: int
    kept: int
    interrupted: bool
    rerun: tuple[str, ...] = ()


def run_identity(spec: RunSpec) -> dict[str, Any]:
    """Everything the records of ``spec`` depend on (not workers or backend, which
    change nothing): suite, route ids, a hash of the route specs, repetitions (which a
    resume may raise, never lower), profile, agent, agent config (the path as given and a
    hash of the file's bytes), seed offset, step timeout, kernel mode and world version."""
    e = spec.episode
    return {"suite": spec.suite.name, "route_ids": list(spec.suite.route_ids()),
            "routes_sha256": _routes_sha256(spec.suite.routes),
            "repetitions": spec.repetitions, "profile": spec.profile, "agent": e.agent,
            "agent_config": e.agent_config,
            "agent_config_sha256": _file_sha256(e.agent_config),
            "seed_offset": e.seed_offset, "step_timeout_s": e.step_timeout_s,
            "kernels": e.kernels.value, "world": world_version(e.world)}


def _routes_sha256(routes: tuple[RouteSpec, ...] | list[RouteSpec]) -> str:
    """The hash of route specs, in the order given (suite order)."""
    text = json.dumps([dataclasses.asdict(r) for r in routes], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _adds_routes(theirs: dict[str, Any], spec: RunSpec) -> bool:
    """Whether ``spec`` keeps every route of the stored run unchanged and adds others: the
    stored route ids are a proper subset of ours, and our specs of those routes hash to the
    stored ``routes_sha256``, so no record that stays was driven on a route that has since
    changed. A record depends on its route and repetition only (seed ``route.seed + k``),
    not on the other routes of the run."""
    stored = theirs.get("route_ids")
    if not isinstance(stored, list):
        return False
    ids, ours = set(stored), set(spec.suite.route_ids())
    if not ids < ours:
        return False
    kept = [r for r in spec.suite.routes if r.route_id in ids]
    return _routes_sha256(kept) == theirs.get("routes_sha256")


def _file_sha256(path: str | None) -> str | None:
    """The hash of a file's bytes; None for no file (or one that cannot be read)."""
    if path is None:
        return None
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def _differs(key: str, theirs: dict[str, Any], ours: dict[str, Any]) -> bool:
    """Whether ``key`` of a stored identity refuses a resume. The agent config counts by
    its bytes where both identities hash it, so a run resumes from another checkout or
    with the path spelt another way; an identity written before the hash (no
    ``agent_config_sha256``) compares the path."""
    if key == "repetitions":
        return False  # _fewer_repetitions decides
    hashed = theirs.get("agent_config_sha256") is not None and \
        ours["agent_config_sha256"] is not None
    if key == "agent_config" and hashed:
        return False
    if key == "agent_config_sha256" and "agent_config_sha256" not in theirs:
        return False
    if key == "kernels":  # written since --kernels; runs before it ran native kernels
        return theirs.get(key, KernelMode.NATIVE.value) != ours[key]
    if key == "world":  # written since --world; runs before it drove world v1
        return theirs.get(key, "v1") != ours[key]
    return theirs.get(key) != ours[key]


def _check_identity(spec: RunSpec) -> bool:
    """Refuse a resume of another run; True when the resume adds routes to the stored run
    (:func:`_adds_routes`), False when it has the same routes or no identity is stored."""
    path = spec.out_dir / IDENTITY_FILE
    ours = run_identity(spec)
    if not path.is_file():
        return False
    try:
        theirs = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as e:
        raise ResumeError(f"--resume: {path} is unreadable ({e})") from None
    adds = _adds_routes(theirs, spec)
    diff = sorted(k for k in ours if _differs(k, theirs, ours)
                  and not (adds and k in ("route_ids", "routes_sha256")))
    if _fewer_repetitions(theirs.get("repetitions"), spec.repetitions):
        diff.append("repetitions")  # more is fine: the finished ones stay valid
    if diff:
        hint = (" (a resume may add --route-ids, never drop or change a route)"
                if "route_ids" in diff or "routes_sha256" in diff else "")
        raise ResumeError(f"--resume: {spec.out_dir} was run with other "
                          f"{', '.join(diff)}{hint}; use the same options or another --out")
    return adds


def _fewer_repetitions(theirs: object, ours: int) -> bool:
    """True unless ``ours`` keeps every repetition of ``theirs``. A record depends on its
    repetition index (seed ``route.seed + k``), not on the run's count, so a resume may add
    repetitions: ``--repetitions 3 --resume`` over a 1-repetition run drives k = 1, 2 only."""
    return not isinstance(theirs, int) or ours < theirs


def plan_tasks(suite: Suite, repetitions: int) -> list[EpisodeTask]:
    """Every record of the run, in output order (route index, then repetition)."""
    return [EpisodeTask(i, k, route) for i, route in enumerate(suite.routes)
            for k in range(repetitions)]


def _resumed(spec: RunSpec, tasks: list[EpisodeTask],
             adds_routes: bool) -> dict[tuple[int, int], RouteResult]:
    """The finished records of ``spec.out_dir``, by task key (``adds_routes``: the stored
    run may have fewer routes, as its identity allowed)."""
    where = spec.out_dir / "results.json"
    for stale in spec.out_dir.glob(".*.tmp"):  # temp files of a killed atomic write
        stale.unlink(missing_ok=True)
    if not where.is_file():
        return {}
    try:
        results, meta = read_run(spec.out_dir)
    except LeaderboardFormatError as e:
        raise ResumeError(f"--resume: {e}") from None
    theirs = (meta.agent, meta.suite, meta.profile, meta.repetitions,
              meta.total_routes // max(1, meta.repetitions))
    ours = (spec.agent_name, spec.suite.name, spec.profile, spec.repetitions,
            spec.total // spec.repetitions)
    names = ("agent", "suite", "profile", "repetitions", "routes")

    def refused(name: str, a: Any, b: Any) -> bool:
        if name == "repetitions":
            return _fewer_repetitions(a, b)
        if name == "routes" and adds_routes:
            return a > b  # the identity allowed adding routes, never fewer
        return a != b

    bad = [(n, a, b) for n, a, b in zip(names, theirs, ours) if refused(n, a, b)]
    if bad:
        diff = "; ".join(f"{n} {a!r} there, {b!r} now" for n, a, b in bad)
        raise ResumeError(f"--resume: {where} holds another run ({diff}); use another --out "
                          "or the same options")
    by_name = {(t.route.route_id, t.repetition): t.key for t in tasks}
    kept: dict[tuple[int, int], RouteResult] = {}
    for r in results:
        key = by_name.get((r.route_id, r.repetition))
        if key is None:
            raise ResumeError(f"--resume: {where} has record {r.record_name}, which is not in "
                              f"this run's routes; use the same --route-ids")
        kept.setdefault(key, r)
    return kept


class _Writer:
    """Keeps the records and rewrites the run directory after each one."""

    def __init__(self, spec: RunSpec, kept: dict[tuple[int, int], RouteResult]):
        self.spec, self.records = spec, dict(kept)

    def ordered(self) -> tuple[RouteResult, ...]:
        return tuple(self.records[k] for k in sorted(self.records))

    def add(self, task: EpisodeTask, result: RouteResult) -> None:
        if task.key in self.records:
            return  # never twice (a late duplicate from a retried worker)
        self.records[task.key] = result
        self.flush()

    def flush(self) -> None:
        s = self.spec
        write_run(s.out_dir, self.ordered(), agent=s.agent_name, suite=s.suite.name,
                  profile=s.profile, repetitions=s.repetitions, total_routes=s.total)


def run_suite(spec: RunSpec,
              on_start: Callable[[list[EpisodeTask], int], None] | None = None,
              on_progress: Callable[[EpisodeProgress], None] | None = None,
              on_result: Callable[[EpisodeTask, RouteResult], None] | None = None,
              work_fn: WorkFn = run_episode) -> RunOutcome:
    """Run (or resume) ``spec`` and write its files.

    Args:
        spec: the run.
        on_start: called with the tasks still to run and the number of kept records.
        on_progress: live progress of running records.
        on_result: called after each new record is written.
        work_fn: what drives one record (tests replace it).

    Raises:
        ResumeError: ``spec.resume`` and ``out_dir`` holds a different run.
        KernelModeError: ``spec.episode.kernels`` cannot run here
            (:func:`harness.runner.kernels.select_kernels`).
    """
    if spec.rerun_crashed and not spec.resume:
        raise ValueError("rerun_crashed needs resume")
    if spec.episode.profile != spec.profile:
        raise ValueError(f"episode profile {spec.episode.profile!r} != run profile "
                         f"{spec.profile!r}")
    select_kernels(spec.episode.kernels)
    tasks = plan_tasks(spec.suite, spec.repetitions)
    adds_routes = _check_identity(spec) if spec.resume else False
    kept = _resumed(spec, tasks, adds_routes) if spec.resume else {}
    rerun = sorted(k for k, r in kept.items()
                   if spec.rerun_crashed and r.status in RERUN_STATUSES)
    rerun_names = tuple(kept.pop(k).record_name for k in rerun)
    todo = [t for t in tasks if t.key not in kept]
    writer = _Writer(spec, kept)
    writer.flush()  # a valid results.json from the start (progress [kept, total])
    atomic_write_text(spec.out_dir / IDENTITY_FILE,
                      json.dumps(run_identity(spec), indent=2) + "\n")
    if on_start is not None:
        on_start(todo, len(kept))

    def handle(task: EpisodeTask, result: RouteResult) -> None:
        writer.add(task, result)
        if on_result is not None:
            on_result(task, result)

    interrupted = False
    try:
        run_tasks(todo, spec.episode, spec.pool, handle, on_progress, work_fn=work_fn)
    except KeyboardInterrupt:
        interrupted = True
        writer.flush()
    return RunOutcome(writer.ordered(), spec.total, len(kept), interrupted, rerun_names)
