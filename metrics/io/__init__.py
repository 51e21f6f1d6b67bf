"""The file edge of metrics: leaderboard JSON in and out, CSVs, tables, plots.

Public entry points::

    write_run(out_dir, results, *, agent, suite, profile, repetitions, total_routes)
    read_run(out_dir) -> (list[RouteResult], RunMeta)
    rewrite_run(out_dir) -> RunMeta                 # derived files again, current format
    read_checkpoint(path) -> ForeignCheckpoint      # any LB1/LB2 checkpoint
"""

from metrics.io.foreign import ForeignCheckpoint, ForeignRecord, read_checkpoint, rescore_record
from metrics.io.leaderboard_json import LeaderboardFormatError, RunMeta, read_results
from metrics.io.run import read_run, rewrite_run, write_run

__all__ = [
    "ForeignCheckpoint",
    "ForeignRecord",
    "LeaderboardFormatError",
    "RunMeta",
    "read_checkpoint",
    "read_results",
    "read_run",
    "rescore_record",
    "rewrite_run",
    "write_run",
]
