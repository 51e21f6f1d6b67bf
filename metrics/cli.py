"""``ib-report``: merge run directories into a leaderboard, or re-score a checkpoint.

Usage::

    ib-report RUN_DIR... [--out leaderboard.csv]
    ib-report --rewrite RUN_DIR...
    ib-report --rescore FILE.json [--profile lb1|longest6|lb2|lb21] [--per-km FORMULA]
              [--messages-only]

Errors (bad input, unknown profile) print one line to stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import NoReturn

from metrics.aggregate import LEGACY, PerKmFormula
from metrics.io.leaderboard_json import LeaderboardFormatError
from metrics.io.run import read_run, rewrite_run
from metrics.profiles import PROFILE_NAMES, UnknownProfileError, get_profile
from metrics.report import format_rescore, merge_runs, rescore, write_leaderboard

PROG = "ib-report"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(2, f"{PROG}: error: {message} (see {PROG} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``ib-report``."""
    p = _Parser(prog=PROG,
                description="Merge run directories into a leaderboard, or re-score a checkpoint.")
    p.add_argument("run_dirs", nargs="*", metavar="RUN_DIR", help="run directories to merge")
    p.add_argument(
        "--out",
        default="leaderboard.csv",
        help="leaderboard CSV; .md and .png are written next to it",
    )
    p.add_argument(
        "--rescore",
        metavar="FILE.json",
        help="re-score a CARLA (LB1/LB2) or ib-eval checkpoint and print the numbers",
    )
    p.add_argument(
        "--profile",
        help=f"scoring profile for --rescore: {', '.join(PROFILE_NAMES)}"
        " (default: the file's own for ib-eval files, else lb1)",
    )
    p.add_argument(
        "--per-km",
        default=PerKmFormula.RESULT_PARSER.value,
        help="per-km formula: "
        + ", ".join(f.value for f in PerKmFormula)
        + f" ('legacy' = {LEGACY.value}, the TransFuser-family local leaderboards)",
    )
    p.add_argument(
        "--messages-only",
        action="store_true",
        help="re-score an ib-eval file from its messages, as a CARLA file",
    )
    p.add_argument(
        "--rewrite",
        action="store_true",
        help="write each RUN_DIR's files again from its results.json (the records are kept;"
        " routes.csv, summary.csv and tables.csv take the current format), no leaderboard",
    )
    return p


def _fail(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        if args.profile is not None:
            get_profile(args.profile)
        try:
            formula = LEGACY if args.per_km == "legacy" else PerKmFormula(args.per_km)
        except ValueError:
            choices = ", ".join([f.value for f in PerKmFormula] + ["legacy"])
            return _fail(f"unknown --per-km formula {args.per_km!r}; choose one of: {choices}")
        if args.rescore:
            if args.rewrite:
                return _fail("--rewrite takes RUN_DIR..., not --rescore FILE.json")
            if args.run_dirs:
                return _fail("give either RUN_DIR... or --rescore FILE.json, not both")
            report = rescore(args.rescore, args.profile, formula, args.messages_only)
            print(format_rescore(report))
            return 0
        if not args.run_dirs:
            return _fail("nothing to do: give RUN_DIR... or --rescore FILE.json")
        if args.profile is not None:
            return _fail("--profile applies to --rescore only; runs keep their own profile")
        if args.rewrite:
            for run_dir in args.run_dirs:  # every directory readable before any is written
                read_run(run_dir)
            for run_dir in args.run_dirs:
                meta = rewrite_run(run_dir)
                print(f"rewrote {run_dir} ({meta.agent} on {meta.suite})")
            return 0
        rows = merge_runs(args.run_dirs)
        for path in write_leaderboard(args.out, rows):
            print(f"wrote {path}")
        return 0
    except (LeaderboardFormatError, UnknownProfileError, ValueError) as exc:
        return _fail(str(exc))
    except OSError as exc:
        return _fail(f"{exc.filename or ''}: {exc.strerror or exc}")


if __name__ == "__main__":
    sys.exit(main())
