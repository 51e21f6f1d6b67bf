"""A PyTorch ``Dataset`` over an ``ib-collect`` directory, and its ``collate_fn``.

``InteractionNetDataset(root, config)[i]`` is one :class:`Item` already at the model's
resolution; :func:`collate` turns a list of items into the ``(InteractionNetInput,
InteractionNetTargets)`` pair that :meth:`InteractionNet.forward` takes.

Per item (frames: ego, x forward, y right, m):

- images: BGR -> RGB in [0, 1], resized (area) to ``config.image_hw``; projections are
  the recorded cameras' (pinhole, CARLA mounting) rescaled to that size;
- image labels: semantic ids -> the five ERFNet classes (``ERFNET_LUT``, 255 = ignored),
  resized nearest;
- LiDAR: the points inside the model's x / y range; with ``lidar_sweeps`` > 1 the current
  sweep and the sweeps of the frames ``k * sweep_gap_s`` earlier in the same route, moved
  into the ego frame of now with the recorded ego poses and time-coded (:mod:`.sweeps`;
  none before the route's first frame);
- BEV: the stored 0.25 m PointPillars-region map resampled to the head grid: when the
  head cell is k stored cells (k integer, aligned), road is the k x k majority, lane line
  any, unavailable the majority of its own channel; otherwise the nearest stored cell;
- boxes: every recorded vehicle (moving, parked, cyclist) and pedestrian on the grid;
- futures: the first ``num_waypoints`` steps at ``waypoint_hz`` (the recorded rate must
  be a whole multiple); samples whose ego future is incomplete (the last seconds of a
  route) are left out unless ``require_full_future=False`` (then missing steps repeat the
  last known position); other vehicles are kept only with their whole future known (LAV:
  agents visible in all T + 1 frames);
- ``drop_light_stops``: the frames whose light label is not 0 (:func:`~.light.light_label`:
  a red or yellow light with its stop line 0 to 30 m ahead) are left out, so a planner
  trained on the rest never learns to stand for a light it cannot see; the telephoto
  classifier (the agent's ``light_checkpoint``) is then the only light stop.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset

from harness.collect.storage import ShardCache, read_hazards, read_index, read_manifest
from harness.sensors.semantic import ERFNET_LUT
from harness.sensors.specs import TELEPHOTO_ID

from .config import DetClass, InteractionNetConfig
from .light import light_label
from .navigation import behavior
from .painting import camera_from_ego, pinhole_intrinsics, projection_matrix, scale_projection
from .records import InteractionNetInput, InteractionNetTargets
from .sweeps import move_sweep, stack_sweeps

STORED_BEV = (-10.0, 70.0, -40.0, 40.0, 0.25)
"""x_min, x_max, y_min, y_max, cell (m) of the BEV the collector stores (POINTPILLARS_BEV)."""
_PEDESTRIAN = 1  # harness.world.state.ActorClass.PEDESTRIAN


def rig_cameras(specs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The RGB camera declarations of ``specs`` the model reads (declaration order): every
    RGB camera but the telephoto (``harness.sensors.specs.TELEPHOTO_ID``)."""
    return [s for s in specs if s["type"] == "sensor.camera.rgb" and s["id"] != TELEPHOTO_ID]


def camera_projections(specs: list[dict[str, Any]], image_hw: tuple[int, int]) -> torch.Tensor:
    """(N_cam, 3, 4) ego -> pixel projections of the RGB cameras in ``specs`` (declaration
    order; not the telephoto camera, which only the light classifier reads), for images
    resized to ``image_hw``."""
    mats = []
    h, w = image_hw
    for s in rig_cameras(specs):
        k = pinhole_intrinsics(int(s["width"]), int(s["height"]), float(s["fov"]))
        rt = camera_from_ego(float(s["x"]), float(s["y"]), float(s["z"]),
                             yaw_deg=float(s["yaw"]), pitch_deg=float(s.get("pitch", 0.0)))
        p = projection_matrix(k, rt)
        mats.append(scale_projection(p, w / int(s["width"]), h / int(s["height"])))
    return torch.stack(mats).float()


def resample_bev(bev: np.ndarray, config: InteractionNetConfig) -> np.ndarray:
    """(3, H_s, W_s) bool stored BEV -> (3, H_h, W_h) float32 {0, 1} on the head grid."""
    x0, x1, y0, y1, cell = STORED_BEV
    hh, wh = config.head_hw
    res = config.head_cell_m
    k = res / cell
    r0 = (x1 - config.x_range[1]) / cell
    c0 = (config.y_range[0] - y0) / cell
    aligned = (abs(k - round(k)) < 1e-6 and abs(r0 - round(r0)) < 1e-6
               and abs(c0 - round(c0)) < 1e-6 and r0 >= 0 and c0 >= 0
               and round(r0) + hh * round(k) <= bev.shape[1]
               and round(c0) + wh * round(k) <= bev.shape[2])
    if aligned:
        k, r0, c0 = round(k), round(r0), round(c0)
        win = bev[:, r0:r0 + hh * k, c0:c0 + wh * k].reshape(3, hh, k, wh, k)
        road = win[0].mean(axis=(1, 3)) > 0.5
        lane = win[1].any(axis=(1, 3))
        unavailable = win[2].mean(axis=(1, 3)) > 0.5
        return np.stack([road, lane, unavailable]).astype(np.float32)
    rows = (x1 - (config.x_range[1] - (np.arange(hh) + 0.5) * res)) / cell
    cols = ((config.y_range[0] + (np.arange(wh) + 0.5) * res) - y0) / cell
    ri, ci = np.floor(rows).astype(int), np.floor(cols).astype(int)
    ok_r = (ri >= 0) & (ri < bev.shape[1])
    ok_c = (ci >= 0) & (ci < bev.shape[2])
    out = np.zeros((3, hh, wh), np.float32)
    out[2] = 1.0  # off the stored map: unavailable
    sub = bev[:, ri.clip(0, bev.shape[1] - 1)][:, :, ci.clip(0, bev.shape[2] - 1)]
    mask = ok_r[:, None] & ok_c[None, :]
    out[:, mask] = sub[:, mask]
    return out


@dataclass
class Item:
    """One training sample as tensors (shapes per sample, see :mod:`.records`)."""

    images: torch.Tensor  # (N_cam, 3, H, W)
    image_seg: torch.Tensor  # (N_cam, H, W) long
    points: torch.Tensor  # (P, 4)
    command: int
    target_point: torch.Tensor  # (2,)
    speed: float
    boxes: torch.Tensor  # (M, 5)
    box_classes: torch.Tensor  # (M,) long
    bev_seg: torch.Tensor  # (3, H_h, W_h)
    ego_future: torch.Tensor  # (T, 2)
    agent_pose: torch.Tensor  # (A, 3)
    agent_future: torch.Tensor  # (A, T, 2)
    agent_size: torch.Tensor  # (A, 2)
    stop: float


class InteractionNetDataset(Dataset):
    """Frames of an ``ib-collect`` directory, ready for :class:`InteractionNet`.

    Args:
        root: the collection directory.
        config: the model config (resolutions, ranges, T and rate).
        routes: only these route ids (None: all complete routes).
        require_full_future: leave out frames whose ego future is shorter than T.
        drop_light_stops: leave out the frames of :func:`light_stop_frames`; ``dropped``
            counts them.

    Raises:
        harness.collect.storage.StorageError: not a readable collection.
        ValueError: the recorded rate / horizon cannot give T steps at ``waypoint_hz``.
    """

    def __init__(self, root: str | Path, config: InteractionNetConfig,
                 routes: list[str] | None = None, require_full_future: bool = True,
                 drop_light_stops: bool = False) -> None:
        self.root, self.config = Path(root), config
        self.manifest = read_manifest(self.root)
        fps = float(self.manifest["frames_per_second"])
        horizon = int(self.manifest["horizon"])
        stride = fps / config.waypoint_hz
        if abs(stride - round(stride)) > 1e-6 or round(stride) < 1:
            raise ValueError(f"{root}: recorded at {fps:g} Hz, which is not a multiple of the "
                             f"model's waypoint rate {config.waypoint_hz:g} Hz")
        self.stride = round(stride)
        self.need = config.num_waypoints * self.stride
        if horizon < self.need:
            raise ValueError(f"{root}: recorded futures have {horizon} steps at {fps:g} Hz, "
                             f"the model needs {config.num_waypoints} at "
                             f"{config.waypoint_hz:g} Hz; re-collect with --horizon {self.need}")
        every = read_index(self.root)
        index = every
        if routes is not None:
            index = index[index["route"].isin([str(r) for r in routes])]
        if require_full_future:
            index = index[index["future_steps"] >= self.need]
        self.dropped = 0
        if drop_light_stops:
            stops = light_stop_frames(self.root, index)
            self.dropped = int(stops.sum())
            index = index[~stops]
        self.index = index.reset_index(drop=True)
        gap = config.sweep_gap_s * fps
        if config.lidar_sweeps > 1 and (abs(gap - round(gap)) > 1e-6 or round(gap) < 1):
            raise ValueError(f"{root}: recorded at {fps:g} Hz, so LiDAR slices "
                             f"{config.sweep_gap_s:g} s apart are not whole frames apart")
        self.sweep_frames = round(gap) if config.lidar_sweeps > 1 else 0
        # every frame's shard, not only the kept ones': a kept sample's past frames may be
        # left out of ``index`` (another route subset, no full future)
        self.shard_of = {} if config.lidar_sweeps == 1 else {
            (str(r), int(i)): str(sh)
            for r, i, sh in zip(every["route"], every["index"], every["shard"])}
        rgb = [s["id"] for s in self.manifest["sensors"] if s["type"] == "sensor.camera.rgb"]
        self.rgb_index = [rgb.index(s["id"]) for s in rig_cameras(self.manifest["sensors"])]
        self.projections = camera_projections(self.manifest["sensors"], config.image_hw)
        if self.projections.shape[0] != config.num_cameras:
            raise ValueError(f"{root}: {self.projections.shape[0]} RGB cameras recorded, the "
                             f"model has {config.num_cameras}")
        self.cache: ShardCache | None = None

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> Item:
        row = self.index.iloc[i]
        f = self._shards().read(row["shard"], str(row["route"]), int(row["index"]))
        return self._item(f)

    def _shards(self) -> ShardCache:
        if self.cache is None:  # one per process (DataLoader workers fork)
            self.cache = ShardCache(self.root)
        return self.cache

    def _item(self, f) -> Item:
        cfg = self.config
        h, w = cfg.image_hw
        imgs = [cv2.resize(f.rgb[k], (w, h), interpolation=cv2.INTER_AREA)[..., ::-1]
                for k in self.rgb_index]
        images = torch.from_numpy(np.stack(imgs).transpose(0, 3, 1, 2).copy()).float() / 255.0
        segs = [cv2.resize(ERFNET_LUT[s], (w, h), interpolation=cv2.INTER_NEAREST)
                for s in f.semantic]
        (x0, x1), (y0, y1) = cfg.x_range, cfg.y_range
        p = stack_sweeps([f.lidar] + self._past_sweeps(f), cfg.lidar_raw_dim)
        p = p[(p[:, 0] >= x0) & (p[:, 0] < x1) & (p[:, 1] >= y0) & (p[:, 1] < y1)]
        on_grid = ((f.box[:, 0] >= x0) & (f.box[:, 0] < x1) & (f.box[:, 1] >= y0)
                   & (f.box[:, 1] < y1))
        box_cls = np.where(f.box_cls == _PEDESTRIAN, int(DetClass.PEDESTRIAN),
                           int(DetClass.VEHICLE))
        sel = np.arange(self.stride - 1, self.need, self.stride)  # steps at waypoint_hz
        ego = _pad_future(f.ego_future[sel], f.ego_future_valid[sel])
        full = f.agent_future_valid[:, sel].all(axis=1) if len(sel) else np.zeros(0, bool)
        pose = f.agent_pose
        keep = full & (pose[:, 0] >= x0) & (pose[:, 0] < x1) & (pose[:, 1] >= y0) & (
            pose[:, 1] < y1)
        size = np.tile(np.array([[4.5, 2.0]], np.float32), (len(pose), 1))
        pos = {int(b): k for k, b in enumerate(f.box_id)}
        for k, aid in enumerate(f.agent_id):
            if int(aid) in pos:
                size[k] = f.box[pos[int(aid)], 3:5]
        return Item(
            images=images,
            image_seg=torch.from_numpy(np.stack(segs).astype(np.int64)),
            points=torch.from_numpy(np.ascontiguousarray(p, dtype=np.float32)),
            command=int(behavior(f.command)),
            target_point=torch.from_numpy(np.asarray(f.target_point, np.float32)),
            speed=float(f.speed),
            boxes=torch.from_numpy(f.box[on_grid].astype(np.float32)),
            box_classes=torch.from_numpy(box_cls[on_grid].astype(np.int64)),
            bev_seg=torch.from_numpy(resample_bev(f.bev, cfg)),
            ego_future=torch.from_numpy(ego),
            agent_pose=torch.from_numpy(pose[keep].astype(np.float32)),
            agent_future=torch.from_numpy(f.agent_future[keep][:, sel].astype(np.float32)),
            agent_size=torch.from_numpy(size[keep]),
            stop=float(f.stop),
        )

    def _past_sweeps(self, f) -> list[np.ndarray | None]:
        """Slices 1..lidar_sweeps-1 of frame ``f``: the LiDAR of the frames ``k *
        sweep_frames`` earlier in its route, in the ego frame of ``f`` (None: no such frame)."""
        out: list[np.ndarray | None] = []
        for k in range(1, self.config.lidar_sweeps):
            key = (str(f.route), int(f.index) - k * self.sweep_frames)
            shard = self.shard_of.get(key)
            if shard is None:
                out.append(None)
                continue
            m = self._shards().members(shard, key[1], only=("lidar", "ego_pose"))
            then = np.ascontiguousarray(m["lidar"].T, dtype=np.float32)
            out.append(move_sweep(then, m["ego_pose"], f.ego_pose))
        return out


def light_stop_frames(root: Path, index) -> np.ndarray:
    """(len(index),) bool: the frames of ``index`` (rows of the collection's index) whose
    recorded hazard has a light label other than 0: a red or yellow light with its stop
    line 0 to 30 m ahead, where the expert slows or stands for it."""
    return np.array([light_label(*h) != 0.0 for h in read_hazards(root, index)], bool)


def _pad_future(xy: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(T, 2) with invalid steps replaced by the last valid position (the origin if none)."""
    out = np.array(xy, np.float32)
    last = np.zeros(2, np.float32)
    for t in range(out.shape[0]):
        if valid[t]:
            last = out[t]
        else:
            out[t] = last
    return out


def _pad(tensors: list[torch.Tensor], fill: float = 0.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Stack (n_i, ...) tensors into (B, max n, ...) and a (B, max n) validity mask."""
    n = max((t.shape[0] for t in tensors), default=0)
    tail = tensors[0].shape[1:]
    out = tensors[0].new_full((len(tensors), n, *tail), fill)
    valid = torch.zeros(len(tensors), n, dtype=torch.bool)
    for i, t in enumerate(tensors):
        out[i, : t.shape[0]] = t
        valid[i, : t.shape[0]] = True
    return out, valid


def collate(items: list[Item], projections: torch.Tensor
            ) -> tuple[InteractionNetInput, InteractionNetTargets]:
    """Batch items (``projections`` (N_cam, 3, 4) are the dataset's)."""
    b = len(items)
    boxes, box_valid = _pad([it.boxes for it in items])
    classes, _ = _pad([it.box_classes for it in items])
    pose, agent_valid = _pad([it.agent_pose for it in items])
    future, _ = _pad([it.agent_future for it in items])
    size, _ = _pad([it.agent_size for it in items])
    batch = InteractionNetInput(
        images=torch.stack([it.images for it in items]),
        points=torch.cat([it.points for it in items]),
        point_batch=torch.cat([torch.full((it.points.shape[0],), i, dtype=torch.long)
                               for i, it in enumerate(items)]),
        projections=projections.unsqueeze(0).expand(b, -1, -1, -1).clone(),
        command=torch.tensor([it.command for it in items], dtype=torch.long),
        target_point=torch.stack([it.target_point for it in items]),
        speed=torch.tensor([it.speed for it in items], dtype=torch.float32),
    )
    targets = InteractionNetTargets(
        boxes=boxes, box_classes=classes.long(), box_valid=box_valid,
        bev_seg=torch.stack([it.bev_seg for it in items]),
        ego_future=torch.stack([it.ego_future for it in items]),
        agent_pose=pose, agent_future=future, agent_valid=agent_valid,
        image_seg=torch.stack([it.image_seg for it in items]),
        stop=torch.tensor([it.stop for it in items], dtype=torch.float32),
        agent_size=size,
    )
    return batch, targets


class Collate:
    """A picklable ``collate_fn`` bound to a dataset's projections (DataLoader workers)."""

    def __init__(self, projections: torch.Tensor) -> None:
        self.projections = projections

    def __call__(self, items: list[Item]) -> tuple[InteractionNetInput, InteractionNetTargets]:
        return collate(items, self.projections)


def collate_fn(dataset: InteractionNetDataset) -> Collate:
    """The ``collate_fn`` for a ``DataLoader`` over ``dataset``."""
    return Collate(dataset.projections)


def route_split(routes: list[str], val_fraction: float) -> tuple[list[str], list[str]]:
    """Split route ids into (train, val): every ``round(1 / val_fraction)``-th route (in
    sorted order) goes to val; no val when ``val_fraction`` is 0 or there are fewer routes
    than that (a val set of one short route out of a few would take a large share)."""
    ids = sorted(set(routes))
    if val_fraction <= 0:
        return ids, []
    every = max(2, round(1 / val_fraction))
    val = ids[every - 1::every]
    return [r for r in ids if r not in val], val


__all__ = ["STORED_BEV", "Collate", "InteractionNetDataset", "Item", "camera_projections",
           "collate", "collate_fn", "resample_bev", "route_split"]
