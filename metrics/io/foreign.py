"""Reading any LB1 / LB2 leaderboard checkpoint as stored, and re-scoring its records.

A CARLA checkpoint holds only messages and stored scores (metrics spec §3.1-§3.2). Its
records are read as :class:`ForeignRecord`; :func:`rescore_record` recomputes IS from the
messages under a profile (RC is taken as stored: it cannot be recomputed off the
simulator), and :func:`stored_record` keeps the stored scores.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from metrics.io.leaderboard_json import SCHEMA_KEY, LeaderboardFormatError, load_checkpoint_json
from metrics.io.messages import (
    MessageFormatError,
    event_from_message,
    location_of,
    offlane_metres_result_parser,
)
from metrics.profiles import ScoringProfile, get_profile
from metrics.records import Event, EventKind, RouteStatus
from metrics.scoring import ScoredRoute, driving_score, infraction_score, route_status


@dataclass(frozen=True)
class ForeignRecord:
    """One record of any LB1/LB2 checkpoint, as stored.

    Attributes:
        index: ``index`` (position when absent).
        route_id, repetition: parsed from ``route_id`` (``RouteScenario_<id>[_rep<k>]``);
            without ``_rep`` the repetition is the occurrence count of the id.
        status: stored status text.
        infractions: ``(key, messages)`` per stored key.
        rc, is_, ds: stored ``score_route``, ``score_penalty``, ``score_composed``.
        route_length_m, duration_game_s, duration_system_s: stored ``meta``.
        town: Bench2Drive's ``town_name`` if present, else ''.
    """

    index: int
    route_id: str
    repetition: int
    status: str
    infractions: tuple[tuple[str, tuple[str, ...]], ...]
    rc: float
    is_: float
    ds: float
    route_length_m: float
    duration_game_s: float
    duration_system_s: float
    town: str = ""


@dataclass(frozen=True)
class ForeignCheckpoint:
    """A checkpoint as stored.

    Attributes:
        path: where it was read from.
        records: its route records.
        progress: ``(done, total)`` or None.
        stored_scores: ``{'ds', 'rc', 'is'}`` global means as stored (NaN if absent).
        stored_infractions: ``global_record.infractions`` as stored.
        entry_status: stored ``entry_status`` ('' if absent).
        has_ib: it carries our ``_ib`` block.
    """

    path: str
    records: tuple[ForeignRecord, ...]
    progress: tuple[int, int] | None
    stored_scores: tuple[tuple[str, float], ...]
    stored_infractions: tuple[tuple[str, float], ...]
    entry_status: str
    has_ib: bool


_ROUTE_ID = re.compile(r"^(?:RouteScenario_?)?(.+?)(?:_rep(\d+))?$")


def _num(d: Any, key: str, where: str) -> float:
    value = d.get(key, 0.0) if isinstance(d, dict) else 0.0
    if value is None:
        return math.nan
    if not isinstance(value, (int, float)):
        raise LeaderboardFormatError(f"{where}: {key} is {value!r}, not a number")
    return float(value)


def read_checkpoint(path: str | os.PathLike[str]) -> ForeignCheckpoint:
    """Read any LB1 / LB2 checkpoint (CARLA's or ours) as stored.

    Raises:
        LeaderboardFormatError: not a checkpoint, or a record field of the wrong type.
    """
    where = os.fspath(path)
    data = load_checkpoint_json(where)
    ckpt = data["_checkpoint"]
    seen: dict[str, int] = {}
    records = []
    for pos, rec in enumerate(ckpt["records"]):
        at = f"{where}: record {pos}"
        m = _ROUTE_ID.match(str(rec.get("route_id", pos)))
        rid = m[1] if m else str(pos)
        rep = int(m[2]) if m and m[2] is not None else seen.get(rid, 0)
        seen[rid] = rep + 1
        inf = rec.get("infractions", {})
        if not isinstance(inf, dict) or not all(isinstance(v, list) for v in inf.values()):
            raise LeaderboardFormatError(f"{at}: infractions is not a dict of message lists")
        scores, meta = rec.get("scores", {}), rec.get("meta", {})
        records.append(
            ForeignRecord(
                index=int(rec.get("index", pos)),
                route_id=rid,
                repetition=rep,
                status=str(rec.get("status", "")),
                infractions=tuple((k, tuple(str(x) for x in v)) for k, v in inf.items()),
                rc=_num(scores, "score_route", at),
                is_=_num(scores, "score_penalty", at),
                ds=_num(scores, "score_composed", at),
                route_length_m=_num(meta, "route_length", at),
                duration_game_s=_num(meta, "duration_game", at),
                duration_system_s=_num(meta, "duration_system", at),
                town=str(rec.get("town_name", "")),
            )
        )
    g = ckpt.get("global_record") or {}
    g_scores = g.get("scores") or g.get("scores_mean") or {}
    stored = {
        "ds": _num(g_scores, "score_composed", where) if g_scores else math.nan,
        "rc": _num(g_scores, "score_route", where) if g_scores else math.nan,
        "is": _num(g_scores, "score_penalty", where) if g_scores else math.nan,
    }
    g_inf = g.get("infractions") or {}
    progress = ckpt.get("progress")
    return ForeignCheckpoint(
        path=where,
        records=tuple(records),
        progress=tuple(progress[:2]) if isinstance(progress, list) and len(progress) >= 2 else None,
        stored_scores=tuple(stored.items()),
        stored_infractions=tuple(
            (k, float(v)) for k, v in g_inf.items() if isinstance(v, (int, float))
        ),
        entry_status=str(data.get("entry_status", "")),
        has_ib=isinstance(data.get(SCHEMA_KEY), dict),
    )


def rescore_record(rec: ForeignRecord, profile: str | ScoringProfile) -> ScoredRoute:
    """Re-score a stored record under ``profile``: IS from its messages, RC as stored.

    Raises:
        LeaderboardFormatError: a percentage message that cannot be read.
    """
    prof = get_profile(profile)
    events: list[Event] = []
    locations = []
    for key, messages in rec.infractions:
        for msg in messages:
            try:
                e = event_from_message(key, msg)
            except MessageFormatError as exc:
                raise LeaderboardFormatError(f"record {rec.index}: {exc}") from None
            if e is not None:
                events.append(e)
            loc = location_of(msg)
            if loc is not None:
                locations.append((key, *loc))
    is_ = infraction_score(events, prof)
    ds = driving_score(rec.rc, is_)
    if prof.score_round_digits is not None:
        is_, ds = round(is_, prof.score_round_digits), round(ds, prof.score_round_digits)
    counts = {k: 0 for k in prof.infraction_keys}
    counts.update({k: len(v) for k, v in rec.infractions})
    listed = sum(n for k, n in counts.items() if k in prof.infraction_keys)
    status = rec.status
    if status in (RouteStatus.COMPLETED.value, RouteStatus.PERFECT.value):
        status = route_status(RouteStatus.COMPLETED, listed, prof).value
    off = dict(rec.infractions).get(EventKind.OUTSIDE_ROUTE_LANES.value, ())
    return ScoredRoute(
        route_id=rec.route_id,
        repetition=rec.repetition,
        status=status,
        rc=rec.rc,
        is_=is_,
        ds=ds,
        route_length_m=rec.route_length_m,
        duration_game_s=rec.duration_game_s,
        duration_system_s=rec.duration_system_s,
        counts=tuple(counts.items()),
        offlane_m=offlane_metres_result_parser(off[0]) if off else 0.0,
        town=rec.town,
        locations=tuple(locations),
    )


def stored_record(rec: ForeignRecord, keys: Sequence[str]) -> ScoredRoute:
    """A stored record as a :class:`ScoredRoute` with its stored scores (no re-scoring)."""
    counts = {k: 0 for k in keys}
    counts.update({k: len(v) for k, v in rec.infractions})
    off = dict(rec.infractions).get(EventKind.OUTSIDE_ROUTE_LANES.value, ())
    return ScoredRoute(
        route_id=rec.route_id,
        repetition=rec.repetition,
        status=rec.status,
        rc=rec.rc,
        is_=rec.is_,
        ds=rec.ds,
        route_length_m=rec.route_length_m,
        duration_game_s=rec.duration_game_s,
        duration_system_s=rec.duration_system_s,
        counts=tuple(counts.items()),
        offlane_m=offlane_metres_result_parser(off[0]) if off else 0.0,
        town=rec.town,
    )
