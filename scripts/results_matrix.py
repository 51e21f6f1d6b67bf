"""Run the leaderboard matrix (agents x suites x repetitions) and write docs/results.md's table.

    .venv/bin/python scripts/results_matrix.py --suites town05-short-like \\
        --agents expert rule-based interactionnet --repetitions 3 --workers 2

Each (suite, agent) pair is one ``ib-eval`` run in ``results/matrix/<suite>/<agent>/``
(``--resume``d when it exists, so an interrupted matrix continues, and a run of fewer
repetitions only drives the new ones). Then ``ib-report``
merges every run directory under ``results/matrix`` into
``docs/results/leaderboard.{csv,md,png}``, and the markdown table is copied into
``docs/results.md`` between ``<!-- results:begin -->`` and ``<!-- results:end -->``,
with the commands that produced it and the commit whose code drove each. The run
directories are committed (``.gitignore`` keeps ``results/matrix``), so ``--report-only``
rebuilds the table on a fresh clone and a later machine resumes a run where it stopped.
Nothing is tuned here: the agents and suites are evaluated as shipped.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
MATRIX = ROOT / "results" / "matrix"
DOC = ROOT / "docs" / "results.md"
BOARD = ROOT / "docs" / "results" / "leaderboard.csv"
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"


def _kept(out: Path) -> int:
    """Records already in the run directory ``out`` (0 for a new run)."""
    from metrics.io import read_run

    return len(read_run(out)[0]) if (out / "results.json").is_file() else 0


def _eval(suite: str, agent: str, reps: int, workers: int) -> tuple[list[str], float, int]:
    out = MATRIX / suite / agent
    cmd = [str(BIN / "ib-eval"), "--suite", suite, "--agent", agent, "--repetitions",
           str(reps), "--workers", str(workers), "--out", str(out), "--quiet"]
    kept = _kept(out)
    if (out / "results.json").exists():
        cmd.append("--resume")
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT)
    if proc.returncode not in (0, 1):
        raise SystemExit(f"ib-eval failed (exit {proc.returncode}): {' '.join(cmd)}")
    return cmd, time.perf_counter() - start, kept


def _commit(root: Path = ROOT) -> str:
    """The code that drives a run: the short commit of ``root``, ``+changes`` when tracked
    files differ from it, or ``unknown`` outside a git checkout."""
    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True)

    head = git("rev-parse", "--short=7", "HEAD")
    if head.returncode != 0:
        return "unknown"
    dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
    return head.stdout.strip() + ("+changes" if dirty else "")


def _shown(arg: str) -> str:
    """One argument as the docs show it: tools by name, paths relative to the repository."""
    if arg.startswith(str(BIN)):
        return Path(arg).name
    return str(Path(arg).relative_to(ROOT)) if arg.startswith(str(ROOT)) else arg


def _write_doc(table: str, lines: list[str]) -> None:
    text = DOC.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{DOC} lacks the {BEGIN} / {END} markers")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    body = ("Produced by `.venv/bin/python scripts/results_matrix.py` on "
            f"{time.strftime('%Y-%m-%d')}; the `ib-eval` runs it made (wall time on this "
            "2-core machine):\n\n" + "\n".join(lines) + "\n\nThen `ib-report "
            "results/matrix/*/* --out docs/results/leaderboard.csv`:\n\n" + table.strip())
    DOC.write_text(f"{head}{BEGIN}\n{body}\n{END}{tail}", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Run the missing evaluations, then rebuild the leaderboard and the doc table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suites", nargs="+", default=["town05-short-like"])
    p.add_argument("--agents", nargs="+", default=["expert", "rule-based", "interactionnet"])
    p.add_argument("--repetitions", type=int, default=3)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--report-only", action="store_true", help="only rebuild the table")
    args = p.parse_args(argv)
    log = MATRIX / "commands.txt"  # one line per (suite, agent): the latest command
    done = dict(ln.split("\t", 1) for ln in log.read_text().splitlines()) if log.exists() else {}
    if not args.report_only:
        for suite in args.suites:
            for agent in args.agents:
                code = _commit()
                cmd, wall, kept = _eval(suite, agent, args.repetitions, args.workers)
                shown = " ".join(_shown(c) for c in cmd)
                note = f"; {kept} records were kept from before" if kept else ""
                done[f"{suite}/{agent}"] = f"- `{shown}`: {wall:.0f} s (code {code}{note})"
                print(done[f"{suite}/{agent}"], flush=True)
                log.write_text("".join(f"{k}\t{v}\n" for k, v in sorted(done.items())))
    lines = [done[k] for k in sorted(done)]
    runs = sorted(str(d) for d in MATRIX.glob("*/*") if (d / "results.json").exists())
    BOARD.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([str(BIN / "ib-report"), *runs, "--out", str(BOARD)], cwd=ROOT, check=True)
    if lines:
        _write_doc(BOARD.with_suffix(".md").read_text(encoding="utf-8"), lines)
    print(BOARD.with_suffix(".md").read_text(encoding="utf-8"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
