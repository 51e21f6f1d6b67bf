"""What ``ib-eval`` shows: a progress bar while routes run, a summary table at the end.

The bar counts route metres (each record's keypoint length, times its route completion
while it runs), so its rate and ETA follow the work left, not the route count. Around it:
records done / total, the route completion of the running records, and the ratio of
simulated time to wall time so far. When the stream is not a terminal (a CI log), the
bar is replaced by one line per finished record.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import TextIO

from tqdm import tqdm

from harness.runner.episode import EpisodeProgress, EpisodeTask
from harness.runner.plan import polyline_length
from metrics.aggregate import global_scores, repetition_stats
from metrics.records import RouteResult
from metrics.scoring import score_result


class ProgressBar:
    """The live bar of a run.

    Args:
        tasks: the records this session will run.
        done: records already finished (kept from a resumed ``results.json``).
        total: records of the whole run.
        enabled: False draws nothing (tests, ``--quiet``).
        stream: where the bar goes.
    """

    def __init__(self, tasks: Sequence[EpisodeTask], done: int, total: int,
                 enabled: bool = True, stream: TextIO | None = None):
        self.length = {t.key: polyline_length(t.route.keypoints) for t in tasks}
        self.names = {t.key: t.route.route_id for t in tasks}
        self.done, self.total = done, total
        self.running: dict[tuple[int, int], EpisodeProgress] = {}
        self.finished_m = 0.0
        self.game_s = 0.0
        self.t0 = time.perf_counter()
        self.stream = stream or sys.stderr
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.lines = enabled and not tty
        self.bar = tqdm(total=round(sum(self.length.values())), unit="m",
                        disable=not (enabled and tty), file=self.stream, dynamic_ncols=True,
                        smoothing=0.1, mininterval=0.2,
                        bar_format="{desc} {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]")
        self._draw()

    def _draw(self) -> None:
        live_m = sum(p.route_completion / 100.0 * self.length.get(k, 0.0)
                     for k, p in self.running.items())
        self.bar.n = min(round(self.finished_m + live_m), self.bar.total)
        wall = time.perf_counter() - self.t0
        game = self.game_s + sum(p.game_s for p in self.running.values())
        current = ", ".join(f"{self.names.get(k, k[0])}: RC {p.route_completion:.0f}%"
                            for k, p in sorted(self.running.items()))
        ratio = f"game/wall {game / wall:.2f}x" if wall > 0 and game > 0 else ""
        parts = (f"routes {self.done}/{self.total}", current, ratio)
        self.bar.set_description_str(" | ".join(p for p in parts if p), refresh=False)
        self.bar.refresh()

    def update(self, progress: EpisodeProgress) -> None:
        """A running record reported its route completion."""
        self.running[progress.key] = progress
        self._draw()

    def finished(self, task: EpisodeTask, result: RouteResult) -> None:
        """A record finished."""
        self.running.pop(task.key, None)
        self.done += 1
        self.finished_m += self.length.get(task.key, 0.0)
        self.game_s += result.duration_game_s
        if self.lines:
            print(f"[{self.done}/{self.total}] {result.record_name}: {result.status.value} "
                  f"(RC {result.route_completion:.1f} %, {result.duration_game_s:.1f} s game, "
                  f"{result.duration_system_s:.1f} s wall)", file=self.stream, flush=True)
        self._draw()

    def close(self) -> None:
        """Remove the bar."""
        self.bar.close()


def summary_table(results: Sequence[RouteResult], profile: str, total: int,
                  routes_per_repetition: int) -> str:
    """The end-of-run table: DS, RC and IS as mean ± std over route records and over
    repetitions, with the status counts.

    Args:
        results: the records of the run.
        profile: the scoring profile.
        total: records the run should have (missing ones count as zero).
        routes_per_repetition: the suite's route count.
    """
    scored = [score_result(r, profile) for r in results]
    g = global_scores(scored, total, keys=())
    reps = repetition_stats(scored, routes_per_repetition)
    lines = [
        f"{'':4}{'mean':>9}  {'± std (records)':>16}  {'± std (repetitions)':>20}",
        f"{'DS':4}{g.ds_mean:9.3f}  {g.ds_std:16.3f}  {reps.ds[1]:20.3f}",
        f"{'RC':4}{g.rc_mean:9.3f}  {g.rc_std:16.3f}  {reps.rc[1]:20.3f}",
        f"{'IS':4}{g.is_mean:9.3f}  {g.is_std:16.3f}  {reps.is_[1]:20.3f}",
    ]
    counts: dict[str, int] = {}
    for s in scored:
        counts[s.status] = counts.get(s.status, 0) + 1
    status = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
    lines.append(f"{len(results)}/{total} records ({profile}): {status or 'none'}")
    return "\n".join(lines)
