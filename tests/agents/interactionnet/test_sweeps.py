"""Temporal LiDAR slices: motion compensation against analytic poses, the time code, the
buffer's choice of sweeps, the config's column check and old checkpoints' single sweep."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from agents.interactionnet import checkpoint as ckpt
from agents.interactionnet.agent import DEFAULT_CHECKPOINT
from agents.interactionnet.config import CPU, PAPER, with_sweeps
from agents.interactionnet.sweeps import SweepBuffer, move_sweep, stack_sweeps


def test_a_static_point_moves_by_the_ego_motion():
    # Then: ego at the origin facing east (+x); a point 10 m ahead, 2 m right = (10, -2).
    # Now: the ego has driven to (4, 0) and turned to face north (+y): the point is
    # 2 m to the south and 6 m to the east, i.e. 2 m behind and 6 m to the right.
    pts = np.array([[10.0, 2.0, 1.5, 0.3]])
    out = move_sweep(pts, np.array([0.0, 0.0, 0.0]), np.array([4.0, 0.0, np.pi / 2]))
    np.testing.assert_allclose(out, [[-2.0, 6.0, 1.5, 0.3]], atol=1e-6)
    assert out.dtype == np.float32 and pts[0, 0] == 10.0  # a copy


def test_stack_codes_each_slice_and_skips_missing_ones():
    a, b = np.ones((2, 4)), np.full((1, 4), 2.0)
    out = stack_sweeps([a, None, b], 7)
    assert out.shape == (3, 7)
    np.testing.assert_array_equal(out[:, 4:], [[1, 0, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_array_equal(out[:, :4], np.concatenate([a, b]))
    assert stack_sweeps([a], 4).shape == (2, 4)  # one slice: no code
    assert stack_sweeps([None, None], 6).shape == (0, 6)
    with pytest.raises(ValueError, match="need 7 point columns"):
        stack_sweeps([a, a, a], 4)


def test_buffer_picks_sweeps_nearest_each_slice_age():
    buf = SweepBuffer(3, 0.25)
    pose = np.zeros(3)
    for frame in range(0, 12, 2):  # a 10 Hz LiDAR at 20 Hz ticks: t = 0.0 .. 0.5 s
        buf.add(frame, frame * 0.05, pose, np.full((1, 4), float(frame)))
        buf.add(frame, frame * 0.05, pose, np.full((1, 4), -1.0))  # repeated frame: ignored
    slices = buf.select(pose)
    # ages 0, 0.25 (0.2 and 0.3 s tie: the older, frame 4), 0.5 s (frame 0)
    assert [int(s[0, 0]) for s in slices] == [10, 4, 0]
    assert [k.frame for k in buf.kept] == [0, 2, 4, 6, 8, 10]  # 0.625 s kept
    buf.add(14, 0.7, pose, np.zeros((1, 4)))  # now frame 0 is 0.7 s old: dropped
    assert buf.kept[0].frame == 2
    young = SweepBuffer(3, 0.25)
    young.add(0, 0.0, pose, np.zeros((1, 4)))
    young.add(2, 0.1, pose, np.zeros((1, 4)))
    # 0.1 s is more than 0.125 s off 0.25 s: too young for slice 1, and no slice 2 yet
    assert [s is None for s in young.select(pose)] == [False, True, True]


def test_config_checks_the_point_columns():
    # The paper reads the current sweep L_t only; both presets keep it.
    assert PAPER.lidar_sweeps == CPU.lidar_sweeps == 1 and CPU.lidar_raw_dim == 4
    three = with_sweeps(CPU, 3)
    assert (three.name, three.lidar_raw_dim) == ("cpu-s3", 7)
    assert with_sweeps(three, 1).lidar_raw_dim == 4
    with pytest.raises(ValueError, match="lidar_raw_dim=7"):
        replace(CPU, lidar_sweeps=3)
    with pytest.raises(ValueError, match="lidar_raw_dim=4"):
        replace(three, lidar_sweeps=1)


def test_checkpoints_from_before_temporal_lidar_load_as_one_sweep():
    old = ckpt.config_to_dict(CPU)
    del old["lidar_sweeps"], old["sweep_gap_s"]
    cfg = ckpt.config_from_dict(old)
    assert cfg.lidar_sweeps == 1 and cfg.lidar_raw_dim == 4
    shipped, _ = ckpt.load_model(DEFAULT_CHECKPOINT)
    assert shipped.config.lidar_sweeps == 1  # the shipped cpu.pt predates it
