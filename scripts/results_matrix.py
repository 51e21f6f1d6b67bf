"""Run the leaderboard matrix (agents x suites x repetitions) and write docs/results.md's table.

    .venv/bin/python scripts/results_matrix.py --suites town05-short-like \\
        --agents expert rule-based interactionnet --repetitions 3 --workers 2

Each (suite, agent) pair is one ``ib-eval`` run in ``results/matrix/<suite>/<agent>/``
(``--resume``d when it exists, so an interrupted matrix continues, and a run of fewer
repetitions only drives the new ones; with ``--rerun-crashed`` the resume also drives again
the records that ended "Failed - Simulation crashed", which the run's line names until
then). Then ``ib-report``
merges every run directory under ``results/matrix`` into
``docs/results/leaderboard.{csv,md,png}``, and the markdown table is copied into
``docs/results.md`` between ``<!-- results:begin -->`` and ``<!-- results:end -->``,
with the commands that produced it and the commit whose code drove each. The run
directories are committed (``.gitignore`` keeps ``results/matrix``), so ``--report-only``
rebuilds the table on a fresh clone and a later machine resumes a run where it stopped.
A run not yet finished is listed under the table but left out of it.
Nothing is tuned here: the agents and suites are evaluated as shipped.
"""

from __future__ import annotations

import argparse
import itertools
import json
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


def _crashed(out: Path) -> int:
    """Records of ``out`` that ended in a status ``--rerun-crashed`` drives again."""
    from harness.runner.suite_runner import RERUN_STATUSES
    from metrics.io import read_run

    if not (out / "results.json").is_file():
        return 0
    return sum(r.status in RERUN_STATUSES for r in read_run(out)[0])


def _progress(out: Path) -> tuple[int, int]:
    """(records written, records expected) of the run directory ``out``; (0, 0) for none."""
    from metrics.io import read_run

    if not (out / "results.json").is_file():
        return 0, 0
    results, meta = read_run(out)
    return len(results), meta.total_routes


def _finished(out: Path) -> bool:
    """True for a run directory with every record written (a partial run stays out of the
    table: its missing records would count as DS 0)."""
    done, total = _progress(out)
    return 0 < total == done


def _eval(suite: str, agent: str, reps: int, workers: int, rerun_crashed: bool) -> dict:
    """Drive (or resume) one run; returns its sitting for the log. Exit 130 (Ctrl-C or
    SIGTERM on ``ib-eval``) is a sitting too: the records so far stay, for a later resume."""
    out = MATRIX / suite / agent
    cmd = [str(BIN / "ib-eval"), "--suite", suite, "--agent", agent, "--repetitions",
           str(reps), "--workers", str(workers), "--out", str(out), "--quiet"]
    kept, _ = _progress(out)
    if (out / "results.json").exists():
        cmd.append("--resume")
        if rerun_crashed:
            cmd.append("--rerun-crashed")
    code = _commit()
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT)
    if proc.returncode not in (0, 1, 130):
        raise SystemExit(f"ib-eval failed (exit {proc.returncode}): {' '.join(cmd)}")
    done, total = _progress(out)
    from harness.runner.kernels import kernel_fingerprint

    return {"run": f"{suite}/{agent}", "command": " ".join(_shown(c) for c in cmd),
            "code": code, "wall_s": round(time.perf_counter() - start, 1), "kept": kept,
            "records": done, "total": total, "crashed": _crashed(out), "exit": proc.returncode,
            "date": time.strftime("%Y-%m-%d"), "kernels": kernel_fingerprint()}


def _summary(sittings: list[dict]) -> str:
    """One doc line for a run from all its sittings (oldest first)."""
    last = sittings[-1]
    # A sitting cut off with its machine (no exit, so no timer) logs wall_s as null.
    wall = sum(x["wall_s"] for x in sittings if x["wall_s"] is not None)
    lost = sum(x["wall_s"] is None for x in sittings)
    codes = ", ".join(dict.fromkeys(x["code"] for x in sittings))
    when = f" in {len(sittings)} sittings" if len(sittings) > 1 else ""
    text = f"- `{last['command']}`: {'over ' if lost else ''}{wall:.0f} s{when} (code {codes}"
    if lost:
        plural = "s" if lost > 1 else ""
        text += f"; wall time of {lost} sitting{plural} not recorded: machine shut down"
    text += ")"
    if last["records"] < last["total"]:
        text += f"; {last['records']} of {last['total']} records so far, not in the table"
    if crashed := last.get("crashed", 0):  # logged since --rerun-crashed
        text += (f"; {crashed} record(s) 'Failed - Simulation crashed' (counted as driven; "
                 "`--rerun-crashed` drives them again)")
    return text


def _commit(root: Path = ROOT) -> str:
    """The code that drives a run: the short commit of ``root``, ``+changes`` when tracked
    files outside ``results/`` and ``docs/`` (which the matrix itself rewrites) differ from
    it, or ``unknown`` outside a git checkout."""
    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True)

    head = git("rev-parse", "--short=7", "HEAD")
    if head.returncode != 0:
        return "unknown"
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".",
                ":(exclude)results", ":(exclude)docs").stdout.strip()
    return head.stdout.strip() + ("+changes" if dirty else "")


def _shown(arg: str) -> str:
    """One argument as the docs show it: tools by name, paths relative to the repository."""
    if arg.startswith(str(BIN)):
        return Path(arg).name
    return str(Path(arg).relative_to(ROOT)) if arg.startswith(str(ROOT)) else arg


def _write_doc(table: str, lines: list[str], last_date: str) -> None:
    """Put the table and the run lines between the markers of ``DOC``; ``last_date`` is the
    date of the newest sitting, so rebuilding the same records rewrites the same text."""
    text = DOC.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{DOC} lacks the {BEGIN} / {END} markers")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    body = ("Produced by `.venv/bin/python scripts/results_matrix.py` (newest sitting: "
            f"{last_date}); the `ib-eval` runs it made (wall time on this "
            "2-core machine):\n\n" + "\n".join(lines) + "\n\nThen `ib-report` over the "
            "finished runs of `results/matrix/*/*`, `--out docs/results/leaderboard.csv`:"
            "\n\n" + table.strip())
    DOC.write_text(f"{head}{BEGIN}\n{body}\n{END}{tail}", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Run the missing evaluations, then rebuild the leaderboard and the doc table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suites", nargs="+", default=["town05-short-like"])
    p.add_argument("--agents", nargs="+", default=["expert", "rule-based", "interactionnet"])
    p.add_argument("--repetitions", type=int, default=3)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--report-only", action="store_true", help="only rebuild the table")
    p.add_argument("--rerun-crashed", action="store_true",
                   help="resume with ib-eval --rerun-crashed: drive again the records that "
                        "ended 'Failed - Simulation crashed'")
    args = p.parse_args(argv)
    log = MATRIX / "sittings.json"  # every ib-eval the matrix made, oldest first
    sittings = json.loads(log.read_text(encoding="utf-8")) if log.exists() else []
    interrupted = False
    todo = [] if args.report_only else itertools.product(args.suites, args.agents)
    for suite, agent in todo:
        sitting = _eval(suite, agent, args.repetitions, args.workers, args.rerun_crashed)
        sittings.append(sitting)
        log.write_text(json.dumps(sittings, indent=1) + "\n", encoding="utf-8")
        print(_summary([x for x in sittings if x["run"] == sitting["run"]]), flush=True)
        interrupted = sitting["exit"] == 130
        if interrupted:
            break
    by_run: dict[str, list[dict]] = {}
    for x in sittings:
        by_run.setdefault(x["run"], []).append(x)
    lines = [_summary(by_run[k]) for k in sorted(by_run)]
    runs = sorted(str(d) for d in MATRIX.glob("*/*") if _finished(d))
    if not runs:
        print(f"results_matrix: no finished run under {MATRIX}; the table is unchanged",
              file=sys.stderr)
        return 130 if interrupted else 2
    BOARD.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([str(BIN / "ib-report"), *runs, "--out", str(BOARD)], cwd=ROOT, check=True)
    if lines:
        dates = [x["date"] for x in sittings if x.get("date")]
        _write_doc(BOARD.with_suffix(".md").read_text(encoding="utf-8"), lines,
                   max(dates) if dates else "an unrecorded date")
    print(BOARD.with_suffix(".md").read_text(encoding="utf-8"))
    if interrupted:
        print("results_matrix: interrupted; the same command resumes it", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
