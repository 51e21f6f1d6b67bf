"""scripts/plan_conditioning.py: the conditions it feeds the model, and what it reads back."""

from __future__ import annotations

import importlib.util
import sys
from argparse import Namespace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import torch

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "plan_conditioning.py"
_spec = importlib.util.spec_from_file_location("plan_conditioning", _PATH)
pc = importlib.util.module_from_spec(_spec)
sys.modules["plan_conditioning"] = pc
_spec.loader.exec_module(pc)

from agents.interactionnet.config import Behavior  # noqa: E402
from agents.interactionnet.records import InteractionNetInput  # noqa: E402


def test_conditions_change_only_what_they_name():
    commands, targets = pc.conditioned_inputs(int(Behavior.FOLLOW), np.array([30.0, -40.0]))
    named = dict(zip(pc.CONDITIONS, zip(commands, map(tuple, targets), strict=True),
                     strict=True))
    assert named["recorded"] == (Behavior.FOLLOW, (30.0, -40.0))
    assert named["LEFT"] == (Behavior.LEFT, (30.0, -40.0))
    assert named["RIGHT"] == (Behavior.RIGHT, (30.0, -40.0))
    assert named["STRAIGHT"][0] == Behavior.STRAIGHT and named["FOLLOW"][0] == Behavior.FOLLOW
    assert named["target mirrored"] == (Behavior.FOLLOW, (30.0, 40.0))
    assert named["target ahead"] == (Behavior.FOLLOW, (50.0, 0.0))  # |(30, -40)| = 50 m


@pytest.mark.parametrize("turn, group", [(45.0, "left"), (-31.0, "right"), (4.0, "straight"),
                                         (-5.0, "straight"), (12.0, None), (-29.0, None)])
def test_groups_by_the_expert_turn(turn, group):
    assert pc.group_of(turn, 30.0, 5.0) == group


class _SteersAtTarget(torch.nn.Module):
    """A stand-in model: the plan runs straight at the target; branch k heads k * 10 deg
    left before refinement."""

    def forward(self, batch, run_bev_seg=True, all_branches=False):
        t = torch.linspace(0.05, 1.0, 20)[None, :, None]  # (1, T, 1)
        plan = t * batch.target_point[:, None, :]  # (B, T, 2)
        ang = torch.deg2rad(torch.arange(6.0) * 10.0)  # left: y < 0 in the ego frame
        unit = torch.stack([torch.cos(ang), -torch.sin(ang)], dim=-1)  # (6, 2)
        branches = (t[:, None] * 30.0 * unit[None, :, None, :]).expand(
            batch.target_point.shape[0], -1, -1, -1)  # (B, 6, T, 2)
        return SimpleNamespace(jpp=SimpleNamespace(ego_plan=plan, ego_branches=branches)), None


def test_plan_turns_reads_each_condition_back():
    k = len(pc.CONDITIONS)
    batch = InteractionNetInput(
        images=torch.zeros(k, 3, 3, 4, 4), points=torch.zeros(0, 4),
        point_batch=torch.zeros(0, dtype=torch.long), projections=torch.zeros(k, 3, 3, 4),
        command=torch.zeros(k, dtype=torch.long), target_point=torch.zeros(k, 2),
        speed=torch.zeros(k))
    turns = pc.plan_turns(_SteersAtTarget(), batch, int(Behavior.FOLLOW),
                          np.array([20.0, -20.0]))
    assert turns["recorded"] == pytest.approx(45.0, abs=1e-3)  # 20 m ahead, 20 m left
    assert turns["LEFT"] == pytest.approx(45.0, abs=1e-3)
    assert turns["target mirrored"] == pytest.approx(-45.0, abs=1e-3)
    assert turns["target ahead"] == pytest.approx(0.0, abs=1e-3)
    assert turns["unrefined"] == pytest.approx(30.0, abs=1e-3)  # FOLLOW = branch 3


def test_prefilter_keeps_turning_frames_and_caps_the_others():
    n = 60  # one route at 4 Hz; the yaw turns 90 deg left over frames 20-40
    yaw = np.clip((np.arange(n) - 20) / 20.0, 0.0, 1.0) * np.pi / 2
    index = pd.DataFrame({"route": ["7"] * n, "index": np.arange(n), "ego_yaw": yaw})
    args = Namespace(every=1, turn_deg=30.0, max_straight=3)
    rows = pc.prefilter(index, np.arange(n), args, frames_per_second=4.0)
    turning = [j for j in range(n - 20) if np.degrees(abs(yaw[j + 20] - yaw[j])) > 20.0]
    assert set(turning) <= set(rows)
    assert len(set(rows) - set(turning)) == 3  # the capped others
    assert all(j < n - 20 for j in rows)  # every kept frame has a pose 5 s later
