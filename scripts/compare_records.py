"""Whether two run directories hold the same records, field by field, but the wall times.

    .venv/bin/python scripts/compare_records.py RUN_A RUN_B

Reads each ``results.json`` (``metrics.io.read_run``) and pairs the records on (route id,
repetition). Two records are the same when every field is equal to the last bit except the
wall-clock ones (``duration_system_s``, ``extras["wall_*"]``) and the kernel fingerprint
(``extras["kernels"]``, which says where a record was driven, not what it is).
Prints how many pairs are the same and, for each other pair, the fields that differ and
both route completions. Exit code 0 when every pair is the same, 1 when one differs, 2 when a
directory cannot be read. This is the check behind docs/results.md, "Determinism".
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def comparable(record) -> dict:
    """The record's fields as a dict, without the wall times and the kernel fingerprint
    (``RouteResult.reproducible_part``)."""
    out = dataclasses.asdict(record.reproducible_part())
    out.pop("duration_system_s")
    return out


def compare(a: dict, b: dict) -> tuple[list[tuple[str, int]], dict[tuple[str, int], list[str]]]:
    """(shared keys, key -> the differing fields of each pair that differs)."""
    keys = sorted(set(a) & set(b))
    diff = {}
    for k in keys:
        fields = [f for f in a[k] if a[k][f] != b[k][f]]
        if fields:
            diff[k] = fields
    return keys, diff


def main(argv: list[str] | None = None) -> int:
    """Print the comparison of the two run directories' records."""
    from metrics.io import read_run

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("compare_records: pass two run directories (RUN_A RUN_B)", file=sys.stderr)
        return 2
    runs = []
    for d in args:
        try:
            results, _ = read_run(Path(d))
        except (OSError, ValueError) as e:
            print(f"compare_records: {e}", file=sys.stderr)
            return 2
        runs.append({(r.route_id, r.repetition): comparable(r) for r in results})
    keys, diff = compare(*runs)
    print(f"{len(keys)} records in common, {len(keys) - len(diff)} the same "
          f"({len(runs[0])} in {args[0]}, {len(runs[1])} in {args[1]})")
    for (rid, rep), fields in diff.items():
        rc = [runs[i][(rid, rep)]["route_completion"] for i in (0, 1)]
        print(f"  route {rid} rep {rep}: {', '.join(fields)} differ (RC {rc[0]:.2f} "
              f"against {rc[1]:.2f})")
    return 1 if diff else 0


if __name__ == "__main__":
    raise SystemExit(main())
