"""``tables.csv``: the grouped tables of TransFuser's ``tools/result_parser.py``.

Layout (metrics spec §3.3; autonomousvision/transfuser@22b3ccd ``tools/result_parser.py``):

1. one ``[label, value]`` row per checkpoint label: DS/RC/IS are the means over the
   records present; the infraction rows are ``sum counts / sum km_driven`` and
   'Off-road infractions' is ``100 * km off-lane / km driven``; then a ``[""]`` row;
2. one block per filter in ``route, town, weather, daytime, status``: a header, one row
   per group with numpy mean and **population** std (ddof=0) of score, completion,
   duration (``duration_game``), length (``route_length``) and of each infraction
   key's per-route count, then a ``[""]`` row. The route group is ``RouteScenario_<id>``
   over all repetitions; groups are sorted by the integer after the last ``_`` (others
   first, alphabetically);
3. ``town, weather, daylight, infraction type, x, y, z``: one row per infraction whose
   message carries coordinates, then a ``[""]`` row.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

from metrics.aggregate import PerKmFormula, per_km
from metrics.io.atomic import atomic_write_text
from metrics.io.csv import csv_text
from metrics.profiles import LABEL_KEYS, ScoringProfile, get_profile
from metrics.scoring import ScoredRoute

FILTERS = ("route", "town", "weather", "daytime", "status")
LOCATION_HEADER = ("town", "weather", "daylight", "infraction type", "x", "y", "z")


def _pop_mean_std(values: Sequence[float]) -> tuple[float, float]:
    n = len(values)
    mean = sum(values) / n
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / n)


def _group_key(r: ScoredRoute, flt: str) -> str:
    if flt == "route":
        return f"RouteScenario_{r.route_id}"
    return str(getattr(r, flt))


def _sort_key(key: str) -> tuple[int, str]:
    # result_parser: int(x.split('_')[-1]) if it has a '_' else -1 (stable on np.unique order)
    parts = key.split("_")
    if len(parts) >= 2 and parts[-1].lstrip("-").isdigit():
        return int(parts[-1]), key
    return -1, key


def header_block(records: Sequence[ScoredRoute], prof: ScoringProfile) -> list[list[Any]]:
    """Block 1: ``[label, value]`` per label, then the empty row."""
    n = len(records)
    means = [
        sum(r.ds for r in records) / n if n else math.nan,
        sum(r.rc for r in records) / n if n else math.nan,
        sum(r.is_ for r in records) / n if n else math.nan,
    ]
    rates = per_km(records, prof.infraction_keys, PerKmFormula.RESULT_PARSER)
    values = means + [rates.get(k, 0.0) for k in LABEL_KEYS[: len(prof.labels) - 3]]
    return [[label, value] for label, value in zip(prof.labels, values)] + [[""]]


def group_block(records: Sequence[ScoredRoute], flt: str, keys: Sequence[str]) -> list[list[Any]]:
    """One filter's block: header, one row per group, then the empty row."""
    stats = ("score", "completion", "duration", "length")
    head = [flt] + (["town", "weather", "daytime"] if flt == "route" else [])
    head += [f"{s} {m}" for s in stats for m in ("mean", "std")]
    head += [f"{k} {m}" for k in keys for m in ("mean", "std")]
    groups: dict[str, list[ScoredRoute]] = {}
    for r in records:
        groups.setdefault(_group_key(r, flt), []).append(r)
    rows: list[list[Any]] = [head]
    for key in sorted(sorted(groups), key=_sort_key):
        g = groups[key]
        row: list[Any] = [key]
        if flt == "route":
            row += [g[0].town, g[0].weather, g[0].daytime]
        columns = (
            [r.ds for r in g],
            [r.rc for r in g],
            [r.duration_game_s for r in g],
            [r.route_length_m for r in g],
            *([float(r.count(k)) for r in g] for k in keys),
        )
        for col in columns:
            row.extend(_pop_mean_std(col))
        rows.append(row)
    rows.append([""])
    return rows


def location_block(records: Sequence[ScoredRoute]) -> list[list[Any]]:
    """The infraction-location table, then the empty row."""
    rows: list[list[Any]] = [list(LOCATION_HEADER)]
    for r in records:
        for key, x, y, z in r.locations:
            rows.append([r.town, r.weather, r.daytime, key, x, y, z])
    rows.append([""])
    return rows


def table_rows(records: Sequence[ScoredRoute], profile: str | ScoringProfile) -> list[list[Any]]:
    """Every row of tables.csv."""
    prof = get_profile(profile)
    rows = header_block(records, prof)
    if records:
        for flt in FILTERS:
            rows += group_block(records, flt, prof.infraction_keys)
    rows += location_block(records)
    return rows


def write_tables_csv(
    path: str | os.PathLike[str], records: Sequence[ScoredRoute], profile: str | ScoringProfile
) -> None:
    """Write tables.csv atomically."""
    atomic_write_text(path, csv_text(table_rows(records, profile)))
