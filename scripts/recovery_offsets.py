"""How far from the route the ego stands in the frames of ``ib-collect`` directories.

    .venv/bin/python scripts/recovery_offsets.py --data data/train-v2 data/recovery

For every recorded frame (``index.csv``: ``ego_x``, ``ego_y``, ``ego_yaw``), the ego's
signed lateral offset from its route (m, left of the direction of travel positive) and its
heading error against the route (degrees, left positive). Each frame is projected onto the
route near the previous frame's foot (``--window-m`` plus the distance moved either side
of it, the first frame onto the whole route), so a route that passes the same place twice
is not confused.

One table row per directory (and, where it holds twins, one for its recorded frames and
one for its twins): frames, the median and 90th / 99th percentiles of |offset| and
|heading error|, and the share of frames more than 0.5 m and 1 m off the route. A
perturbed collection (``ib-collect --recovery``) should show the ego off the lane centre in
a share of its frames that the expert alone never gives; so should one with shifted twins
(``ib-collect --augment``), each twin measured right after its frame. Lane changes of the route also
count as offsets (the route switches lanes before the ego does).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def route_offsets(geo, xy: np.ndarray, yaw: np.ndarray, window_m: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Signed lateral offsets (m, left > 0) and heading errors (rad, left > 0) of the
    poses ``xy`` (N, 2), ``yaw`` (N,) in time order, against a :class:`RouteGeometry`."""
    lateral = np.zeros(len(xy))
    heading = np.zeros(len(xy))
    last = len(geo.s) - 1
    s_prev = None
    for i, (p, a) in enumerate(zip(xy, yaw, strict=True)):
        if s_prev is None:
            lo, hi = 0, last
        else:
            # frames may be missing (not written): widen by the distance moved since
            w = window_m + float(np.hypot(*(p - xy[i - 1])))
            lo = int(np.searchsorted(geo.s, s_prev - w)) - 1
            hi = int(np.searchsorted(geo.s, s_prev + w)) + 1
        s, lat, _ = geo.project(p[None], lo, hi)
        s_prev = float(s[0])
        lateral[i] = lat[0]
        _, _, route_yaw = geo.pose_at(s)
        heading[i] = (a - route_yaw[0] + np.pi) % (2.0 * np.pi) - np.pi
    return lateral, heading


def summary(lateral: np.ndarray, heading: np.ndarray) -> dict[str, float]:
    """Percentiles of |offset| (m) and |heading error| (deg), shares beyond 0.5 and 1 m."""
    a, h = np.abs(lateral), np.degrees(np.abs(heading))
    if not len(a):
        return {"frames": 0}
    return {"frames": len(a), "off50": float(np.median(a)), "off90": float(np.quantile(a, .9)),
            "off99": float(np.quantile(a, .99)), "head50": float(np.median(h)),
            "head90": float(np.quantile(h, .9)), "head99": float(np.quantile(h, .99)),
            "over05": float((a > 0.5).mean()), "over1": float((a > 1.0).mean())}


def measure(data: Path, window_m: float) -> dict[str, dict[str, float]]:
    """:func:`summary` over every complete route of one collection directory: of all its
    frames (``all``), and where it holds twins, of the recorded frames and the twins."""
    import pandas as pd

    from agents.route_geometry import RouteGeometry
    from harness.collect.augment import TWIN_INDEX_OFFSET
    from harness.world.towns import get_town
    from routes import load_suite

    manifest = json.loads((data / "manifest.json").read_text())
    suite = {r.route_id: r for r in load_suite(manifest["suite"]).routes}
    index = pd.read_csv(data / "index.csv", dtype={"route": str})
    lats, heads, twin = [], [], []
    for route_id, rows in index.groupby("route", sort=False):
        spec = suite[route_id]
        geo = RouteGeometry.from_dense(get_town(spec.town).plan_route(spec.keypoints))
        # a shifted twin (index TWIN_INDEX_OFFSET + i) right after its frame i
        rows = rows.assign(_frame=rows["index"] % TWIN_INDEX_OFFSET).sort_values(
            ["_frame", "index"])
        lat, head = route_offsets(geo, rows[["ego_x", "ego_y"]].to_numpy(float),
                                  rows["ego_yaw"].to_numpy(float), window_m)
        lats.append(lat)
        heads.append(head)
        twin.append(rows["index"].to_numpy() >= TWIN_INDEX_OFFSET)
    if not lats:
        return {"all": summary(np.zeros(0), np.zeros(0))}
    lat, head, twin = np.concatenate(lats), np.concatenate(heads), np.concatenate(twin)
    out = {"all": summary(lat, head)}
    if twin.any():
        out.update(recorded=summary(lat[~twin], head[~twin]), twins=summary(lat[twin], head[twin]))
    return out


def table(results: dict[str, dict[str, float]]) -> list[str]:
    """The markdown table of :func:`measure`'s results, one row per directory."""
    lines = ["| data | frames | abs offset p50 / p90 / p99, m | abs heading p50 / p90 / p99, "
             "deg | > 0.5 m | > 1 m |", "|---|---|---|---|---|---|"]
    for name, r in results.items():
        if not r["frames"]:
            lines.append(f"| {name} | 0 | | | | |")
            continue
        lines.append(f"| {name} | {r['frames']} | {r['off50']:.2f} / {r['off90']:.2f} / "
                     f"{r['off99']:.2f} | {r['head50']:.1f} / {r['head90']:.1f} / "
                     f"{r['head99']:.1f} | {100 * r['over05']:.1f} % | "
                     f"{100 * r['over1']:.1f} % |")
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", nargs="+", required=True, metavar="DIR",
                   help="ib-collect directories")
    p.add_argument("--window-m", type=float, default=30.0,
                   help="route search window around the previous frame's foot, m")
    args = p.parse_args(argv)
    for d in args.data:
        if not (Path(d) / "index.csv").is_file() or not (Path(d) / "manifest.json").is_file():
            print(f"recovery_offsets: {d} is not an ib-collect directory (no index.csv or "
                  "manifest.json); pass the --out of an ib-collect run", file=sys.stderr)
            return 2
    results = {}
    for d in args.data:
        for kind, r in measure(Path(d), args.window_m).items():
            results[d if kind == "all" else f"{d} ({kind})"] = r
    print("\n".join(table(results)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
