"""Global scores over route records, per-repetition spread, and infractions per km.

Rules (metrics spec §1.5-§1.6):

* global DS/RC/IS: plain means over all route records (routes x repetitions), not
  weighted by length. ``N = total_routes``; a record that is missing (never written)
  counts with DS = RC = IS = 0, like the leaderboard's sums divided by ``total_routes``.
* std over route records: the sample std (``N - 1``), 0 when N == 1 (LB2's convention;
  LB1 writes 'NaN'). Missing records enter the std as zeros too.
* over repetitions: each repetition's global DS/RC/IS (mean over that repetition's
  records), then mean and sample std over repetitions (0 for a single repetition).
* per km, default ``result_parser`` (transfuser@22b3ccd / carla_garage@1448bed
  ``tools/result_parser.py``): ``sum counts / sum km_driven``, ``km_driven_r =
  RC_r/100 * L_r/1000``; off-road = ``100 * sum km_off / sum km_driven``. The other
  :class:`PerKmFormula` members reproduce the older leaderboard formulas of §1.6.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

from metrics.extras import aggregate_extras
from metrics.records import EventKind
from metrics.scoring import ScoredRoute

OFFLANE_KEY = EventKind.OUTSIDE_ROUTE_LANES.value
ALL_KEYS: tuple[str, ...] = tuple(sorted(k.value for k in EventKind))
"""Every infraction key, alphabetical (the LB2 record order)."""
KM_GUARD = 0.001
"""LB2's ``max(km, 0.001)`` denominator guard, also used for the result_parser formula
(where the original would divide by zero when nothing was driven)."""


class PerKmFormula(enum.Enum):
    """Which 'infractions per km' formula (metrics spec §1.6 table)."""

    RESULT_PARSER = "result_parser"  # sum n / sum km; off-road 100 * km_off / km
    LB2 = "lb2"  # sum n / max(sum km, 0.001); outside = sum km_off (not divided)
    LB1_FINAL = "lb1-final"  # leaderboard-1.0 aea7075: sum_{RC>0} n_r / km_r
    LB1_STABLE = "lb1-stable"  # stable 2020-10..2023-05 (LAV): sum n_r / max(km_r, 0.001)
    LB1_PRE2020 = "lb1-pre2020"  # pre 2020-10-28 + TransFuser/garage local copies:
    # sum n_r / max(RC_r[%] * L_r / 1000, 0.001)


LEGACY = PerKmFormula.LB1_PRE2020
"""The 'legacy' formula the TransFuser-family local leaderboards print in their JSON."""


@dataclass(frozen=True)
class GlobalScores:
    """Scores over all route records of one evaluation.

    Attributes:
        n_records: N, route records including missing ones.
        ds_mean, rc_mean, is_mean: plain means (DS, RC in %, IS in [0, 1]).
        ds_std, rc_std, is_std: sample std over route records.
        per_km: infractions per km for every key in ``keys``; for the off-lane key the
            value the formula defines (off-road % under result_parser).
        km_driven: sum of RC/100 * L/1000, km.
        offroad_pct: 100 * km off-lane / km driven.
        extras: run-level extra metrics (:func:`metrics.extras.aggregate_extras`).
    """

    n_records: int
    ds_mean: float
    ds_std: float
    rc_mean: float
    rc_std: float
    is_mean: float
    is_std: float
    per_km: tuple[tuple[str, float], ...]
    km_driven: float
    offroad_pct: float
    extras: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class RepetitionStats:
    """Mean and sample std over repetitions of each repetition's global score.

    Attributes:
        repetitions: number of repetitions.
        ds, rc, is_: ``(mean, std)`` pairs.
        per_repetition: ``(repetition, ds, rc, is)`` per repetition.
    """

    repetitions: int
    ds: tuple[float, float]
    rc: tuple[float, float]
    is_: tuple[float, float]
    per_repetition: tuple[tuple[int, float, float, float], ...]


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and sample std (``N - 1``; 0 when N == 1; NaN, NaN when empty)."""
    n = len(values)
    if n == 0:
        return math.nan, math.nan
    mean = sum(values) / n
    if n == 1:
        return mean, 0.0
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))


def per_km(
    records: Sequence[ScoredRoute],
    keys: Sequence[str] = ALL_KEYS,
    formula: PerKmFormula = PerKmFormula.RESULT_PARSER,
) -> dict[str, float]:
    """Infractions per km for each key (metrics spec §1.6)."""
    out: dict[str, float] = {}
    km = sum(r.km_driven for r in records)
    for key in keys:
        if formula in (PerKmFormula.RESULT_PARSER, PerKmFormula.LB2):
            if key == OFFLANE_KEY:
                km_off = sum(r.offlane_m for r in records) / 1000.0
                if formula is PerKmFormula.LB2:
                    out[key] = km_off  # LB2: sum of km off-lane, not divided
                else:
                    out[key] = 100.0 * km_off / max(km, KM_GUARD)
            else:
                out[key] = sum(r.count(key) for r in records) / max(km, KM_GUARD)
        elif formula is PerKmFormula.LB1_FINAL:
            out[key] = sum(
                r.count(key) / r.km_driven for r in records if r.rc > 0 and r.km_driven > 0
            )
        elif formula is PerKmFormula.LB1_STABLE:
            out[key] = sum(r.count(key) / max(r.km_driven, KM_GUARD) for r in records)
        else:  # LB1_PRE2020: RC used as a percentage (100x too small a distance)
            out[key] = sum(
                r.count(key) / max(r.rc * r.route_length_m / 1000.0, KM_GUARD) for r in records
            )
    return out


def _padded(records: Sequence[ScoredRoute], total: int | None, attr: str) -> list[float]:
    values = [float(getattr(r, attr)) for r in records]
    if total is not None and total > len(values):
        values += [0.0] * (total - len(values))  # missing records count with 0
    return values


def global_scores(
    records: Sequence[ScoredRoute],
    total_routes: int | None = None,
    keys: Sequence[str] = ALL_KEYS,
    formula: PerKmFormula = PerKmFormula.RESULT_PARSER,
) -> GlobalScores:
    """Global DS/RC/IS over route records, their std, and per-km rates.

    Args:
        records: the scored route records present.
        total_routes: N (routes x repetitions); defaults to ``len(records)``. Missing
            records count with zeros.
        keys: infraction keys to report per km.
        formula: per-km formula.
    """
    n = max(len(records), total_routes or 0)
    ds, rc, is_ = (mean_std(_padded(records, n, a)) for a in ("ds", "rc", "is_"))
    km = sum(r.km_driven for r in records)
    km_off = sum(r.offlane_m for r in records) / 1000.0
    extras = aggregate_extras([dict(r.extras) for r in records])
    return GlobalScores(
        n_records=n,
        ds_mean=ds[0],
        ds_std=ds[1],
        rc_mean=rc[0],
        rc_std=rc[1],
        is_mean=is_[0],
        is_std=is_[1],
        per_km=tuple(per_km(records, keys, formula).items()),
        km_driven=km,
        offroad_pct=100.0 * km_off / max(km, KM_GUARD),
        extras=tuple(extras.items()),
    )


def repetition_stats(
    records: Sequence[ScoredRoute], routes_per_repetition: int | None = None
) -> RepetitionStats:
    """Mean and sample std over repetitions of each repetition's global DS/RC/IS.

    Args:
        records: scored route records of all repetitions.
        routes_per_repetition: the suite's route count; a repetition with fewer records
            counts the missing ones as zeros. Defaults to the records present.
    """
    reps = sorted({r.repetition for r in records})
    rows = []
    for rep in reps:
        sub = [r for r in records if r.repetition == rep]
        g = global_scores(sub, routes_per_repetition, keys=())
        rows.append((rep, g.ds_mean, g.rc_mean, g.is_mean))
    return RepetitionStats(
        repetitions=len(reps),
        ds=mean_std([row[1] for row in rows]),
        rc=mean_std([row[2] for row in rows]),
        is_=mean_std([row[3] for row in rows]),
        per_repetition=tuple(rows),
    )
