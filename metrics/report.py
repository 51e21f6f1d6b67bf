"""Merging run directories into a leaderboard, and re-scoring a checkpoint under a profile.

Leaderboard rule: one row per (agent, suite). Every repetition of every run directory of
that pair is one evaluation; the row holds the mean and sample std over those
evaluations of each evaluation's global DS/RC/IS (the "mean ± std over runs" of the
Longest6 and TransFuser tables, metrics spec §4.1-§4.2). Runs of one pair scored under
different profiles are refused (re-score them to one profile first).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from metrics.aggregate import (
    ALL_KEYS,
    OFFLANE_KEY,
    GlobalScores,
    PerKmFormula,
    global_scores,
    mean_std,
    repetition_stats,
)
from metrics.io.atomic import atomic_write_text
from metrics.io.csv import csv_text
from metrics.io.foreign import read_checkpoint, rescore_record
from metrics.io.leaderboard_json import RunMeta, read_results
from metrics.io.plots import plot_leaderboard
from metrics.io.run import read_run
from metrics.profiles import ScoringProfile, get_profile
from metrics.scoring import ScoredRoute, score_result

LEADERBOARD_COLUMNS = (
    "agent",
    "suite",
    "profile",
    "runs",
    "evaluations",
    "ds_mean",
    "ds_std",
    "rc_mean",
    "rc_std",
    "is_mean",
    "is_std",
)


@dataclass(frozen=True)
class LeaderboardRow:
    """One (agent, suite) row.

    Attributes:
        agent, suite, profile: what was evaluated and how it was scored.
        runs: run directories merged.
        evaluations: repetitions over all those runs (the std's sample size).
        ds, rc, is_: ``(mean, sample std)`` over evaluations.
    """

    agent: str
    suite: str
    profile: str
    runs: int
    evaluations: int
    ds: tuple[float, float]
    rc: tuple[float, float]
    is_: tuple[float, float]


def merge_runs(run_dirs: Sequence[str | os.PathLike[str]]) -> list[LeaderboardRow]:
    """Leaderboard rows from run directories, sorted by suite then agent.

    Raises:
        metrics.io.LeaderboardFormatError: a directory without our results.json.
        ValueError: runs of one (agent, suite) use different profiles.
    """
    groups: dict[tuple[str, str], list[tuple[RunMeta, list[tuple[float, float, float]]]]] = {}
    for run_dir in run_dirs:
        results, meta = read_run(run_dir)
        scored = [score_result(r, meta.profile) for r in results]
        reps = repetition_stats(scored, max(1, meta.total_routes // meta.repetitions))
        evals = [(ds, rc, is_) for _, ds, rc, is_ in reps.per_repetition]
        groups.setdefault((meta.agent, meta.suite), []).append((meta, evals))
    rows = []
    for (agent, suite), runs in sorted(groups.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        profiles = sorted({m.profile for m, _ in runs})
        if len(profiles) > 1:
            raise ValueError(
                f"runs of agent {agent!r} on suite {suite!r} use different profiles "
                f"({', '.join(profiles)}); re-run or re-score them under one profile"
            )
        evals = [e for _, ev in runs for e in ev]
        rows.append(
            LeaderboardRow(
                agent=agent,
                suite=suite,
                profile=profiles[0],
                runs=len(runs),
                evaluations=len(evals),
                ds=mean_std([e[0] for e in evals]),
                rc=mean_std([e[1] for e in evals]),
                is_=mean_std([e[2] for e in evals]),
            )
        )
    return rows


def _pm(pair: tuple[float, float], digits: int) -> str:
    mean, std = pair
    if math.isnan(mean):
        return "–"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def markdown_table(rows: Sequence[LeaderboardRow]) -> str:
    """Markdown in the shape of the paper's Tables I/II: one table per suite,
    ``Method | DS ↑ | RC ↑ | IS ↑`` with mean ± std."""
    out = []
    for suite in sorted({r.suite for r in rows}):
        sub = [r for r in rows if r.suite == suite]
        out.append(f"### {suite} (profile {sub[0].profile})\n")
        out.append("| Method | DS ↑ | RC ↑ | IS ↑ | evaluations |")
        out.append("|---|---|---|---|---|")
        for r in sub:
            out.append(
                f"| {r.agent} | {_pm(r.ds, 2)} | {_pm(r.rc, 2)} | {_pm(r.is_, 2)} "
                f"| {r.evaluations} |"
            )
        out.append("")
    return "\n".join(out)


def write_leaderboard(
    out_csv: str | os.PathLike[str], rows: Sequence[LeaderboardRow]
) -> list[Path]:
    """Write the CSV, and ``.md`` / ``.png`` with the same stem; returns the paths."""
    csv_path = Path(out_csv)
    md_path, png_path = csv_path.with_suffix(".md"), csv_path.with_suffix(".png")
    body = [
        [r.agent, r.suite, r.profile, r.runs, r.evaluations, *r.ds, *r.rc, *r.is_] for r in rows
    ]
    atomic_write_text(csv_path, csv_text([LEADERBOARD_COLUMNS, *body]))
    atomic_write_text(md_path, markdown_table(rows))
    plot_leaderboard(png_path, [(r.agent, r.suite, r.ds[0], r.ds[1]) for r in rows])
    return [csv_path, md_path, png_path]


# --------------------------------------------------------------------------- rescore


@dataclass(frozen=True)
class RescoreReport:
    """Recomputed global numbers of a checkpoint next to the stored ones.

    Attributes:
        path: the checkpoint.
        profile: profile used.
        formula: per-km formula used.
        source: 'typed events' (our ``_ib`` block) or 'messages'.
        n_records, total_routes: records present and expected.
        recomputed: global scores recomputed.
        stored: ``(name, value)`` pairs stored in the file (``ds``, ``rc``, ``is``, then
            the infraction keys of ``global_record.infractions``).
        keys: infraction keys reported.
    """

    path: str
    profile: str
    formula: PerKmFormula
    source: str
    n_records: int
    total_routes: int
    recomputed: GlobalScores
    stored: tuple[tuple[str, float], ...]
    keys: tuple[str, ...]


def rescore(
    path: str | os.PathLike[str],
    profile: str | ScoringProfile | None = None,
    formula: PerKmFormula = PerKmFormula.RESULT_PARSER,
    messages_only: bool = False,
) -> RescoreReport:
    """Re-score a checkpoint: IS from its infractions, RC as stored, globals from records.

    Args:
        path: a CARLA LB1/LB2 checkpoint, or our results.json.
        profile: scoring profile; default: ours' own profile, else ``lb1``.
        formula: per-km formula.
        messages_only: re-score our file from its messages, as a CARLA file would be.

    Raises:
        metrics.io.LeaderboardFormatError: not a leaderboard checkpoint.
        metrics.profiles.UnknownProfileError: unknown profile name.
    """
    ckpt = read_checkpoint(path)
    scored: list[ScoredRoute]
    results, meta = read_results(path) if ckpt.has_ib else ([], None)
    default = meta.profile if meta is not None else "lb1"
    prof = get_profile(profile if profile is not None else default)
    if meta is not None and not messages_only:
        scored = [score_result(r, prof) for r in results]
        source = "typed events"
    else:
        scored = [rescore_record(r, prof) for r in ckpt.records]
        source = "messages"
    file_keys = {k for r in ckpt.records for k, _ in r.infractions}
    keys = tuple(k for k in ALL_KEYS if k in file_keys or k in prof.infraction_keys)
    total = ckpt.progress[1] if ckpt.progress else len(ckpt.records)
    g = global_scores(scored, max(total, len(scored)), keys=keys, formula=formula)
    return RescoreReport(
        path=ckpt.path,
        profile=prof.name,
        formula=formula,
        source=source,
        n_records=len(scored),
        total_routes=max(total, len(scored)),
        recomputed=g,
        stored=ckpt.stored_scores + ckpt.stored_infractions,
        keys=keys,
    )


def format_rescore(rep: RescoreReport) -> str:
    """The rescore report as an aligned text table."""
    stored = dict(rep.stored)
    g = rep.recomputed
    lines = [
        f"{rep.path}: {rep.n_records} records of {rep.total_routes}, profile {rep.profile}, "
        f"IS from {rep.source}, per-km formula {rep.formula.value}",
        f"{'metric':<44}{'recomputed':>14}{'stored':>14}",
    ]

    def line(name: str, value: float, key: str | None) -> None:
        s = stored.get(key, math.nan) if key else math.nan
        s_txt = "-" if math.isnan(s) else f"{s:.3f}"
        lines.append(f"{name:<44}{value:>14.3f}{s_txt:>14}")

    line("DS (mean over records)", g.ds_mean, "ds")
    line("RC (mean over records)", g.rc_mean, "rc")
    line("IS (mean over records)", g.is_mean, "is")
    line("DS std (sample, over records)", g.ds_std, None)
    per_km = dict(g.per_km)
    for k in rep.keys:
        if k == OFFLANE_KEY:
            label = f"{k} (off-road %)" if rep.formula is PerKmFormula.RESULT_PARSER else k
        else:
            label = f"{k} per km"
        line(label, per_km[k], k)
    line("km driven", g.km_driven, None)
    return "\n".join(lines)
