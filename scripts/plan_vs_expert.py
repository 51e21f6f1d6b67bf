"""Open-loop check of InteractionNet's plan against the expert's recorded future.

    .venv/bin/python scripts/plan_vs_expert.py --data data/l6-head \
        --checkpoint agents/interactionnet/checkpoints/cpu.pt [PT ...] [--every 4] [--by-town]

On every ``--every``-th frame of an ``ib-collect`` directory, each checkpoint's model runs
as the agent runs it (the agent's detection floors, no BEV map), and its plan for the
recorded command is set against the expert's recorded future (5 s). The frames are the
expert's, so the ego stands where the expert stood: this isolates what the model plans
from where closed-loop driving takes it. Two tables per checkpoint, in the ego frame (x
ahead, y right, m):

**Curves** (frames whose expert path is at least ``--min-path-m`` long; a standing or
creeping expert has no direction to measure against):

- ``turn``: the expert's heading change over its future path (degrees, left positive);
  a frame is ``left`` / ``right`` when ``|turn| > --turn-deg``, else ``straight``;
- ``plan turn``: the same for the plan;
- ``off@1`` / ``off@T``: the plan's first / last waypoint's signed distance from the
  expert's path (m, right of the path positive; the path's last segment is extended, so a
  plan longer than the expert's path is still measured).

**Car ahead** (every frame): the nearest recorded vehicle whose centre lies in the corridor
``0 < x < --lead-range-m``, ``|y| < --corridor-m`` is the lead. It ``stands`` when its
recorded 5 s future moves it less than ``--standing-m``; frames are grouped by that and by
its distance now (bins of ``--bin-m``). Per group: the expert's and the plan's path length
over the 5 s (m) and how many plans end past the lead's rear where the lead is at the end of
its recorded future (``x`` of its centre then, minus half its length): a plan that would
drive into it, which the collision check then has to stop. Neighbouring frames are 0.25 s
apart and not independent, so the standard errors are smaller than the data warrant.

**Hazard ahead** (every frame): the frames grouped by the recorded light or stop sign ahead
and whether the expert stood (:func:`agents.interactionnet.light_train.hazard_group`, as
``scripts/stop_head_audit.py`` groups them); per group the expert's and the plan's path
length and the share of plans that stand (path under ``--standing-m``). A planner that
learned to stand where the expert stood for a light it cannot see stands at green lights
and with no hazard too.

**Twins** (``--frames twins``: the shifted twins of an ``ib-collect --augment`` directory,
whose recorded future rejoins the expert's path over ``recover_m``): ``shift``, the expert's
recorded position seen from the twin (m, right positive: a twin shifted left has its path
to the right), and ``back``, the share of the shift the plan's last waypoint takes back,
``1 + off@T / shift`` (0: the plan runs parallel to the path, 1: it ends on the path).
Grouped by the side the twin was shifted to. Without ``--frames`` only recorded frames are
used.

Mean ± standard error per group (and per town with ``--by-town``). A last line gives the
plan's displacement errors against the expert's future over every frame: ADE (mean over the
T waypoints of the distance to the expert's position at the same step) and FDE (last step),
m: the open-loop counterpart of the closed-loop ADE/FDE of ``routes.csv``.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

GROUPS = ("left", "straight", "right")


def heading_change_deg(path: np.ndarray, tail_m: float = 3.0) -> float:
    """Heading change (degrees, left positive) from the ego's heading (+x) to the direction
    of the last ``tail_m`` m of ``path`` ((T, 2) ego frame, x ahead, y right; the origin is
    where it starts)."""
    pts = np.concatenate([np.zeros((1, 2)), np.asarray(path, float)])
    end = pts[-1]
    back = np.linalg.norm(pts - end, axis=1)
    far = np.nonzero(back >= tail_m)[0]
    start = pts[far[-1]] if len(far) else pts[0]
    d = end - start
    return float(np.degrees(np.arctan2(-d[1], d[0])))  # y right: a left turn has d_y < 0


def path_length(path: np.ndarray) -> float:
    """Length (m) of the polyline origin -> ``path`` ((T, 2))."""
    pts = np.concatenate([np.zeros((1, 2)), np.asarray(path, float)])
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def signed_offsets(points: np.ndarray, path: np.ndarray, extend_m: float = 1000.0
                   ) -> np.ndarray:
    """Signed distance (m, right of travel positive) of each of ``points`` ((K, 2)) from the
    polyline origin -> ``path`` ((T, 2)), all in the ego frame (x ahead, y right). The last
    segment is extended ``extend_m`` beyond its end, and the first as far before the origin."""
    from agents.route_geometry import RouteGeometry

    pts = np.concatenate([np.zeros((1, 2)), np.asarray(path, float)])
    moved = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-3
    if not moved.any():
        raise ValueError("the path has no length")
    pts = pts[np.concatenate([[True], moved])]  # no repeated points
    first, last = pts[1] - pts[0], pts[-1] - pts[-2]
    line = np.concatenate([pts[:1] - extend_m * first / np.linalg.norm(first), pts,
                           pts[-1:] + extend_m * last / np.linalg.norm(last)])
    n = len(line)
    geo = RouteGeometry.from_dense(SimpleNamespace(points=line, yaw=np.zeros(n),
                                                   commands=np.zeros(n, int)))
    # project's "left > 0" holds in a right-handed frame; the ego frame (x ahead, y right)
    # is its mirror image, so here the same sign is right of travel
    return geo.project(np.asarray(points, float), 0, n - 1)[1]


def group_of(turn_deg: float, threshold: float) -> str:
    """``left``, ``straight`` or ``right`` for a heading change in degrees (left > 0)."""
    if turn_deg > threshold:
        return "left"
    if turn_deg < -threshold:
        return "right"
    return "straight"


def lead_of(pose: np.ndarray, future: np.ndarray, size: np.ndarray, corridor_m: float,
            range_m: float, standing_m: float) -> tuple[float, float, bool] | None:
    """(centre x now, rear x at the last future step, stands) of the nearest vehicle ahead
    in the corridor, or None.

    ``pose`` (A, 3) x, y, yaw; ``future`` (A, T, 2); ``size`` (A, 2) length, width: the
    recorded vehicles in the ego frame (m)."""
    pose = np.asarray(pose, float).reshape(-1, 3)
    ahead = (pose[:, 0] > 0) & (pose[:, 0] < range_m) & (np.abs(pose[:, 1]) < corridor_m)
    if not ahead.any():
        return None
    k = int(np.flatnonzero(ahead)[np.argmin(pose[ahead, 0])])
    end = np.asarray(future[k], float)[-1]
    moved = float(np.linalg.norm(end - pose[k, :2]))
    return float(pose[k, 0]), float(end[0] - size[k][0] / 2), moved < standing_m


def lead_group(lead: tuple[float, float, bool] | None, bin_m: float) -> str:
    """``none``, ``moving`` or ``stands A-B m`` (bins of ``bin_m`` over the centre's x)."""
    if lead is None:
        return "none"
    if not lead[2]:
        return "moving"
    lo = int(lead[0] // bin_m * bin_m)
    return f"stands {lo}-{lo + int(bin_m)} m"


def _towns(manifest: dict) -> dict[str, str]:
    """Route id -> town for the collection's suite (empty if it is not a shipped suite)."""
    from routes import list_suites, load_suite

    suite = manifest.get("suite")
    if suite not in list_suites():
        return {}
    return {r.route_id: r.town for r in load_suite(suite).routes}


def _mean_se(values: list[float]) -> str:
    v = np.asarray(values, float)
    if len(v) == 0:
        return "-"
    se = v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else 0.0
    return f"{v.mean():+.2f} ± {se:.2f}"


def _order(keys) -> list[str]:
    known = GROUPS + ("none", "moving")
    return [g for g in known if g in keys] + sorted(
        (k for k in keys if k not in known), key=lambda k: int(k.split()[1].split("-")[0]))


def table(rows: list[dict], key: str) -> list[str]:
    """The curves table: per value of ``key``, frames and the means of the measures."""
    out = [f"{key:<9} frames  expert turn deg  plan turn deg    off@1 m         off@T m"]
    by: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by[r[key]].append(r)
    for g in _order(by):
        rs = by[g]
        out.append(f"{g:<9} {len(rs):>6}  {_mean_se([r['turn'] for r in rs]):>15}  "
                   f"{_mean_se([r['plan_turn'] for r in rs]):>13}  "
                   f"{_mean_se([r['off1'] for r in rs]):>13}  "
                   f"{_mean_se([r['offT'] for r in rs]):>14}")
    return out


def lead_table(rows: list[dict]) -> list[str]:
    """The car-ahead table: per lead group, path lengths and plans past the lead's rear."""
    out = ["lead              frames  expert path m    plan path m      plan past lead's rear"]
    by: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by[r["lead"]].append(r)
    for g in _order(by):
        rs = by[g]
        past = [r["past"] for r in rs if r["past"] is not None]
        share = f"{sum(past)} ({100 * sum(past) / len(past):.0f} %)" if past else "-"
        out.append(f"{g:<16} {len(rs):>7}  {_mean_se([r['expert_m'] for r in rs]):>13}  "
                   f"{_mean_se([r['plan_m'] for r in rs]):>13}    {share}")
    return out


def hazard_table(rows: list[dict], standing_m: float) -> list[str]:
    """The hazard table: per hazard group, path lengths and the share of standing plans."""
    out = ["hazard ahead, stop line, expert      frames  expert path m    plan path m"
           f"      plan under {standing_m:g} m"]
    by: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by[r["hazard"]].append(r)
    for g in sorted(by):
        rs = by[g]
        stands = sum(r["plan_m"] < standing_m for r in rs)
        out.append(f"{g:<35} {len(rs):>6}  {_mean_se([r['expert_m'] for r in rs]):>13}  "
                   f"{_mean_se([r['plan_m'] for r in rs]):>13}    "
                   f"{stands} ({100 * stands / len(rs):.0f} %)")
    return out


def twin_shifts(index) -> dict[int, float]:
    """Dataset row -> ``shift`` (see the module doc) for every twin row of ``index`` (a
    dataset's index: ``route``, ``index``, ``ego_x``, ``ego_y``, ``ego_yaw``)."""
    from harness.collect.augment import TWIN_INDEX_OFFSET
    from harness.collect.sample import world_to_ego_xy

    poses = {(str(r), int(i)): (x, y, a) for r, i, x, y, a in zip(
        index["route"], index["index"], index["ego_x"], index["ego_y"], index["ego_yaw"],
        strict=True)}
    out = {}
    for row, (r, i) in enumerate(zip(index["route"], index["index"], strict=True)):
        if int(i) < TWIN_INDEX_OFFSET:
            continue
        frame = poses.get((str(r), int(i) - TWIN_INDEX_OFFSET))
        if frame is not None:
            twin = np.array(poses[(str(r), int(i))], float)
            out[row] = float(world_to_ego_xy(np.array([frame[:2]], float), twin)[0, 1])
    return out


def twin_table(rows: list[dict]) -> list[str]:
    """The twins table: per side shifted to, frames, |shift|, off@T and the share taken back."""
    out = ["shifted   frames  |shift| m       off@T m         taken back"]
    by: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        if "back" in r:
            by["left" if r["shift"] > 0 else "right"].append(r)
    for g in ("left", "right"):
        rs = by.get(g, [])
        if rs:
            out.append(f"{g:<9} {len(rs):>6}  {_mean_se([abs(r['shift']) for r in rs]):>13}  "
                       f"{_mean_se([r['offT'] for r in rs]):>13}  "
                       f"{_mean_se([r['back'] for r in rs]):>13}")
    return out


def measure(model, ds, frames, args, towns: dict[str, str],
            shifts: dict[int, float] | None = None) -> list[dict]:
    """One row per frame: route, town, the car-ahead measures and, where the expert's path
    is long enough, the curve measures (see the module doc); for twins (``shifts``: dataset
    row -> shift) also ``shift`` and ``back``."""
    from agents.interactionnet.dataset import collate
    from agents.interactionnet.light_train import hazard_group
    from harness.collect.storage import read_hazards

    rows = []
    hazards = read_hazards(ds.root, ds.index.iloc[list(frames)])
    with torch.no_grad():
        for i, h in zip(frames, hazards, strict=True):
            batch, targets = collate([ds[i]], ds.projections)
            out, _ = model(batch, run_bev_seg=False)
            plan = out.jpp.ego_plan[0].numpy().astype(float)  # (T, 2)
            expert = targets.ego_future[0].numpy().astype(float)  # (T, 2)
            valid = targets.agent_valid[0].numpy()
            lead = lead_of(targets.agent_pose[0].numpy()[valid],
                           targets.agent_future[0].numpy()[valid],
                           targets.agent_size[0].numpy()[valid],
                           args.corridor_m, args.lead_range_m, args.standing_m)
            route = str(ds.index.iloc[i]["route"])
            err = np.linalg.norm(plan - expert, axis=1)  # (T,) m
            row = {"route": route, "town": towns.get(route, "?"), "ade": float(err.mean()),
                   "fde": float(err[-1]),
                   "lead": lead_group(lead, args.bin_m), "expert_m": path_length(expert),
                   "hazard": hazard_group(*h, float(ds.index.iloc[i]["speed"])),
                   "plan_m": path_length(plan),
                   "past": None if lead is None else bool(plan[-1, 0] > lead[1])}
            if row["expert_m"] >= args.min_path_m:
                off = signed_offsets(plan, expert)
                turn = heading_change_deg(expert)
                row.update(group=group_of(turn, args.turn_deg), turn=turn,
                           plan_turn=heading_change_deg(plan), off1=float(off[0]),
                           offT=float(off[-1]))
                shift = (shifts or {}).get(i)
                if shift is not None and abs(shift) > 1e-6:
                    row.update(shift=shift, back=1.0 + row["offT"] / shift)
            rows.append(row)
    return rows


def report(rows: list[dict], header: str, standing_m: float = 1.0) -> list[str]:
    """The tables for ``rows`` (and the twins table if they are twins)."""
    curves = [r for r in rows if "group" in r]
    twins = ["twins:", *twin_table(rows)] if any("back" in r for r in rows) else []
    return [header, "curves:", *table(curves, "group"), "car ahead:", *lead_table(rows),
            "hazard ahead:", *hazard_table(rows, standing_m), *twins,
            f"plan against the expert over {len(rows)} frames: ADE "
            f"{_mean_se([r['ade'] for r in rows])} m, FDE {_mean_se([r['fde'] for r in rows])} m"]


def main(argv: list[str] | None = None) -> int:
    """Run every checkpoint over the same frames and print the tables."""
    from agents.interactionnet.agent import DEFAULT_DET_MIN_SCORE
    from agents.interactionnet.checkpoint import load_model
    from agents.interactionnet.dataset import InteractionNetDataset
    from agents.interactionnet.model import InteractionNet

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--checkpoint", nargs="+",
                   default=[str(ROOT / "agents/interactionnet/checkpoints/cpu.pt")])
    p.add_argument("--every", type=int, default=4)
    p.add_argument("--min-path-m", type=float, default=10.0)
    p.add_argument("--turn-deg", type=float, default=10.0)
    p.add_argument("--corridor-m", type=float, default=1.75)
    p.add_argument("--lead-range-m", type=float, default=60.0)
    p.add_argument("--standing-m", type=float, default=1.0)
    p.add_argument("--bin-m", type=float, default=15.0)
    p.add_argument("--by-town", action="store_true", help="also the tables per town")
    p.add_argument("--frames", choices=("recorded", "twins"), default="recorded",
                   help="the recorded frames (default) or the shifted twins (ib-collect "
                        "--augment)")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    for pt in args.checkpoint:
        model, _ = load_model(pt, InteractionNet)
        model.config = replace(model.config, det_min_score=DEFAULT_DET_MIN_SCORE)
        ds = InteractionNetDataset(args.data, model.config, require_full_future=True)
        shifts = twin_shifts(ds.index)
        pick = [i for i in range(len(ds)) if (i in shifts) == (args.frames == "twins")]
        frames = pick[::args.every]
        rows = measure(model, ds, frames, args, _towns(ds.manifest), shifts)
        n_curves = sum("group" in r for r in rows)
        print("\n".join(report(rows, (
            f"{pt}: {len(rows)} {args.frames} frames of {args.data} (1 in {args.every} of "
            f"those with a full future); curves: the {n_curves} with an expert path >= "
            f"{args.min_path_m:g} m, by expert turn > {args.turn_deg:g} deg"), args.standing_m)))
        if args.by_town:
            for town in sorted({r["town"] for r in rows}):
                print("\n".join(report([r for r in rows if r["town"] == town], f"-- {town}",
                                       args.standing_m)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
