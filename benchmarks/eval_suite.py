"""Wall time of an ``ib-eval`` run, and its game-time / wall-time ratio.

    .venv/bin/python benchmarks/eval_suite.py --suite longest6-like --agent expert --workers 2

Runs the real ``ib-eval`` in a subprocess, then reads the run's ``results.json``. The
result is printed and written as one row of the "Evaluation runs" table in
``docs/performance.md`` (between ``<!-- eval:begin -->`` and ``<!-- eval:end -->``); a
row with the same suite, agent, workers, repetitions and route ids is replaced, other
rows are kept.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- eval:begin -->", "<!-- eval:end -->"
HEADER = ("| suite | agent | workers | repetitions | routes | records | wall | game | "
          "game/wall | DS | RC | IS | date |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def _hms(seconds: float) -> str:
    m, s = divmod(round(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


def _update_doc(key: tuple[str, ...], row: str, command: str) -> None:
    text = DOC.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    body, tail = rest.split(END, 1)
    rows = [line for line in body.splitlines() if line.startswith("| ") and "---" not in line
            and not line.startswith("| suite |")]
    rows = [r for r in rows if tuple(c.strip() for c in r.strip("|").split("|")[:5]) != key]
    rows.append(row)
    new = (f"{BEGIN}\nCommand: `.venv/bin/python benchmarks/eval_suite.py ...` (it runs "
           f"`ib-eval` and reads its `results.json`); last: `{command}`. "
           "`wall` is the whole `ib-eval` process, `game` the simulated time summed over "
           "records.\n\n" + HEADER + "\n" + "\n".join(rows) + f"\n{END}")
    DOC.write_text(head + new + tail, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Run, measure, print, and update docs/performance.md."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="smoke")
    p.add_argument("--agent", default="expert")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--repetitions", type=int, default=1)
    p.add_argument("--route-ids", default="")
    p.add_argument("--no-doc", action="store_true", help="print only")
    p.add_argument("--out", type=Path, help="keep the run here (default: a temp dir)")
    args = p.parse_args(argv)
    run_dir = args.out if args.out else Path(tempfile.mkdtemp(prefix="ib-bench-")) / "run"
    cmd = [str(Path(sys.executable).parent / "ib-eval"), "--suite", args.suite, "--agent",
           args.agent, "--workers", str(args.workers), "--repetitions",
           str(args.repetitions), "--out", str(run_dir), "--quiet"]
    if args.route_ids:
        cmd += ["--route-ids", args.route_ids]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, env=os.environ.copy())
    wall = time.perf_counter() - start
    if proc.returncode not in (0, 1):
        print(f"ib-eval failed with exit code {proc.returncode}", file=sys.stderr)
        return proc.returncode
    data = json.loads((run_dir / "results.json").read_text())
    ck = data["_checkpoint"]
    game = float(ck["global_record"]["meta"]["duration_game"])
    scores = ck["global_record"]["scores"]
    n = len(ck["records"])
    shown = (f"--suite {args.suite} --agent {args.agent} --workers {args.workers} "
             f"--repetitions {args.repetitions}"
             + (f" --route-ids {args.route_ids}" if args.route_ids else ""))
    print(f"{shown}: {n} records, wall {wall:.1f} s, game {game:.1f} s, "
          f"game/wall {game / wall:.2f}")
    key = (args.suite, args.agent, str(args.workers), str(args.repetitions),
           args.route_ids or "all")
    row = (f"| {' | '.join(key)} | {n} | {_hms(wall)} | {_hms(game)} | {game / wall:.2f} | "
           f"{scores['score_composed']:.1f} | {scores['score_route']:.1f} | "
           f"{scores['score_penalty']:.3f} | {time.strftime('%Y-%m-%d')} |")
    if not args.no_doc:
        _update_doc(key, row, "ib-eval " + shown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
