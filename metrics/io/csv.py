"""``routes.csv`` (one row per route record) and ``summary.csv`` (one row per run).

Columns are fixed ([metrics] issue): see :data:`ROUTE_COLUMNS` and
:data:`SUMMARY_COLUMNS`. Floats are written with ``repr`` precision, NaN as an empty
cell. Text cells starting with ``=``, ``+``, ``-``, ``@`` (or tab / carriage return)
are prefixed with ``'`` so spreadsheets do not run them as formulas (OWASP CSV
injection).
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Sequence
from typing import Any

from metrics.aggregate import ALL_KEYS, OFFLANE_KEY, GlobalScores, RepetitionStats
from metrics.extras import EXTRA_COLUMNS
from metrics.io.atomic import atomic_write_text
from metrics.scoring import ScoredRoute

ROUTE_COLUMNS: tuple[str, ...] = (
    "route_id",
    "repetition",
    "town",
    "weather",
    "daytime",
    "status",
    "ds",
    "rc",
    "is",
    "route_length_m",
    "km_driven",
    "duration_game_s",
    "duration_system_s",
    *ALL_KEYS,
    *EXTRA_COLUMNS,
)
"""routes.csv header: fixed columns, one count per infraction key, the extra metrics."""

PER_KM_COLUMNS: tuple[str, ...] = tuple(f"{k}_per_km" for k in ALL_KEYS if k != OFFLANE_KEY)
SUMMARY_COLUMNS: tuple[str, ...] = (
    "agent",
    "suite",
    "profile",
    "repetitions",
    "routes",
    "records",
    "complete",
    "ds_mean",
    "ds_std",
    "rc_mean",
    "rc_std",
    "is_mean",
    "is_std",
    *PER_KM_COLUMNS,
    "offroad_pct",
    *EXTRA_COLUMNS,
)
"""summary.csv header. ``routes`` is routes per repetition, ``records`` the route records
written so far and ``complete`` 1 when all ``routes x repetitions`` are written (0 for a run
stopped early, whose missing records count as zeros in the means, as the leaderboard counts
them); the std columns are over repetitions."""

_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def safe_text(text: str) -> str:
    """``text`` neutralised against spreadsheet formula injection."""
    return "'" + text if text.startswith(_FORMULA_START) else text


def cell(value: Any) -> str | int:
    """One CSV cell: text neutralised, floats in full precision, NaN/None empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return safe_text(str(value))


def csv_text(rows: Iterable[Sequence[Any]]) -> str:
    """Rows rendered as CSV text (every cell through :func:`cell`)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in rows:
        writer.writerow([cell(v) for v in row])
    return buf.getvalue()


def route_row(r: ScoredRoute) -> list[Any]:
    """One routes.csv row, in :data:`ROUTE_COLUMNS` order."""
    extras = dict(r.extras)
    return [
        r.route_id,
        r.repetition,
        r.town,
        r.weather,
        r.daytime,
        r.status,
        r.ds,
        r.rc,
        r.is_,
        r.route_length_m,
        r.km_driven,
        r.duration_game_s,
        r.duration_system_s,
        *(r.count(k) for k in ALL_KEYS),
        *(extras.get(k, math.nan) for k in EXTRA_COLUMNS),
    ]


def summary_row(
    *,
    agent: str,
    suite: str,
    profile: str,
    repetitions: int,
    routes: int,
    records: int,
    scores: GlobalScores,
    reps: RepetitionStats,
) -> list[Any]:
    """One summary.csv row, in :data:`SUMMARY_COLUMNS` order.

    Args:
        routes: routes per repetition.
        records: route records written (``routes * repetitions`` when the run is complete).
    """
    per_km = dict(scores.per_km)
    extras = dict(scores.extras)
    return [
        agent,
        suite,
        profile,
        repetitions,
        routes,
        records,
        records >= routes * repetitions,
        reps.ds[0],
        reps.ds[1],
        reps.rc[0],
        reps.rc[1],
        reps.is_[0],
        reps.is_[1],
        *(per_km.get(k, math.nan) for k in ALL_KEYS if k != OFFLANE_KEY),
        scores.offroad_pct,
        *(extras.get(k, math.nan) for k in EXTRA_COLUMNS),
    ]


def write_routes_csv(path: str | os.PathLike[str], scored: Sequence[ScoredRoute]) -> None:
    """Write routes.csv atomically."""
    atomic_write_text(path, csv_text([ROUTE_COLUMNS, *(route_row(r) for r in scored)]))


def write_summary_csv(path: str | os.PathLike[str], rows: Sequence[Sequence[Any]]) -> None:
    """Write summary.csv atomically (``rows`` from :func:`summary_row`)."""
    atomic_write_text(path, csv_text([SUMMARY_COLUMNS, *rows]))
