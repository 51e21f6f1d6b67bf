"""``leaderboard.png``: driving score with error bars, one group of bars per suite.

Uses matplotlib's object API with the Agg canvas directly (no pyplot, no global backend
switch), so importing or calling it changes no process-wide state.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence

from metrics.io.atomic import atomic_write_bytes


def plot_leaderboard(
    path: str | os.PathLike[str],
    rows: Sequence[tuple[str, str, float, float]],
    title: str = "Driving score (mean ± std)",
) -> None:
    """Write a grouped bar chart of DS ± std.

    Args:
        path: the PNG to write (atomically).
        rows: ``(agent, suite, ds_mean, ds_std)`` per leaderboard row.
        title: the figure title.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    suites = sorted({r[1] for r in rows})
    agents = sorted({r[0] for r in rows})
    table = {(r[0], r[1]): (r[2], r[3]) for r in rows}
    fig = Figure(figsize=(max(4.0, 1.6 * len(suites) * max(1, len(agents)) ** 0.5 + 2), 3.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / max(1, len(agents))
    for j, agent in enumerate(agents):
        xs, means, stds = [], [], []
        for i, suite in enumerate(suites):
            if (agent, suite) in table:
                mean, std = table[(agent, suite)]
                xs.append(i - 0.4 + width * (j + 0.5))
                means.append(mean)
                stds.append(0.0 if math.isnan(std) else std)
        ax.bar(xs, means, width, yerr=stds, capsize=3, label=agent)
    ax.set_xticks(range(len(suites)), suites)
    ax.set_ylabel("DS")
    ax.set_ylim(0, 100)
    ax.set_title(title)
    if agents:
        ax.legend(fontsize="small")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    atomic_write_bytes(path, buf.getvalue())
