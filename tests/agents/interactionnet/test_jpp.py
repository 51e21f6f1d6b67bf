"""Joint planning & prediction: shapes, frames, ablations remove exactly their module."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
import torch

from agents.interactionnet.config import CPU, PAPER, Ablation, ablation
from agents.interactionnet.geometry import ego_to_local, local_to_ego
from agents.interactionnet.jpp import JointPlanningPrediction
from agents.interactionnet.model import InteractionNet

from .conftest import TINY


def _run(config, n=3, b=2, attention=False):
    net = JointPlanningPrediction(config).eval()
    feature = torch.randn(b, config.feature_channels, *config.feature_hw)
    poses = torch.randn(b, n, 3) * torch.tensor([10.0, 10.0, 1.0])
    valid = torch.ones(b, n, dtype=torch.bool)
    valid[-1, 1:] = False
    cmd, target, speed = torch.tensor([3, 0])[:b], torch.randn(b, 2), torch.rand(b)
    with torch.no_grad():
        return net, net(feature, poses, valid, cmd, target, speed, return_attention=attention)


@pytest.mark.parametrize("config", [TINY, CPU])
def test_shapes(config):
    _, out = _run(config, attention=True)
    t = config.num_waypoints
    assert out.ego_plan.shape == (2, t, 2) and out.ego_branches is None
    assert out.others_future.shape == (2, 3, t, 2)
    assert out.local_attention.shape == (2, config.local_heads, 36, 36)
    assert out.others_future[1, 1:].abs().sum() == 0  # padding predicts nothing


def test_paper_dims_forward_and_backward_on_f():
    """The paper's joint module at full size (C = 384, 160 x 160, 96 px crops, 6 x 8)."""
    net = JointPlanningPrediction(PAPER)
    feature = torch.randn(1, 384, 160, 160, requires_grad=True)
    out = net(
        feature,
        torch.tensor([[[12.0, 3.5, 0.0], [20.0, -7.0, math.pi / 2]]]),
        torch.ones(1, 2, dtype=torch.bool),
        torch.tensor([3]),
        torch.tensor([[40.0, 0.0]]),
        torch.tensor([5.0]),
    )
    assert out.ego_plan.shape == (1, 20, 2) and out.others_future.shape == (1, 2, 20, 2)
    (out.ego_plan.sum() + out.others_future.sum()).backward()
    assert feature.grad.abs().sum() > 0


def test_no_other_vehicles():
    _, out = _run(TINY, n=0)
    assert out.others_future.shape == (2, 0, TINY.num_waypoints, 2)
    assert torch.isfinite(out.ego_plan).all()


def test_predictions_are_made_in_each_vehicles_frame():
    """Two vehicles that see the same (empty) crop get the same local forecast, so in the ego
    frame their forecasts differ exactly by the rigid transform between their poses."""
    config = ablation(TINY, Ablation.II)  # the global transformer would tell them apart
    net = JointPlanningPrediction(config).eval()
    poses = torch.tensor([[[8.0, -3.0, 0.3], [15.0, 6.0, 2.0]]])
    with torch.no_grad():
        out = net(
            torch.zeros(1, config.feature_channels, *config.feature_hw),
            poses,
            torch.ones(1, 2, dtype=torch.bool),
            torch.tensor([3]),
            torch.zeros(1, 2),
            torch.zeros(1),
        )
    a, b = out.others_future[0]  # (T, 2) each
    local = ego_to_local(a.unsqueeze(0), poses[0, 0])[0]
    torch.testing.assert_close(local_to_ego(local.unsqueeze(0), poses[0, 1])[0], b)
    assert (a - poses[0, 0, :2]).norm(dim=-1).max() > 0  # a real, non-trivial forecast


def _names(config):
    return {name for name, _ in InteractionNet(config).named_parameters()}


@pytest.mark.parametrize(
    "variant, removed",
    [
        (Ablation.I, {"jpp.local."}),
        (Ablation.II, {"jpp.global_."}),
        (Ablation.III, {"jpp.local.", "jpp.global_."}),
    ],
)
def test_each_ablation_removes_exactly_its_transformer(variant, removed):
    full = _names(TINY)
    ablated = _names(ablation(TINY, variant))
    gone = full - ablated
    assert ablated <= full  # nothing new appears
    assert gone and all(any(n.startswith(p) for p in removed) for n in gone)
    for prefix in removed:  # ... and the whole module goes
        assert {n for n in full if n.startswith(prefix)} <= gone
    model = InteractionNet(ablation(TINY, variant))
    assert not any(k.startswith(tuple(removed)) for k in model.state_dict())


def test_ablated_model_still_runs():
    for variant in (Ablation.I, Ablation.II, Ablation.III):
        _, out = _run(replace(ablation(TINY, variant)), attention=True)
        assert torch.isfinite(out.ego_plan).all()
        assert (out.local_attention is None) == (variant in (Ablation.I, Ablation.III))


def test_training_jitters_the_other_vehicles_crop_poses():
    config = replace(TINY, crop_jitter_m=1.5, crop_jitter_deg=20.0)
    net = JointPlanningPrediction(config)
    poses = torch.tensor([[[10.0, 2.0, 0.5], [20.0, -4.0, -1.0]]])
    args = (
        torch.randn(1, config.feature_channels, *config.feature_hw),
        poses,
        torch.ones(1, 2, dtype=torch.bool),
        torch.tensor([3]),
        torch.zeros(1, 2),
        torch.zeros(1),
    )
    delta = net(*args).others_pose - poses  # training mode
    assert (delta[..., 0].abs() <= 1.5).all() and (delta[..., 1] == 0).all()
    assert (delta[..., 2].abs() <= math.radians(20.0) + 1e-6).all() and delta.abs().max() > 0
    net.eval()
    with torch.no_grad():
        torch.testing.assert_close(net(*args).others_pose, poses)
