"""Paired comparison of agents on the same records (route x repetition, same seeds).

    .venv/bin/python scripts/paired_comparison.py results/matrix/town05-short-like \
        --base interactionnet [--metric ds] [--largest 3]

Every ``ib-eval`` run directory under the given suite directory (one per agent, as
``scripts/results_matrix.py`` makes them) is read with ``metrics.io.read_run``; records are
paired on (route id, repetition), so each pair drove the same route with the same traffic
seed. For each other agent the script prints the number of pairs, the mean difference
``other - base`` of the metric with its standard error (sample std of the differences over
sqrt(n)), and how many pairs the other agent wins, ties and loses. A mean difference within
about two standard errors of 0 does not rank the two agents.

Each row also gives the base's and the agent's own value over the same pairs: the mean for
DS, RC and IS, the sum for ``--metric offlane`` (metres driven outside the route's lanes,
``ScoredRoute.offlane_m``) and for an infraction key such as ``--metric collisions_layout``
(``ScoredRoute.counts``). For those, less is better, so a win is a pair in which the agent
has less than the base.

``--largest K`` adds, under each agent's row, the median difference and the K pairs with the
largest gains of that agent over the base, with the mean over the other pairs: whether a mean
is carried by a few records.

``--spread`` adds the standard deviation of the paired differences, and for the base and the
agent that of the differences between their own repetitions of a route (repetition k minus
repetition 0, over the routes driven more than once): the traffic seed's noise. When the
first is much larger, the agents' difference changes from route to route, and more routes,
not more repetitions, shrink the standard error.

``--join A,B`` reads the run directories A and B as one agent, named ``A+B``: a run driven
in pieces with different ``--route-ids`` (``ib-eval`` fixes a run's routes, so more routes
need another ``--out``). They must hold the same agent, suite and profile and no record
twice, and where both ``ib-eval.json`` files hold them, the same seed offset, step timeout
and ``--agent-config`` bytes (``agent_config_sha256``; a run written before that hash names
only the config's path, and then the same config is the caller's word).

``--with RUN_DIR`` adds a run directory kept elsewhere, named by its folder: an agent option
driven on a scored suite (``results/options/...``) against that suite's rows of
``results/matrix``.

Records name the CPU kernels that drove them (``extras["kernels"]``,
``harness.runner.kernels``). Under an agent's row a ``kernels:`` line counts the pairs not
known to share them, where either side names its kernels: a sensor agent's pair driven on
other kernels can differ by the machine alone (docs/results.md, "Determinism"). Records
written before the field name none, and two such sides print no line.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from metrics.profiles import LB2_INFRACTION_KEYS  # noqa: E402

SCORES = {"ds": "ds", "rc": "rc", "is": "is_"}  # option -> ScoredRoute attribute; more is better
# then metres off the route's lanes and every infraction key of ScoredRoute.counts (LB2's
# keys hold LB1's): summed over the pairs, and less is better
METRICS = (*SCORES, "offlane", *LB2_INFRACTION_KEYS)


def paired(base: dict[tuple[str, int], float], other: dict[tuple[str, int], float],
           more_is_better: bool = True) -> tuple[int, float, float, int, int, int]:
    """(pairs, mean other - base, its standard error, wins, ties, losses) over shared keys.

    A win is a pair in which ``other`` is better: higher, or lower when ``more_is_better`` is
    False.
    """
    keys = sorted(set(base) & set(other))
    d = [other[k] - base[k] for k in keys]
    n = len(d)
    if n == 0:
        return 0, math.nan, math.nan, 0, 0, 0
    mean = sum(d) / n
    se = sample_std(d) / math.sqrt(n)  # NaN for a single pair
    higher = sum(x > 1e-9 for x in d)
    lower = sum(x < -1e-9 for x in d)
    wins, losses = (higher, lower) if more_is_better else (lower, higher)
    return n, mean, se, wins, n - wins - losses, losses


def own_values(base: dict[tuple[str, int], float], other: dict[tuple[str, int], float],
               total: bool) -> tuple[float, float]:
    """(base's, other's) mean over the shared keys, or their sums when ``total``."""
    keys = sorted(set(base) & set(other))
    if not keys:
        return math.nan, math.nan
    b, o = sum(base[k] for k in keys), sum(other[k] for k in keys)
    return (b, o) if total else (b / len(keys), o / len(keys))


def largest(base: dict[tuple[str, int], float], other: dict[tuple[str, int], float], k: int
            ) -> tuple[float, list[tuple[tuple[str, int], float]], float]:
    """(median other - base, the ``k`` largest differences with their keys, mean of the rest).

    The rest's mean is NaN when no pair is left; ties in the differences keep key order.
    """
    d = sorted(((other[key] - base[key], key) for key in sorted(set(base) & set(other))),
               key=lambda x: x[0], reverse=True)
    n = len(d)
    if n == 0:
        return math.nan, [], math.nan
    vals = sorted(x for x, _ in d)
    median = vals[n // 2] if n % 2 else 0.5 * (vals[n // 2 - 1] + vals[n // 2])
    top = [(key, x) for x, key in d[:k]]
    rest = [x for x, _ in d[k:]]
    return median, top, sum(rest) / len(rest) if rest else math.nan


def sample_std(d: list[float]) -> float:
    """Sample standard deviation (n - 1), NaN for fewer than 2 values."""
    n = len(d)
    if n < 2:
        return math.nan
    mean = sum(d) / n
    return math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1))


def spread(base: dict[tuple[str, int], float], other: dict[tuple[str, int], float]) -> float:
    """Standard deviation of ``other - base`` over the shared keys."""
    return sample_std([other[k] - base[k] for k in sorted(set(base) & set(other))])


def repetition_spread(values: dict[tuple[str, int], float]) -> tuple[int, float]:
    """(differences, their standard deviation): repetition k minus repetition 0 of the same
    route, for every k > 0 of every route that has a repetition 0."""
    d = [v - values[(rid, 0)] for (rid, k), v in sorted(values.items())
         if k > 0 and (rid, 0) in values]
    return len(d), sample_std(d)


def _std_of(n: int, std: float) -> str:
    """``std (n)``, or ``- (n)`` where fewer than 2 differences give no standard deviation."""
    return f"{std:.2f} ({n})" if n > 1 else f"- ({n})"


class JoinError(ValueError):
    """``--join`` named run directories that cannot be read as one agent."""


def scores(run_dirs: list[Path], metric: str) -> dict[tuple[str, int], float]:
    """(route id, repetition) -> the metric of each record of the run directories, read as
    one agent (same agent, suite and profile; no record twice)."""
    out: dict[tuple[str, int], float] = {}
    first = None
    for run_dir in run_dirs:
        kind, piece = _scores_of(run_dir, metric)
        if first is not None and kind != first:
            raise JoinError(f"--join: {run_dir} holds agent/suite/profile {kind}, "
                            f"{run_dirs[0]} {first}; join pieces of one run only")
        first = kind
        if run_dir is not run_dirs[0]:
            _same_options(run_dirs[0], run_dir)
        twice = sorted(set(out) & set(piece))
        if twice:
            rid, rep = twice[0]
            raise JoinError(f"--join: route {rid} repetition {rep} is in {run_dir} and an "
                            "earlier directory; join pieces that share no record")
        out.update(piece)
    return out


def kernels(run_dirs: list[Path]) -> dict[tuple[str, int], str]:
    """(route id, repetition) -> the part of the record's kernel fingerprint by which
    records may differ (``harness.runner.kernels.kernel_key``: all of it, or for portable
    kernels all but the CPU) as canonical JSON, '' where the record names none (written
    before ``extras["kernels"]``)."""
    from harness.runner.kernels import kernel_key

    return {(r.route_id, r.repetition): json.dumps(kernel_key(r.extras["kernels"]),
                                                   sort_keys=True)
            if isinstance(r.extras.get("kernels"), dict) else ""
            for d in run_dirs for r in _read(d)[0]}


@functools.cache
def _read(run_dir: Path):
    """``metrics.io.read_run`` of a run directory, once per directory (the scores and the
    kernels both read it)."""
    from metrics.io import read_run

    return read_run(run_dir)


def _label(fingerprint_json: str) -> str:
    """A fingerprint of :func:`kernels` in a few words (``harness.runner.kernels.describe``)."""
    from harness.runner.kernels import describe

    return describe(json.loads(fingerprint_json))


def kernel_note(base: dict[tuple[str, int], str], other: dict[tuple[str, int], str],
                label=str) -> str | None:
    """The ``kernels:`` line for the shared pairs, or None when every pair names the same
    kernels on both sides or neither side names any; ``label`` names a fingerprint."""
    keys = sorted(set(base) & set(other))
    if not any(base[k] or other[k] for k in keys):
        return None
    apart = [k for k in keys if not base[k] or base[k] != other[k]]
    if not apart:
        return None

    def count(side: dict[tuple[str, int], str]) -> str:
        names: dict[str, int] = {}
        for k in apart:
            name = label(side[k]) if side[k] else "not named"
            names[name] = names.get(name, 0) + 1
        return "; ".join(f"{n} x {name}" for name, n in sorted(names.items()))

    return (f"    kernels: {len(apart)} of {len(keys)} pairs not known to share CPU kernels "
            f"(base: {count(base)}; agent: {count(other)}); such pairs can differ by the "
            "machine alone")


JOIN_KEYS = ("seed_offset", "step_timeout_s", "agent_config_sha256")
"""Keys of ``ib-eval.json`` (``harness.runner.suite_runner.run_identity``) that the pieces
of one run share; the route ids and their hash differ by design."""


def _same_options(a: Path, b: Path) -> None:
    """Raise JoinError where the ``ib-eval.json`` of ``a`` and ``b`` both hold a key of
    JOIN_KEYS with different values."""
    def identity(d: Path) -> dict:
        try:
            return json.loads((d / "ib-eval.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}

    ia, ib = identity(a), identity(b)
    for key in JOIN_KEYS:
        if ia.get(key) is not None and ib.get(key) is not None and ia[key] != ib[key]:
            raise JoinError(f"--join: {a} and {b} were run with other {key}; join pieces "
                            "of one run only")


def _scores_of(run_dir: Path, metric: str
               ) -> tuple[tuple[str, str, str], dict[tuple[str, int], float]]:
    """((agent, suite, profile), the metric by (route id, repetition)) of one run directory."""
    from metrics.scoring import score_result

    def value(scored) -> float:
        if metric in SCORES:
            return float(getattr(scored, SCORES[metric]))
        if metric == "offlane":
            return float(scored.offlane_m)
        return float(dict(scored.counts).get(metric, 0))

    results, meta = _read(run_dir)
    return (meta.agent, meta.suite, meta.profile), {
        (r.route_id, r.repetition): value(score_result(r, meta.profile)) for r in results}


def main(argv: list[str] | None = None) -> int:
    """Print the paired differences against ``--base``."""
    _read.cache_clear()  # each call reads the directories as they are now
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("suite_dir", type=Path, help="a directory of run directories, one per agent")
    p.add_argument("--base", required=True, help="the agent (run directory name) to compare to")
    p.add_argument("--metric", choices=METRICS, default="ds")
    p.add_argument("--largest", type=int, default=0, metavar="K",
                   help="also print the median and each agent's K largest gains over the base")
    p.add_argument("--spread", action="store_true",
                   help="also print the spread of the differences and between repetitions")
    p.add_argument("--join", action="append", default=[], metavar="A,B",
                   help="read these run directories as one agent named A+B (repeatable)")
    p.add_argument("--with", dest="extra", action="append", default=[], type=Path,
                   metavar="RUN_DIR", help="also compare this run directory from elsewhere "
                   "(e.g. results/options/...), named by its folder (repeatable)")
    args = p.parse_args(argv)
    runs = {d.name: [d] for d in sorted(args.suite_dir.iterdir())
            if (d / "results.json").is_file()} if args.suite_dir.is_dir() else {}
    for d in args.extra:
        if not (d / "results.json").is_file() or d.name in runs:
            why = "has no results.json" if d.name not in runs else \
                f"has the name of a run directory of {args.suite_dir}"
            print(f"paired_comparison: --with {d} {why}; pass another run directory",
                  file=sys.stderr)
            return 2
        runs[d.name] = [d]
    for group in args.join:
        names = [n for n in group.split(",") if n]
        missing = [n for n in names if n not in runs]
        if len(set(names)) < 2 or len(set(names)) < len(names) or missing:
            lacking = f"; no {', '.join(missing)}" if missing else ""
            print(f"paired_comparison: --join {group!r} needs two or more different run "
                  f"directories of {args.suite_dir}{lacking}", file=sys.stderr)
            return 2
        runs["+".join(names)] = [d for n in names for d in runs.pop(n)]
    if args.base not in runs:
        print(f"paired_comparison: no run directory {args.base!r} with a results.json in "
              f"{args.suite_dir}; pass a suite directory of results/matrix", file=sys.stderr)
        return 2
    try:
        return _compare(args, runs)
    except JoinError as e:
        print(f"paired_comparison: {e}", file=sys.stderr)
        return 2


def _compare(args: argparse.Namespace, runs: dict[str, list[Path]]) -> int:
    base = scores(runs[args.base], args.metric)
    base_kernels = kernels(runs[args.base])
    total = args.metric not in SCORES
    own = "sum" if total else "mean"
    print(f"{args.suite_dir}: {args.metric} of each agent minus {args.base}'s, paired "
          f"on (route, repetition){'; less is better' if total else ''}")
    width = max([20, *(len(name) for name in runs)])  # a joined name may be longer
    print(f"{'agent':<{width + 2}}pairs   base {own}  agent {own}   mean diff   std err   "
          "wins/ties/losses")
    for name, run in runs.items():
        if name == args.base:
            continue
        other = scores(run, args.metric)
        n, mean, se, w, t, lo = paired(base, other, more_is_better=not total)
        if n == 0:  # a run just started, or one on other routes: nothing to compare yet
            print(f"{name:<{width}} {n:>6}  no record in common with {args.base}")
            continue
        b, o = own_values(base, other, total)
        print(f"{name:<{width}} {n:>6}  {b:>9.2f}  {o:>10.2f}  {mean:>+10.2f}  {se:>8.2f}   "
              f"{w}/{t}/{lo}")
        note = kernel_note(base_kernels, kernels(run), label=_label)
        if note:
            print(note)
        if args.largest > 0:
            median, top, rest = largest(base, other, args.largest)
            gains = ", ".join(f"route {rid} rep {rep} {x:+.2f}" for (rid, rep), x in top)
            print(f"    median {median:+.2f}; largest {len(top)}: {gains} (sum "
                  f"{sum(x for _, x in top):+.2f}); mean of the other {n - len(top)}: "
                  f"{rest:+.2f}")
        if args.spread:
            nb, sb = repetition_spread(base)
            no, so = repetition_spread(other)
            print(f"    std of the differences {spread(base, other):.2f}; between "
                  f"repetitions: {args.base} {_std_of(nb, sb)}, {name} {_std_of(no, so)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
