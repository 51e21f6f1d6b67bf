"""The leaderboard checkpoint JSON (``results.json``): write ours, read ours and CARLA's.

Written in CARLA's LB1 schema (metrics spec §3.1, leaderboard@2165f5e
``statistics_manager.py``), keys sorted, 4-space indent: ``_checkpoint.global_record``,
``_checkpoint.progress``, ``_checkpoint.records[]`` (``index``, ``route_id``, ``status``,
``infractions`` as message lists per key, ``scores``, ``meta``), then ``entry_status``,
``eligible``, ``sensors``, ``labels``, ``values``. Records are named the LB2 way,
``RouteScenario_<id>_rep<k>``. LB2 profiles add ``num_infractions`` per record (§3.2).
``global_record.infractions`` holds the result_parser per-km figures (off-road as %).

Our typed records sit under the top-level key ``"_ib"`` (CARLA tools read only the keys
above), so :func:`read_results` gives back the exact :class:`RouteResult` list. NaN and
infinite floats in ``extras`` are written as ``null`` (strict JSON).
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from metrics.aggregate import global_scores
from metrics.io.atomic import atomic_write_text
from metrics.profiles import LABEL_KEYS, ScoringProfile, get_profile
from metrics.records import ActorKind, Event, EventKind, RouteResult, RouteStatus
from metrics.scoring import ScoredRoute, infraction_lists, score_result

SCHEMA_KEY = "_ib"
SCHEMA_VERSION = 1


class LeaderboardFormatError(ValueError):
    """A file is not a leaderboard checkpoint JSON (or not one of ours where required)."""


@dataclass(frozen=True)
class RunMeta:
    """What a run evaluated.

    Attributes:
        agent: agent name as registered.
        suite: suite name.
        profile: scoring profile name.
        repetitions: repetitions per route.
        total_routes: route records expected (routes x repetitions).
    """

    agent: str
    suite: str
    profile: str
    repetitions: int
    total_routes: int


# --------------------------------------------------------------------------- typed <-> JSON


def jsonable(x: Any) -> Any:
    """``x`` as strict-JSON data: numpy to Python, tuples to lists, NaN/inf to None."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, enum.Enum):
        return x.value
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def event_to_json(e: Event) -> dict[str, Any]:
    """An :class:`Event` as a JSON object."""
    return {
        "kind": e.kind.value,
        "t": e.t,
        "location": list(e.location),
        "other_id": e.other_id,
        "other_class": None if e.other_class is None else e.other_class.value,
        "value": e.value,
        "detail": [[k, v] for k, v in e.detail],
    }


def event_from_json(d: dict[str, Any]) -> Event:
    """Inverse of :func:`event_to_json`."""
    return Event(
        kind=EventKind(d["kind"]),
        t=float(d["t"]),
        location=tuple(float(c) for c in d["location"]),  # type: ignore[arg-type]
        other_id=d.get("other_id"),
        other_class=None if d.get("other_class") is None else ActorKind(d["other_class"]),
        value=d.get("value"),
        detail=tuple((str(k), float(v)) for k, v in d.get("detail", ())),
    )


def result_to_json(r: RouteResult) -> dict[str, Any]:
    """A :class:`RouteResult` as a JSON object (every dataclass field)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(r):
        value = getattr(r, f.name)
        if f.name == "events":
            out[f.name] = [event_to_json(e) for e in value]
        else:
            out[f.name] = jsonable(value)
    return out


def result_from_json(d: dict[str, Any]) -> RouteResult:
    """Inverse of :func:`result_to_json` (unknown keys are ignored)."""
    names = {f.name for f in dataclasses.fields(RouteResult)}
    kwargs = {k: v for k, v in d.items() if k in names}
    kwargs["status"] = RouteStatus(d["status"])
    kwargs["events"] = tuple(event_from_json(e) for e in d["events"])
    return RouteResult(**kwargs)


# --------------------------------------------------------------------------- write


def _fmt(x: float) -> str:
    return "{:.3f}".format(x)  # noqa: UP032 -- CARLA's '{:.3f}'.format


def _entry_status(scored: Sequence[ScoredRoute], total: int, prof: ScoringProfile) -> str:
    if len(scored) < total:
        return "Started"
    if not prof.perfect_status and any("Agent" in s.status for s in scored):
        return "Finished with agent errors"  # LB1 quirk (metrics spec §3.1)
    return "Finished"


def _global_status(scored: Sequence[ScoredRoute], prof: ScoringProfile) -> str:
    statuses = {s.status for s in scored}
    if prof.perfect_status and statuses <= {RouteStatus.PERFECT.value}:
        return RouteStatus.PERFECT.value
    if statuses <= {RouteStatus.COMPLETED.value, RouteStatus.PERFECT.value}:
        return RouteStatus.COMPLETED.value
    return RouteStatus.FAILED.value


def checkpoint_dict(
    results: Sequence[RouteResult], meta: RunMeta, sensors: Sequence[str] = ()
) -> dict[str, Any]:
    """The whole checkpoint as a dict; records in the order given (``index`` = position)."""
    prof = get_profile(meta.profile)
    scored = [score_result(r, prof) for r in results]
    digits = 3 if prof.score_round_digits is not None else None  # LB2 ROUND_DIGITS = 3
    records = []
    for i, (r, s) in enumerate(zip(results, scored)):
        lists = infraction_lists(r, prof)
        rec: dict[str, Any] = {
            "index": i,
            "route_id": r.record_name,
            "status": s.status,
            "infractions": lists,
            "scores": {"score_route": s.rc, "score_penalty": s.is_, "score_composed": s.ds},
            "meta": {
                k: v if digits is None else round(v, digits)
                for k, v in (
                    ("route_length", r.route_length_m),
                    ("duration_game", r.duration_game_s),
                    ("duration_system", r.duration_system_s),
                )
            },
        }
        if prof.perfect_status:
            rec["num_infractions"] = sum(len(v) for v in lists.values())
        records.append(rec)
    g = global_scores(scored, meta.total_routes, keys=prof.infraction_keys)
    per_km = dict(g.per_km)
    scores = {"score_composed": g.ds_mean, "score_route": g.rc_mean, "score_penalty": g.is_mean}
    std = {"score_composed": g.ds_std, "score_route": g.rc_std, "score_penalty": g.is_std}
    global_record = {
        "index": -1,
        "route_id": -1,
        "status": _global_status(scored, prof),
        "infractions": per_km,
        "scores": scores,
        "scores_std_dev": std,
        "meta": {
            "exceptions": [
                [rec["route_id"], rec["index"], rec["status"]]
                for rec in records
                if rec["status"] not in (RouteStatus.COMPLETED.value, RouteStatus.PERFECT.value)
            ],
            "total_length": sum(r.route_length_m for r in results),
            "duration_game": sum(r.duration_game_s for r in results),
            "duration_system": sum(r.duration_system_s for r in results),
        },
    }
    n_inf = len(prof.labels) - 3
    values = [_fmt(g.ds_mean), _fmt(g.rc_mean), _fmt(g.is_mean)]
    values += [_fmt(per_km.get(k, 0.0)) for k in LABEL_KEYS[:n_inf]]
    entry = _entry_status(scored, meta.total_routes, prof)
    return {
        "_checkpoint": {
            "global_record": global_record,
            "progress": [len(records), meta.total_routes],
            "records": records,
        },
        "entry_status": entry,
        "eligible": entry == "Finished",
        "sensors": list(sensors),
        "labels": list(prof.labels),
        "values": values,
        SCHEMA_KEY: {
            "schema": SCHEMA_VERSION,
            "run": dataclasses.asdict(meta),
            "records": [result_to_json(r) for r in results],
        },
    }


def write_checkpoint(
    path: str | os.PathLike[str],
    results: Sequence[RouteResult],
    meta: RunMeta,
    sensors: Sequence[str] = (),
) -> None:
    """Write ``results.json`` atomically (temp file + ``os.replace``)."""
    data = jsonable(checkpoint_dict(results, meta, sensors))
    atomic_write_text(path, json.dumps(data, indent=4, sort_keys=True, allow_nan=False) + "\n")


# --------------------------------------------------------------------------- read


def load_checkpoint_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Load and shape-check a leaderboard checkpoint.

    Raises:
        LeaderboardFormatError: unreadable, not JSON, or no ``_checkpoint.records`` list
            of record objects.
    """
    where = os.fspath(path)
    try:
        with open(where, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as exc:
        raise LeaderboardFormatError(f"{where}: cannot read ({exc.strerror})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LeaderboardFormatError(f"{where}: not JSON ({exc})") from None
    ckpt = data.get("_checkpoint") if isinstance(data, dict) else None
    records = ckpt.get("records") if isinstance(ckpt, dict) else None
    if not isinstance(records, list) or not all(isinstance(r, dict) for r in records):
        raise LeaderboardFormatError(
            f"{where}: not a leaderboard checkpoint JSON (no _checkpoint.records list); "
            "pass a results.json written by the CARLA leaderboard or by ib-eval"
        )
    return data


def read_results(path: str | os.PathLike[str]) -> tuple[list[RouteResult], RunMeta]:
    """Our ``results.json`` back as typed records and run metadata.

    Raises:
        LeaderboardFormatError: not a checkpoint, or one without our ``_ib`` block.
    """
    data = load_checkpoint_json(path)
    block = data.get(SCHEMA_KEY)
    if not isinstance(block, dict) or block.get("schema") != SCHEMA_VERSION:
        raise LeaderboardFormatError(
            f"{os.fspath(path)}: no InteractionBench '{SCHEMA_KEY}' block (schema "
            f"{SCHEMA_VERSION}); a CARLA checkpoint can only be re-scored (ib-report --rescore)"
        )
    try:
        results = [result_from_json(r) for r in block["records"]]
        meta = RunMeta(**block["run"])
    except (KeyError, TypeError, ValueError) as exc:
        where = os.fspath(path)
        raise LeaderboardFormatError(f"{where}: malformed '{SCHEMA_KEY}' ({exc})") from None
    return results, meta
