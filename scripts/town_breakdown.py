"""Per-town breakdown of run directories: where an agent's driving score is lost.

    .venv/bin/python scripts/town_breakdown.py results/matrix/longest6-like/expert [RUN_DIR ...]

For each run directory (read with ``metrics.io.read_run``, scored with its own profile) and
each town of its records, the script prints the number of records, the mean DS, RC and IS
over those records (the leaderboard's own mean, restricted to one town), how many records
did not complete and with which status, and the mean share of game time the ego stood still
(``time_stopped_s / duration_game_s``, from the records' extras), and the metres driven
outside the route's lanes, summed over the town's records (``ScoredRoute.offlane_m``, the
first number of CARLA's off-lane message). A town whose failures are all blocks and timeouts
at IS 1.0 is lost to waiting, not to infractions.

The DS and RC means per town are those of the ``town`` block of the run's ``tables.csv``
(``metrics.io.tables.group_block``, TransFuser's result_parser layout); that file has no IS,
no status within a town and no time stood still, which is what this script adds, in one
readable line per town.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from metrics.records import RouteStatus  # noqa: E402

SHORT_STATUS = {RouteStatus.AGENT_BLOCKED.value: "blocked",
                RouteStatus.AGENT_TIMED_OUT.value: "timed out",
                RouteStatus.ROUTE_DEVIATION.value: "deviated"}


@dataclass(frozen=True)
class TownRow:
    """One town of one run.

    Attributes:
        town: the records' town ('' when unknown).
        records: number of records in that town.
        ds, rc: mean driving score and route completion over them, %.
        is_: mean infraction score over them, in [0, 1].
        failures: status text -> count, for the records that did not complete.
        stopped: mean share of game time stood still, in [0, 1] (NaN if no record has it).
        offlane_m: metres driven outside the route's lanes, summed over the records.
    """

    town: str
    records: int
    ds: float
    rc: float
    is_: float
    failures: dict[str, int]
    stopped: float
    offlane_m: float


def breakdown(scored: list) -> list[TownRow]:
    """Per-town rows of scored records (``metrics.scoring.ScoredRoute``), sorted by town."""
    by_town: dict[str, list] = defaultdict(list)
    for s in scored:
        by_town[s.town].append(s)
    rows = []
    for town, rs in sorted(by_town.items()):
        n = len(rs)
        stood = [(dict(s.extras).get("time_stopped_s", math.nan), s.duration_game_s)
                 for s in rs]
        shares = [t / g for t, g in stood if g > 0 and math.isfinite(t)]
        rows.append(TownRow(
            town=town, records=n,
            ds=sum(s.ds for s in rs) / n, rc=sum(s.rc for s in rs) / n,
            is_=sum(s.is_ for s in rs) / n,
            failures=dict(Counter(s.status for s in rs if RouteStatus(s.status).failed)),
            stopped=sum(shares) / len(shares) if shares else math.nan,
            offlane_m=sum(s.offlane_m for s in rs)))
    return rows


def format_row(row: TownRow) -> str:
    """One printed line of a :class:`TownRow`."""
    fails = ", ".join(f"{c} {SHORT_STATUS.get(k, k)}" for k, c in sorted(row.failures.items()))
    stopped = "   n/a" if math.isnan(row.stopped) else f"{100 * row.stopped:5.1f}%"
    return (f"{row.town or '?':<8} {row.records:>7}  {row.ds:6.2f}  {row.rc:6.2f}  "
            f"{row.is_:4.2f}  {stopped}  {row.offlane_m:9.1f}   {sum(row.failures.values())}"
            + (f" ({fails})" if fails else ""))


def main(argv: list[str] | None = None) -> int:
    """Print the per-town rows of each run directory."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dirs", type=Path, nargs="+", help="ib-eval run directories")
    args = p.parse_args(argv)
    from metrics.io import read_run
    from metrics.io.leaderboard_json import LeaderboardFormatError
    from metrics.scoring import score_result

    for run_dir in args.run_dirs:
        try:
            results, meta = read_run(run_dir)
        except LeaderboardFormatError as e:
            print(f"town_breakdown: {e}; pass an ib-eval run directory", file=sys.stderr)
            return 2
        scored = [score_result(r, meta.profile) for r in results]
        print(f"{run_dir}: {meta.agent} on {meta.suite}, {len(scored)} of "
              f"{meta.total_routes} records (profile {meta.profile})")
        print("town     records      DS      RC    IS  stopped  off-lane m   not completed")
        for row in breakdown(scored):
            print(format_row(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
