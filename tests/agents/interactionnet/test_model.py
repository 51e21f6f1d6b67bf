"""The full model: shapes at every preset, forward + backward, the tiny overfit."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from agents.interactionnet import CPU, PAPER, InteractionNet
from agents.interactionnet.synthetic import synthetic_batch

from .conftest import TINY

# The paper's widths (C = 384, ERFNet 16/64/128, 6 x 8 transformers, 96 px crops) on a
# 24 m x 24 m grid and 32 x 32 images, so one forward + backward takes seconds.
PAPER_SMALL = replace(PAPER, image_hw=(32, 32), x_range=(-10.0, 14.0), y_range=(-12.0, 12.0))


def _check_shapes(config, output, b):
    n_cam, (h, w), t = config.num_cameras, config.image_hw, config.num_waypoints
    hh, wh = config.head_hw
    assert output.image_seg_logits.shape == (b, n_cam, 5, h, w)
    assert output.detection_maps.heatmap.shape == (b, 2, hh, wh)
    assert output.bev_seg_logits.shape == (b, 3, hh, wh)
    assert output.detections.boxes.shape == (b, 2 * config.det_max_per_class, 5)
    assert output.stop_logit.shape == (b,)
    n = output.jpp.others_valid.shape[1]
    assert n <= config.max_others
    assert output.jpp.ego_plan.shape == (b, t, 2)
    assert output.jpp.others_future.shape == (b, n, t, 2)
    assert output.others_size.shape == (b, n, 2) and output.others_source.shape == (b, n)


@pytest.mark.parametrize("config", [TINY, CPU])
def test_inference_shapes(config):
    model = InteractionNet(replace(config, det_min_score=0.0)).eval()
    batch, _ = synthetic_batch(config, batch_size=2, num_points=3000)
    with torch.no_grad():
        out, losses = model(batch, all_branches=True, return_attention=True)
    assert losses is None
    _check_shapes(config, out, 2)
    assert out.jpp.ego_branches.shape == (2, 6, config.num_waypoints, 2)
    assert out.jpp.others_valid.sum(1).tolist() == [config.max_others] * 2  # from detections
    assert out.jpp.local_attention.shape == (2, config.local_heads, 36, 36)


def _forward_backward(config, vehicles):
    model = InteractionNet(config)
    batch, targets = synthetic_batch(config, 1, num_points=4000, num_vehicles=vehicles)
    out, losses = model(batch, targets)
    _check_shapes(config, out, 1)
    losses.total.backward()
    commanded = f"jpp.ego_planner.branches.{int(batch.command[0])}."
    untouched = {
        n for n, p in model.named_parameters() if p.grad is None or not bool(p.grad.abs().sum() > 0)
    }
    # Only the commanded behaviour branch runs; every other parameter gets a gradient.
    assert all(n.startswith("jpp.ego_planner.branches.") for n in untouched), untouched
    assert not any(n.startswith(commanded) for n in untouched)
    assert torch.isfinite(losses.total)
    return model, out, losses


def test_paper_widths_forward_backward_on_a_small_grid():
    model, _, _ = _forward_backward(PAPER_SMALL, vehicles=2)
    assert model.backbone.out_channels == 384


@pytest.mark.slow
def test_paper_preset_forward_backward():
    """Exact paper preset, batch 1, nine other vehicles (tens of seconds on 2 cores)."""
    model, out, _ = _forward_backward(PAPER, vehicles=9)
    assert out.detection_maps.heatmap.shape == (1, 2, 320, 320)
    assert sum(p.numel() for p in model.parameters()) > 50e6


def test_losses_are_combined_as_the_paper_writes():
    model = InteractionNet(TINY)
    batch, targets = synthetic_batch(TINY, batch_size=2, num_points=1500, num_vehicles=3)
    _, l = model(batch, targets)
    det = l.heatmap + l.box + l.orientation + l.offset
    torch.testing.assert_close(l.perception, det + l.bev_seg + l.image_seg + l.stop)
    torch.testing.assert_close(l.jpp, l.planning + l.prediction)
    torch.testing.assert_close(l.total, l.perception + TINY.jpp_weight * l.jpp)
    assert all(v > 0 for v in l.as_floats().values())


LAV_WEIGHTS = (5.0, 5.0, 5.0, 1.0, 1.0, 1.0)


def _two_commands(first: str, **loss_fields):
    """A 2-sample batch commanded ``first`` and FOLLOW through a fresh TINY model: its output,
    the default losses and those of TINY with ``loss_fields``."""
    from agents.interactionnet.config import Behavior
    from agents.interactionnet.losses import compute_losses

    torch.manual_seed(0)
    model = InteractionNet(TINY).eval()
    batch, targets = synthetic_batch(TINY, batch_size=2, num_points=1500, num_vehicles=3)
    batch.command = torch.tensor([int(Behavior[first]), int(Behavior.FOLLOW)])
    with torch.no_grad():
        out, plain = model(batch, targets)
        other = compute_losses(out, targets, replace(TINY, **loss_fields), batch.command)
    return out, targets, plain, other


def test_branch_weights_weight_each_sample_by_its_command():
    out, targets, plain, weighted = _two_commands("LEFT", plan_branch_weights=LAV_WEIGHTS)
    err = (out.jpp.ego_plan - targets.ego_future).abs().mean(dim=(1, 2))  # (2,) per sample
    torch.testing.assert_close(plain.planning, err.mean())  # uniform: the plain L1
    torch.testing.assert_close(plain.jpp, plain.planning + plain.prediction)
    torch.testing.assert_close(weighted.planning, err.mean())  # the log stays the plain L1
    torch.testing.assert_close(weighted.jpp, (5 * err[0] + err[1]) / 6 + weighted.prediction)
    with pytest.raises(ValueError, match="plan_branch_weights"):
        replace(TINY, plan_branch_weights=(5.0, 5.0, 5.0))
    with pytest.raises(ValueError, match="plan_branch_weights"):
        replace(TINY, plan_branch_weights=(5.0, 5.0, 5.0, 1.0, 1.0, 0.0))


def test_branch_plan_weight_adds_the_commanded_branch_before_refinement():
    out, targets, plain, l = _two_commands("RIGHT", plan_branch_weights=LAV_WEIGHTS,
                                           branch_plan_weight=2.0)
    assert out.jpp.ego_branch.shape == out.jpp.ego_plan.shape
    assert (out.jpp.ego_branch - out.jpp.ego_plan).abs().max() > 0  # refinement moved it
    plan = (out.jpp.ego_plan - targets.ego_future).abs().mean(dim=(1, 2))  # (2,)
    branch = (out.jpp.ego_branch - targets.ego_future).abs().mean(dim=(1, 2))  # (2,)
    torch.testing.assert_close(plain.branch, branch.mean())  # logged, out of L_jpp at 0
    torch.testing.assert_close(plain.jpp, plain.planning + plain.prediction)
    torch.testing.assert_close(l.branch, branch.mean())
    want = (5 * plan[0] + plan[1]) / 6 + 2.0 * (5 * branch[0] + branch[1]) / 6
    torch.testing.assert_close(l.jpp, want + l.prediction)
    with pytest.raises(ValueError, match="branch_plan_weight"):
        replace(TINY, branch_plan_weight=-1.0)


def test_perception_only_pass_and_parameter_split():
    model = InteractionNet(TINY)
    batch, targets = synthetic_batch(TINY, batch_size=1, num_points=1500)
    out, losses = model(batch, targets, run_jpp=False)
    assert out.jpp is None and float(losses.jpp) == 0.0
    per, jpp = model.perception_parameters(), model.jpp_parameters()
    assert len(per) + len(jpp) == len(list(model.parameters()))
    assert {id(p) for p in per}.isdisjoint({id(p) for p in jpp})


def test_training_picks_a_random_subset_of_ground_truth_agents():
    model = InteractionNet(TINY).train()
    batch, targets = synthetic_batch(TINY, batch_size=1, num_points=1500, num_vehicles=8)
    counts = set()
    for _ in range(8):
        out, _ = model(batch, targets)
        chosen = out.others_source[0][out.jpp.others_valid[0]]
        assert 1 <= len(chosen) <= TINY.max_others and len(set(chosen.tolist())) == len(chosen)
        picked = out.jpp.others_pose[0, : len(chosen)]
        torch.testing.assert_close(picked, targets.agent_pose[0, chosen])
        counts.add(len(chosen))
    assert len(counts) > 1
    model.eval()
    with torch.no_grad():
        out, _ = model(batch, targets)
    nearest = targets.agent_pose[0, :, :2].norm(dim=-1).argsort()[: TINY.max_others]
    assert out.others_source[0].tolist() == nearest.tolist()


def test_an_empty_point_cloud_still_plans():
    model = InteractionNet(TINY).eval()
    batch, _ = synthetic_batch(TINY, batch_size=1, num_points=100)
    batch.points, batch.point_batch = batch.points[:0], batch.point_batch[:0]
    with torch.no_grad():
        out, _ = model(batch)
    assert torch.isfinite(out.jpp.ego_plan).all()


def test_tiny_overfit_on_eight_samples():
    model = InteractionNet(TINY)
    batch, targets = synthetic_batch(TINY, batch_size=8, num_points=1500, num_vehicles=3)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    history = []
    for _ in range(30):
        _, losses = model(batch, targets)
        opt.zero_grad()
        losses.total.backward()
        opt.step()
        history.append(losses.as_floats())
    first, last = history[0], history[-5:]
    for term in ("total", "jpp", "heatmap"):
        best = min(h[term] for h in last)
        assert first[term] / best > 5.0, (term, first[term], best)


def test_the_bev_map_can_be_skipped_at_inference_only():
    model = InteractionNet(TINY).eval()
    batch, targets = synthetic_batch(TINY, batch_size=1, num_points=1500)
    with torch.no_grad():
        full, _ = model(batch)
        lean, _ = model(batch, run_bev_seg=False)
    assert lean.bev_seg_logits is None
    torch.testing.assert_close(lean.jpp.ego_plan, full.jpp.ego_plan)
    with pytest.raises(ValueError, match="run_bev_seg"):
        model(batch, targets, run_bev_seg=False)


def test_points_off_the_grid_and_beyond_the_cap_are_dropped():
    model = InteractionNet(replace(TINY, max_points=3))
    pts = torch.tensor(
        [[1.0, 0.0], [30.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0], [5.0, 0.0], [1.0, 1.0]]
    )  # x = 30 m is off the TINY grid (x < 24)
    pts = torch.cat([pts, torch.zeros(7, 2)], dim=1)
    batch_index = torch.tensor([0, 0, 0, 0, 0, 0, 1])
    keep = model._point_subset(pts, batch_index, 2)
    # sample 0: on-grid rows 0, 2, 3, 4, 5 -> 3 evenly spaced: 0, 3, 5; sample 1: row 6
    assert keep.tolist() == [0, 3, 5, 6]
    uncapped = InteractionNet(TINY)._point_subset(pts, batch_index, 2)
    assert uncapped.tolist() == [0, 2, 3, 4, 5, 6]
