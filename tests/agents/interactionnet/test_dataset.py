"""The Dataset over ib-collect shards: round trip, model-ready shapes, label geometry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from agents.interactionnet.config import Behavior, BevClass, DetClass, SegClass, with_sweeps
from agents.interactionnet.dataset import (
    InteractionNetDataset,
    collate_fn,
    resample_bev,
    route_split,
)
from agents.interactionnet.model import InteractionNet
from harness.collect.synthetic import write_random_collection
from harness.sensors.semantic import SemanticClass


def test_items_round_trip_a_collected_sample(tmp_path, tiny):
    frames = write_random_collection(tmp_path, (4,))
    ds = InteractionNetDataset(tmp_path, tiny)
    assert len(ds) == 3  # the last frame has no full future
    it = ds[1]
    f = frames[1]
    h, w = tiny.image_hw
    assert it.images.shape == (3, 3, h, w) and 0.0 <= it.images.min() and it.images.max() <= 1
    assert it.image_seg.shape == (3, h, w)
    assert it.command == int(Behavior.from_road_option(f.command))
    np.testing.assert_allclose(it.target_point.numpy(), f.target_point, rtol=1e-6)
    (x0, x1), (y0, y1) = tiny.x_range, tiny.y_range
    assert ((it.points[:, 0] >= x0) & (it.points[:, 0] < x1)).all()
    inside = (
        (f.lidar[:, 0] >= x0) & (f.lidar[:, 0] < x1) & (f.lidar[:, 1] >= y0) & (f.lidar[:, 1] < y1)
    )
    assert it.points.shape == (inside.sum(), 4)
    # Ego future: the first 8 of the 20 recorded 4 Hz steps.
    np.testing.assert_allclose(it.ego_future.numpy(), f.ego_future[:8])
    # Agents with a complete 8-step future inside the grid only (agent 0 loses its future
    # after step 10 of 20, so it is kept for T = 8).
    assert it.agent_future.shape[1:] == (8, 2)
    assert it.box_classes.tolist().count(int(DetClass.PEDESTRIAN)) <= 1
    assert it.bev_seg.shape == (3, *tiny.head_hw)


def test_collate_feeds_the_model(tmp_path, tiny):
    write_random_collection(tmp_path, (3, 3))
    ds = InteractionNetDataset(tmp_path, tiny)
    batch, targets = collate_fn(ds)([ds[i] for i in range(len(ds))])
    assert batch.images.shape[0] == 4 and batch.point_batch.max() == 3
    assert targets.agent_future.shape[:2] == targets.agent_valid.shape
    model = InteractionNet(tiny)
    out, losses = model(batch, targets)
    assert torch.isfinite(losses.total) and out.jpp.ego_plan.shape == (4, 8, 2)


def test_semantic_ids_become_erfnet_classes(tmp_path, tiny):
    frames = write_random_collection(tmp_path, (2,))
    sem = np.full_like(frames[0].semantic[0], int(SemanticClass.SKY))
    sem[:, : sem.shape[1] // 2] = int(SemanticClass.ROAD)
    f = dataclasses.replace(frames[0], semantic=(sem, sem, sem))
    it = InteractionNetDataset(tmp_path, tiny)._item(f)
    w = tiny.image_hw[1]
    assert (it.image_seg[:, :, : w // 2 - 1] == int(SegClass.ROAD)).all()
    assert (it.image_seg[:, :, w // 2 + 1 :] == 255).all()  # sky is ignored


def test_bev_resample_puts_a_stored_cell_at_its_head_cell(tiny):
    bev = np.zeros((3, 320, 320), bool)
    bev[2] = True
    # A road square at x in [10, 12) m, y in [-4, -2) m (stored rows (70-12)/.25 = 232..240).
    bev[0, 232:240, 144:152] = True
    bev[2, 232:240, 144:152] = False
    bev[1, 235, 147] = True  # one lane-line cell at x ~ 11.1, y ~ -3.1
    out = resample_bev(bev, tiny)  # tiny: 0.5 m cells, x_max 24, y_min -16
    rows, cols = np.nonzero(out[BevClass.ROAD])
    assert rows.min() == (24 - 12) / 0.5 and rows.max() == (24 - 10) / 0.5 - 1
    assert cols.min() == (-4 + 16) / 0.5 and cols.max() == (-2 + 16) / 0.5 - 1
    assert out[BevClass.LANE_LINE].sum() == 1
    np.testing.assert_array_equal(out[BevClass.UNAVAILABLE], 1 - out[BevClass.ROAD])


def test_wrong_rate_or_horizon_is_refused(tmp_path, tiny):
    write_random_collection(tmp_path, (2,), horizon=4)
    with pytest.raises(ValueError, match="--horizon 8"):
        InteractionNetDataset(tmp_path, tiny)


def test_route_split_holds_out_whole_routes():
    train, val = route_split([str(i) for i in range(10)], 0.2)
    assert val == ["4", "9"] and not set(train) & set(val) and len(train) == 8
    assert route_split(["a"], 0.5) == (["a"], [])
    assert route_split(["a", "b", "c"], 0.1) == (["a", "b", "c"], [])  # fewer than 10 routes


def _world_from_ego(xy, pose):
    """Explicit ego (x forward, y right) -> world (yaw CCW) for the checks below."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.stack([pose[0] + c * xy[:, 0] + s * xy[:, 1],
                     pose[1] + s * xy[:, 0] - c * xy[:, 1]], -1)


def test_items_stack_the_earlier_sweeps_of_the_route_moved_to_now(tmp_path, tiny):
    frames = write_random_collection(tmp_path, (4,))  # 4 Hz, 2 frames per shard
    tiny = with_sweeps(tiny, 3)  # LAV's 3 slices, 0.25 s = 1 recorded frame apart
    ds = InteractionNetDataset(tmp_path, tiny)
    (x0, x1), (y0, y1) = tiny.x_range, tiny.y_range
    now = frames[2]
    want = []
    for k, f in enumerate([frames[2], frames[1], frames[0]]):  # frames 1, 0: other shards
        world = _world_from_ego(f.lidar[:, :2].astype(np.float64), f.ego_pose)
        c, s = np.cos(now.ego_pose[2]), np.sin(now.ego_pose[2])
        d = world - now.ego_pose[:2]
        xy = np.stack([c * d[:, 0] + s * d[:, 1], s * d[:, 0] - c * d[:, 1]], -1)
        code = np.zeros((len(xy), 3))
        code[:, k] = 1.0
        rows = np.concatenate([xy, f.lidar[:, 2:4], code], 1)
        want.append(rows[(xy[:, 0] >= x0) & (xy[:, 0] < x1) & (xy[:, 1] >= y0) & (xy[:, 1] < y1)])
    got = ds[2].points.numpy()
    assert got.shape[1] == 7
    np.testing.assert_allclose(got, np.concatenate(want), atol=0.05)  # stored as float16
    first = ds[0].points.numpy()  # nothing recorded before the route's first frame
    assert len(first) and (first[:, 4] == 1).all() and (first[:, 5:] == 0).all()


def test_sweep_gap_must_be_whole_recorded_frames(tmp_path, tiny):
    write_random_collection(tmp_path, (3,))
    with pytest.raises(ValueError, match="not whole frames apart"):
        InteractionNetDataset(tmp_path, dataclasses.replace(with_sweeps(tiny, 3), sweep_gap_s=0.3))
    assert InteractionNetDataset(tmp_path, tiny)[0].points.shape[1] == 4  # the paper's one sweep


def test_drop_light_stops_leaves_out_red_and_yellow_lights_up_to_30_m(tmp_path, tiny):
    # frame index -> hazard: red 5 m, yellow 25 m, green 5 m, red 40 m, stop sign 5 m,
    # red behind the line, none; the 8th frame has no future.
    table = [(1, 0, 5.0), (1, 1, 25.0), (1, 2, 5.0), (1, 0, 40.0), (2, -1, 5.0),
             (1, 0, -2.0), (0, -1, float("inf")), (0, -1, float("inf"))]
    write_random_collection(tmp_path, (8,), frames_per_shard=3,
                            hazard=lambda r, i: table[i])
    every = InteractionNetDataset(tmp_path, tiny)
    kept = InteractionNetDataset(tmp_path, tiny, drop_light_stops=True)
    assert len(every) == 7 and every.dropped == 0
    assert kept.dropped == 2 and kept.index["index"].tolist() == [2, 3, 4, 5, 6]
    assert kept[0].speed == every[2].speed  # items still read the right frames
