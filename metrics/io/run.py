"""A run directory: ``results.json``, ``routes.csv``, ``summary.csv``, ``tables.csv``,
``run.json``.

The runner calls :func:`write_run` after every route; each file is replaced atomically,
``results.json`` first (it is the source of truth that :func:`read_run` resumes from;
the others are derived from it). Raw per-tick extras (``ego_samples``, ``prediction``
lists) are replaced by their summary (:func:`metrics.extras.compact_extras`) before
writing: every metric value is unchanged, and ``results.json`` stays small enough to
rewrite after every route (docs/metrics.md, "Run directory", gives the measured cost).
``run.json`` is the small metadata file
(:class:`RunMeta` fields) that ``ib-report`` groups runs by.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from pathlib import Path

from metrics.aggregate import ALL_KEYS, global_scores, repetition_stats
from metrics.extras import compact_result
from metrics.io.atomic import atomic_write_text
from metrics.io.csv import summary_row, write_routes_csv, write_summary_csv
from metrics.io.leaderboard_json import (
    LeaderboardFormatError,
    RunMeta,
    load_checkpoint_json,
    read_results,
    write_checkpoint,
)
from metrics.io.tables import write_tables_csv
from metrics.profiles import get_profile
from metrics.records import RouteResult
from metrics.scoring import score_result

RESULTS_JSON = "results.json"
ROUTES_CSV = "routes.csv"
SUMMARY_CSV = "summary.csv"
TABLES_CSV = "tables.csv"
RUN_JSON = "run.json"


def write_run(
    out_dir: str | os.PathLike[str],
    results: Sequence[RouteResult],
    *,
    agent: str,
    suite: str,
    profile: str,
    repetitions: int,
    total_routes: int,
    sensors: Sequence[str] = (),
) -> None:
    """Write every file of a run directory from the route records so far.

    Args:
        out_dir: the run directory (created if missing).
        results: the route records written so far, in run order (raw or compact extras).
        agent, suite, profile: what was evaluated, and under which scoring profile.
        repetitions: repetitions per route.
        total_routes: route records the run will have (routes x repetitions).
        sensors: the agent's sensor ids, for the checkpoint's ``sensors`` list.

    Raises:
        metrics.profiles.UnknownProfileError: ``profile`` is not a profile.
        ValueError: ``repetitions`` or ``total_routes`` is not positive.
    """
    prof = get_profile(profile)
    results = [compact_result(r) for r in results]
    if repetitions < 1 or total_routes < 1:
        raise ValueError(f"repetitions={repetitions}, total_routes={total_routes}: need >= 1")
    out = Path(out_dir)
    meta = RunMeta(agent, suite, prof.name, repetitions, total_routes)
    write_checkpoint(out / RESULTS_JSON, results, meta, sensors)
    scored = [score_result(r, prof) for r in results]
    write_routes_csv(out / ROUTES_CSV, scored)
    routes = max(1, total_routes // repetitions)
    row = summary_row(
        agent=agent,
        suite=suite,
        profile=prof.name,
        repetitions=repetitions,
        routes=routes,
        records=len(results),
        scores=global_scores(scored, total_routes, keys=ALL_KEYS),
        reps=repetition_stats(scored, routes),
    )
    write_summary_csv(out / SUMMARY_CSV, [row])
    write_tables_csv(out / TABLES_CSV, scored, prof)
    atomic_write_text(out / RUN_JSON, json.dumps(dataclasses.asdict(meta), indent=2) + "\n")


def read_run(out_dir: str | os.PathLike[str]) -> tuple[list[RouteResult], RunMeta]:
    """The route records and metadata of a run directory (for resume and reports).

    Raises:
        LeaderboardFormatError: no readable ``results.json`` of ours in ``out_dir``.
    """
    path = Path(out_dir) / RESULTS_JSON
    if not path.is_file():
        raise LeaderboardFormatError(f"{out_dir}: no {RESULTS_JSON}; is this a run directory?")
    return read_results(path)


def rewrite_run(out_dir: str | os.PathLike[str]) -> RunMeta:
    """Write every file of a run directory again from its ``results.json``: the records,
    their metadata and the sensor list are kept, and the derived files take the current
    format (after an upgrade that adds a column, for example). Returns the run's metadata.

    Raises:
        LeaderboardFormatError: no readable ``results.json`` of ours in ``out_dir``.
    """
    results, meta = read_run(out_dir)
    sensors = load_checkpoint_json(Path(out_dir) / RESULTS_JSON).get("sensors") or []
    write_run(out_dir, results, agent=meta.agent, suite=meta.suite, profile=meta.profile,
              repetitions=meta.repetitions, total_routes=meta.total_routes,
              sensors=[str(s) for s in sensors])
    return meta
