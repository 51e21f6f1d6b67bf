"""Waypoint generator: branches, refinement, accumulated deltas."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from agents.interactionnet.config import CPU, PAPER
from agents.interactionnet.waypoints import DeltaGRU, EgoPlanner, VehicleEmbedding

from .conftest import TINY


@pytest.mark.parametrize("config", [TINY, CPU, PAPER])
def test_embedding_is_embed_dim(config):
    s = config.crop_pixels
    emb = VehicleEmbedding(config)(torch.randn(3, config.feature_channels, s, s))
    assert emb.shape == (3, config.embed_dim)


def test_delta_gru_accumulates_its_steps():
    gru = DeltaGRU(8, 16, 5)
    emb = torch.randn(2, 8)
    traj = gru(emb)
    assert traj.shape == (2, 5, 2)
    out, _ = gru.gru(emb.unsqueeze(1).expand(-1, 5, -1))
    deltas = gru.head(out)  # (2, 5, 2) per-step differences
    torch.testing.assert_close(traj[:, 0], deltas[:, 0])
    torch.testing.assert_close(traj[:, 1:] - traj[:, :-1], deltas[:, 1:])


@pytest.mark.parametrize("config", [TINY, PAPER])
def test_ego_planner_selects_the_commanded_branch(config):
    planner = EgoPlanner(config)
    b, t = 4, config.num_waypoints
    emb = torch.randn(b, config.embed_dim)
    command = torch.tensor([0, 3, 3, 5])
    target, speed = torch.randn(b, 2) * 20, torch.rand(b) * 8
    branches, branch, plan = planner(emb, command, target, speed, all_branches=True)
    assert branches.shape == (b, 6, t, 2) and plan.shape == (b, t, 2)
    torch.testing.assert_close(branch, branches[torch.arange(b), command])  # before refining
    none, fast_branch, fast = planner(emb, command, target, speed)
    assert none is None
    torch.testing.assert_close(fast, plan)  # running only the commanded branch is the same
    torch.testing.assert_close(fast_branch, branch)
    # Each sample depends on its own command only.
    _, _, other = planner(emb, torch.tensor([1, 3, 3, 5]), target, speed)
    torch.testing.assert_close(other[1:], plan[1:])
    assert (other[0] - plan[0]).abs().max() > 0


def test_refinement_uses_the_target_not_the_speed_by_default():
    planner = EgoPlanner(TINY)
    assert not TINY.planner_speed_input and planner.speed_embedding is None
    emb, cmd = torch.randn(1, TINY.embed_dim), torch.tensor([3])
    _, _, a = planner(emb, cmd, torch.tensor([[20.0, 0.0]]), torch.tensor([5.0]))
    _, _, b = planner(emb, cmd, torch.tensor([[20.0, 15.0]]), torch.tensor([5.0]))
    _, _, c = planner(emb, cmd, torch.tensor([[20.0, 0.0]]), torch.tensor([0.0]))
    assert (a - b).abs().max() > 0
    torch.testing.assert_close(a, c)  # the measured speed is no input of the plan


def test_the_speed_switch_feeds_the_measured_speed():
    planner = EgoPlanner(replace(TINY, planner_speed_input=True))
    emb, cmd, target = torch.randn(1, TINY.embed_dim), torch.tensor([3]), torch.randn(1, 2)
    _, _, a = planner(emb, cmd, target, torch.tensor([5.0]))
    _, _, c = planner(emb, cmd, target, torch.tensor([0.0]))
    assert (a - c).abs().max() > 0


def test_lane_changes_keep_the_unrefined_branch_as_in_lav():
    planner = EgoPlanner(TINY)
    emb, target, speed = torch.randn(2, TINY.embed_dim), torch.randn(2, 2), torch.rand(2)
    command = torch.tensor([4, 3])  # change left, follow
    branches, _, plan = planner(emb, command, target, speed, all_branches=True)
    torch.testing.assert_close(plan[0], branches[0, 4])  # lane change: the branch itself
    assert (plan[1] - branches[1, 3]).abs().max() > 0  # follow: refined
    refining = EgoPlanner(replace(TINY, refine_lane_changes=True))
    refining.load_state_dict(planner.state_dict())
    _, _, plan2 = refining(emb, command, target, speed)
    assert (plan2[0] - branches[0, 4]).abs().max() > 0
