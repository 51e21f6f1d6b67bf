"""Compact sharded storage of collected frames, with an index and a manifest.

Layout of a collection directory::

    DIR/manifest.json                 suite, settings, code version, per-route status, counts
    DIR/index.csv                     one row per frame of every complete route
    DIR/routes/<route>/shard_00000.npz  up to ``frames_per_shard`` frames each
    DIR/routes/<route>/index.csv      that route's rows (the top index is their union)

A shard is a ``.npz`` (a zip, read by ``np.load``) with one member per frame and field,
named ``<index:05d>.<field>``, so a loader reads one frame without touching the others:

- ``rgb<k>``: JPEG bytes (cv2, quality ``jpeg_quality``); ``sem<k>``: PNG of the semantic
  ids (lossless); ``bev``: PNG of the three BEV channels packed as bits 0..2 (lossless);
  these are stored without zip compression (they are compressed already);
- ``lidar``: (4, N) float16 (x, y, z, intensity rows), points kept only inside
  :data:`LIDAR_KEEP` (|x|, |y| <= 70 m, so the float16 step is at most 1/32 m; intensity
  in [0, 1] to 1/2048), deflated: row-major rows of one coordinate compress to about a
  third, where interleaved points compress to a half;
- the rest at their own dtype (see :class:`~harness.collect.sample.FrameSample`); futures
  stay float32 (ego-frame positions up to ~100 m).

A route is written into ``routes/.<route>.partial/`` and renamed to ``routes/<route>/``
when it is complete, so a crash never leaves a half route that looks finished; the
manifest is rewritten atomically (temp file + rename).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pandas as pd

from harness.collect.sample import FrameSample

FORMAT_VERSION = 1
"""Version of this layout, in the manifest."""

LIDAR_KEEP = ((-10.0, 70.0), (-40.0, 40.0), (-3.0, 8.0))
"""x, y, z ranges (ego frame, m) of the stored LiDAR points: the paper's BEV extent."""

INDEX_COLUMNS = (
    "route", "index", "shard", "t", "sim_frame", "command", "speed", "stop", "future_steps",
    "n_points", "n_boxes", "n_agents", "ego_x", "ego_y", "ego_yaw",
)
"""Columns of ``index.csv``."""

HAZARD_FIELDS = ("hazard_kind", "hazard_state", "hazard_distance")
"""The members that record the governing light or stop sign ahead (see :class:`FrameSample`)."""
_SCALARS = ("t", "sim_frame", "speed", "command", "stop", *HAZARD_FIELDS)
_ARRAYS = ("gnss", "imu", "target_point", "box", "box_cls", "box_id", "ego_future",
           "ego_future_valid", "agent_id", "agent_pose", "agent_future", "agent_future_valid",
           "ego_pose")


class StorageError(ValueError):
    """A collection directory or shard that cannot be read (one-line message)."""


def safe_name(route_id: str) -> str:
    """A file-system-safe directory name for a route id."""
    name = re.sub(r"[^A-Za-z0-9._-]", "_", str(route_id))
    return name if name and not name.startswith(".") else f"r{name}"


def encode_jpeg(image: np.ndarray, quality: int) -> np.ndarray:
    """(H, W, 3) uint8 BGR -> JPEG bytes as a (L,) uint8 array."""
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return buf.reshape(-1)


def encode_png(image: np.ndarray) -> np.ndarray:
    """(H, W) or (H, W, 3) uint8 -> PNG bytes as a (L,) uint8 array."""
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(image))
    if not ok:
        raise ValueError("PNG encoding failed")
    return buf.reshape(-1)


def decode_image(buf: np.ndarray, color: bool) -> np.ndarray:
    """JPEG/PNG bytes -> (H, W, 3) BGR (``color``) or (H, W) uint8."""
    flag = cv2.IMREAD_COLOR if color else cv2.IMREAD_UNCHANGED
    image = cv2.imdecode(np.asarray(buf, dtype=np.uint8), flag)
    if image is None:
        raise StorageError("an image in the shard cannot be decoded (corrupt data)")
    return image


def pack_bev(bev: np.ndarray) -> np.ndarray:
    """(3, H, W) bool -> (H, W) uint8 with channel c in bit c."""
    b = np.asarray(bev, dtype=bool)
    return (b[0] * 1 + b[1] * 2 + b[2] * 4).astype(np.uint8)


def unpack_bev(packed: np.ndarray) -> np.ndarray:
    """Inverse of :func:`pack_bev`: (H, W) uint8 -> (3, H, W) bool."""
    return np.stack([(packed >> c) & 1 for c in range(3)]).astype(bool)


def crop_lidar(points: np.ndarray) -> np.ndarray:
    """Keep the points inside :data:`LIDAR_KEEP`; (N, 4) -> (N', 4) float16."""
    p = np.asarray(points, dtype=np.float32)
    keep = np.ones(p.shape[0], dtype=bool)
    for axis, (lo, hi) in enumerate(LIDAR_KEEP):
        keep &= (p[:, axis] >= lo) & (p[:, axis] <= hi)
    return p[keep].astype(np.float16)


def encode_frame(sample: FrameSample, jpeg_quality: int) -> dict[str, np.ndarray]:
    """The shard members of one frame (without the ``<index>.`` prefix)."""
    out: dict[str, np.ndarray] = {}
    for k, img in enumerate(sample.rgb):
        out[f"rgb{k}"] = encode_jpeg(img, jpeg_quality)
    for k, sem in enumerate(sample.semantic):
        out[f"sem{k}"] = encode_png(sem)
    out["bev"] = encode_png(pack_bev(sample.bev))
    out["lidar"] = np.ascontiguousarray(crop_lidar(sample.lidar).T)
    for name in _SCALARS:
        out[name] = np.asarray(getattr(sample, name))
    for name in _ARRAYS:
        out[name] = np.asarray(getattr(sample, name))
    return out


def decode_frame(members: dict[str, np.ndarray], route: str, index: int) -> FrameSample:
    """Rebuild a :class:`FrameSample` from its shard members."""
    n_rgb = sum(1 for k in members if k.startswith("rgb"))
    n_sem = sum(1 for k in members if k.startswith("sem"))
    scalars = {k: members[k][()] for k in _SCALARS}
    return FrameSample(
        route=route,
        index=index,
        t=float(scalars["t"]),
        sim_frame=int(scalars["sim_frame"]),
        rgb=tuple(decode_image(members[f"rgb{k}"], True) for k in range(n_rgb)),
        semantic=tuple(decode_image(members[f"sem{k}"], False) for k in range(n_sem)),
        lidar=np.ascontiguousarray(members["lidar"].T, dtype=np.float32),
        speed=float(scalars["speed"]),
        command=int(scalars["command"]),
        bev=unpack_bev(decode_image(members["bev"], False)),
        stop=bool(scalars["stop"]),
        hazard_kind=int(scalars["hazard_kind"]),
        hazard_state=int(scalars["hazard_state"]),
        hazard_distance=float(scalars["hazard_distance"]),
        **{k: members[k] for k in _ARRAYS},
    )


def index_row(sample: FrameSample, shard: str, n_points: int) -> dict[str, Any]:
    """The ``index.csv`` row of a frame (``shard`` relative to the collection root)."""
    return {
        "route": sample.route, "index": sample.index, "shard": shard, "t": sample.t,
        "sim_frame": sample.sim_frame, "command": sample.command, "speed": sample.speed,
        "stop": int(sample.stop), "future_steps": sample.future_steps, "n_points": n_points,
        "n_boxes": int(sample.box.shape[0]), "n_agents": int(sample.agent_id.shape[0]),
        "ego_x": float(sample.ego_pose[0]), "ego_y": float(sample.ego_pose[1]),
        "ego_yaw": float(sample.ego_pose[2]),
    }


@dataclass(frozen=True)
class RouteSummary:
    """What a finished :class:`RouteWriter` wrote: frame count, bytes, shard count."""

    route: str
    frames: int
    bytes: int
    shards: int


class RouteWriter:
    """Writes one route's frames into shards under ``root/routes/.<route>.partial``.

    Args:
        root: the collection directory.
        route: the route id.
        frames_per_shard: frames per ``.npz`` shard.
        jpeg_quality: JPEG quality of the RGB images (cv2, 0..100).
    """

    def __init__(self, root: Path, route: str, frames_per_shard: int = 64,
                 jpeg_quality: int = 90) -> None:
        if frames_per_shard < 1:
            raise ValueError(f"frames_per_shard must be >= 1, got {frames_per_shard}")
        self.root, self.route = Path(root), str(route)
        self.name = safe_name(route)
        self.partial = self.root / "routes" / f".{self.name}.partial"
        self.final = self.root / "routes" / self.name
        if self.partial.exists():
            shutil.rmtree(self.partial)
        self.partial.mkdir(parents=True)
        self.frames_per_shard, self.jpeg_quality = frames_per_shard, jpeg_quality
        self.pending: dict[str, np.ndarray] = {}
        self.pending_n = 0
        self.rows: list[dict[str, Any]] = []
        self.shards = 0

    def _shard_name(self) -> str:
        return f"shard_{self.shards:05d}.npz"

    def add(self, sample: FrameSample) -> None:
        """Queue one frame; a full shard is written to disk."""
        members = encode_frame(sample, self.jpeg_quality)
        prefix = f"{sample.index:05d}."
        self.pending.update({prefix + k: v for k, v in members.items()})
        shard = f"routes/{self.name}/{self._shard_name()}"
        self.rows.append(index_row(sample, shard, int(members["lidar"].shape[1])))
        self.pending_n += 1
        if self.pending_n >= self.frames_per_shard:
            self._flush()

    def _flush(self) -> None:
        if not self.pending_n:
            return
        write_npz(self.partial / self._shard_name(), self.pending)
        self.pending, self.pending_n = {}, 0
        self.shards += 1

    def close(self) -> RouteSummary:
        """Write the last shard and the route index; move the route into place."""
        self._flush()
        pd.DataFrame(self.rows, columns=list(INDEX_COLUMNS)).to_csv(
            self.partial / "index.csv", index=False)
        size = sum(f.stat().st_size for f in self.partial.iterdir())
        if self.final.exists():
            shutil.rmtree(self.final)
        os.replace(self.partial, self.final)
        return RouteSummary(self.route, len(self.rows), size, self.shards)

    def abort(self) -> None:
        """Remove everything this writer wrote."""
        shutil.rmtree(self.partial, ignore_errors=True)


_DEFLATED_FIELDS = ("lidar",)


def write_npz(path: Path, members: dict[str, np.ndarray]) -> None:
    """An ``np.load``-readable ``.npz``: members named ``*.lidar`` deflated, others stored."""
    with zipfile.ZipFile(path, "w") as zf:
        for name, array in members.items():
            deflate = name.rsplit(".", 1)[-1] in _DEFLATED_FIELDS
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED if deflate else zipfile.ZIP_STORED
            with zf.open(info, "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(array), allow_pickle=False)


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON to ``path`` through a temp file and a rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def read_manifest(root: Path) -> dict[str, Any]:
    """The manifest of a collection directory.

    Raises:
        StorageError: no manifest, or not valid JSON of this format.
    """
    path = Path(root) / "manifest.json"
    if not path.is_file():
        raise StorageError(f"{path} does not exist: is {root} a collection made by ib-collect?")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as e:
        raise StorageError(f"{path} is not valid JSON ({e}); re-run ib-collect") from None
    if not isinstance(data, dict) or data.get("format_version") != FORMAT_VERSION:
        raise StorageError(f"{path}: unknown format (want format_version {FORMAT_VERSION})")
    return data


def rebuild_index(root: Path, routes: list[str]) -> pd.DataFrame:
    """Concatenate the route indexes of ``routes`` (ids) into ``root/index.csv``."""
    root = Path(root)
    frames = [pd.read_csv(root / "routes" / safe_name(r) / "index.csv", dtype={"route": str})
              for r in routes]
    df = (pd.concat(frames, ignore_index=True) if frames
          else pd.DataFrame(columns=list(INDEX_COLUMNS)))
    tmp = root / ".index.csv.tmp"
    df.to_csv(tmp, index=False)
    os.replace(tmp, root / "index.csv")
    return df


def read_index(root: Path) -> pd.DataFrame:
    """The frame index of a collection.

    Raises:
        StorageError: the index is missing or lacks columns.
    """
    path = Path(root) / "index.csv"
    if not path.is_file():
        raise StorageError(f"{path} does not exist: the collection in {root} has no "
                           "complete route yet")
    try:
        df = pd.read_csv(path, dtype={"route": str, "shard": str})
    except (OSError, ValueError) as e:
        raise StorageError(f"{path} cannot be read ({e})") from None
    missing = set(INDEX_COLUMNS) - set(df.columns)
    if missing:
        raise StorageError(f"{path} lacks columns {sorted(missing)}")
    return df


class ShardCache:
    """Open shards, kept per process (a small LRU), to read single frames."""

    def __init__(self, root: Path, size: int = 8) -> None:
        self.root, self.size = Path(root), size
        self.open: dict[str, Any] = {}

    def members(self, shard: str, index: int,
                only: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        """The members of frame ``index`` in ``shard`` (a path relative to the root): all of
        them, or only those named in ``only`` (e.g. ``("lidar", "ego_pose")``)."""
        npz = self.open.pop(shard, None)
        if npz is None:
            try:
                npz = np.load(self.root / shard, allow_pickle=False)
            except (OSError, ValueError) as e:
                raise StorageError(f"shard {self.root / shard} cannot be read ({e}); "
                                   "re-collect that route") from None
            if len(self.open) >= self.size:
                oldest = next(iter(self.open))
                self.open.pop(oldest).close()
        self.open[shard] = npz  # most recent last
        prefix = f"{index:05d}."
        names = [n for n in npz.files if n.startswith(prefix)
                 and (only is None or n[len(prefix):] in only)]
        if not names:
            raise StorageError(f"shard {self.root / shard} has no frame {index}")
        try:
            return {n[len(prefix):]: npz[n] for n in names}
        except (OSError, ValueError, EOFError) as e:
            raise StorageError(f"shard {self.root / shard}: frame {index} is corrupt ({e})"
                               ) from None

    def read(self, shard: str, route: str, index: int) -> FrameSample:
        """The :class:`FrameSample` of frame ``index`` of ``route``."""
        return decode_frame(self.members(shard, index), route, index)

    def close(self) -> None:
        """Close every open shard."""
        for npz in self.open.values():
            npz.close()
        self.open = {}


def read_hazards(root: Path, index: pd.DataFrame) -> list[tuple[int, int, float]]:
    """``(hazard_kind, hazard_state, hazard_distance)`` of each row of ``index`` (rows of
    the collection's index at ``root``), read without the frames' images."""
    shards = ShardCache(Path(root))
    try:
        out = []
        for sh, i in zip(index["shard"], index["index"], strict=True):
            m = shards.members(str(sh), int(i), only=HAZARD_FIELDS)
            out.append((int(m["hazard_kind"]), int(m["hazard_state"]),
                        float(m["hazard_distance"])))
    finally:
        shards.close()
    return out
