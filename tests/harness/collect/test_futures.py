"""Futures from a recorded rollout, against hand-worked positions."""

from __future__ import annotations

import math

import numpy as np

from harness.collect.futures import FutureBuffer, Snapshot, futures
from harness.collect.sample import random_frame, world_to_ego_xy, world_to_ego_yaw


def _snap(ego, ids=(), xy=()):
    return Snapshot(np.asarray(ego, float), np.asarray(ids, np.int64),
                    np.asarray(xy, float).reshape(-1, 2))


def test_world_to_ego_facing_north():
    # Ego at (10, 0) facing world +y (north): a point 5 m north is 5 m ahead; a point at
    # world +x (east) is to the ego's right (ego y > 0).
    pose = np.array([10.0, 0.0, math.pi / 2])
    got = world_to_ego_xy(np.array([[10.0, 5.0], [13.0, 0.0]]), pose)
    np.testing.assert_allclose(got, [[5.0, 0.0], [0.0, 3.0]], atol=1e-12)
    # A car heading east, seen from an ego heading north, points to the ego's right: +pi/2.
    assert math.isclose(float(world_to_ego_yaw(np.array([0.0]), math.pi / 2)[0]), math.pi / 2)


def test_futures_straight_line_and_a_vanishing_agent():
    snaps = [_snap([0, 0, 0], [7, 9], [[5, 1], [20, 0]])]
    for k in range(1, 4):  # ego moves 2 m/step east; agent 9 leaves after step 1
        ids, xy = ([7, 9], [[5 + k, 1], [20, 0]]) if k == 1 else ([7], [[5 + k, 1]])
        snaps.append(_snap([2 * k, 0, 0], ids, xy))
    ego, ego_valid, ag, ag_valid = futures(snaps, np.array([9, 7]), horizon=4)
    np.testing.assert_allclose(ego[:3], [[2, 0], [4, 0], [6, 0]])
    assert ego_valid.tolist() == [True, True, True, False] and (ego[3] == 0).all()
    assert ag_valid.tolist() == [[True, False, False, False], [True, True, True, False]]
    np.testing.assert_allclose(ag[1, :3], [[6, -1], [7, -1], [8, -1]])  # world +y = ego left
    np.testing.assert_allclose(ag[0, 0], [20, 0])


def test_buffer_releases_samples_after_horizon_and_flushes():
    buf = FutureBuffer(horizon=2)
    out = []
    for i in range(4):
        f = random_frame(seed=i, index=i, horizon=2, n_boxes=1)
        out += buf.push([f], _snap([float(i), 0, 0]))
        assert len(out) == max(0, i - 1)
    out += buf.flush()
    assert [f.index for f in out] == [0, 1, 2, 3]
    assert [f.future_steps for f in out] == [2, 2, 1, 0]
    np.testing.assert_allclose(out[1].ego_future, [[1, 0], [2, 0]])
