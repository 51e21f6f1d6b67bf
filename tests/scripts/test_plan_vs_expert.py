"""scripts/plan_vs_expert.py: offsets, heading changes and the car ahead, on analytic cases."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "plan_vs_expert.py"
_spec = importlib.util.spec_from_file_location("plan_vs_expert", _PATH)
po = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = po
_spec.loader.exec_module(po)


def _arc(radius: float, left: bool, length: float, n: int = 20) -> np.ndarray:
    """(n, 2) points along a circular arc from the origin, heading +x, in the ego frame
    (x ahead, y right): a left arc bends towards negative y."""
    phi = np.linspace(length / radius / n, length / radius, n)
    y = radius * (1 - np.cos(phi))
    return np.stack([radius * np.sin(phi), -y if left else y], -1)


def test_straight_path_offsets_are_the_lateral_coordinate():
    path = np.stack([np.arange(1.0, 21.0), np.zeros(20)], -1)
    pts = np.array([[5.0, 1.5], [10.0, -2.0], [30.0, 0.5], [-2.0, 1.0]])
    # right of travel positive; beyond the end and before the origin the segments extend
    np.testing.assert_allclose(po.signed_offsets(pts, path), [1.5, -2.0, 0.5, 1.0])


def test_offset_from_an_arc_is_radial_distance():
    r = 30.0
    path = _arc(r, left=True, length=25.0)
    centre = np.array([0.0, -r])  # a left arc's centre lies to the left (negative y)
    ang = 0.5  # rad along the arc
    on = centre + r * np.array([np.sin(ang), np.cos(ang)])
    radial = (on - centre) / r  # outward, which is right of travel on a left arc
    off = po.signed_offsets(np.stack([on + 2.0 * radial, on - 1.0 * radial]), path)
    np.testing.assert_allclose(off, [2.0, -1.0], atol=0.02)  # chord error of 20 points


@pytest.mark.parametrize("left", [True, False])
def test_heading_change_of_an_arc(left):
    r, length = 20.0, 20.0 * np.pi / 4  # a quarter of a half turn: 45 degrees
    turn = po.heading_change_deg(_arc(r, left, length, n=200), tail_m=0.5)
    assert turn == pytest.approx(45.0 if left else -45.0, abs=1.0)
    assert po.group_of(turn, 10.0) == ("left" if left else "right")
    assert po.group_of(3.0, 10.0) == "straight"


def test_a_path_without_length_is_refused():
    with pytest.raises(ValueError, match="no length"):
        po.signed_offsets(np.zeros((1, 2)), np.zeros((5, 2)))


def test_table_groups_and_means():
    rows = [{"group": "left", "turn": 30.0, "plan_turn": 20.0, "off1": 0.0, "offT": 1.0},
            {"group": "left", "turn": 50.0, "plan_turn": 30.0, "off1": 0.2, "offT": 3.0},
            {"group": "straight", "turn": 0.0, "plan_turn": 0.0, "off1": 0.1, "offT": 0.1}]
    lines = po.table(rows, "group")
    assert lines[1].split()[:3] == ["left", "2", "+40.00"]
    assert "+2.00 ± 1.00" in lines[1]
    assert lines[2].split()[:2] == ["straight", "1"]


def test_path_length_counts_from_the_origin():
    assert po.path_length(np.array([[3.0, 4.0], [3.0, 10.0]])) == pytest.approx(11.0)


def test_lead_is_the_nearest_in_the_corridor_and_standing_is_from_its_future():
    pose = np.array([[30.0, 0.5, 0.0],   # in the corridor, stands
                     [20.0, 3.5, 0.0],   # nearer, but in the next lane
                     [-5.0, 0.0, 0.0],   # behind
                     [45.0, -1.0, 0.0]])  # in the corridor, farther
    future = np.stack([np.tile(pose[k, :2], (20, 1)) for k in range(4)])
    future[3, :, 0] += np.linspace(1, 25, 20)  # the far one drives on, 25 m in 5 s
    size = np.tile([[4.0, 2.0]], (4, 1))
    assert po.lead_of(pose, future, size, 1.75, 60.0, 1.0) == (30.0, 28.0, True)
    assert po.lead_group(po.lead_of(pose, future, size, 1.75, 60.0, 1.0), 15.0) == (
        "stands 30-45 m")
    assert po.lead_of(pose[3:], future[3:], size[3:], 1.75, 60.0, 1.0) == (45.0, 68.0, False)
    assert po.lead_group(po.lead_of(pose[3:], future[3:], size[3:], 1.75, 60.0, 1.0),
                         15.0) == "moving"
    assert po.lead_of(pose[1:3], future[1:3], size[1:3], 1.75, 60.0, 1.0) is None
    assert po.lead_group(None, 15.0) == "none"


def test_lead_table_counts_plans_past_the_rear():
    rows = [{"lead": "stands 15-30 m", "expert_m": 5.0, "plan_m": 30.0, "past": True},
            {"lead": "stands 15-30 m", "expert_m": 3.0, "plan_m": 10.0, "past": False},
            {"lead": "stands 0-15 m", "expert_m": 0.0, "plan_m": 2.0, "past": False},
            {"lead": "none", "expert_m": 40.0, "plan_m": 38.0, "past": None}]
    lines = po.lead_table(rows)
    assert [ln.split()[0] for ln in lines[1:]] == ["none", "stands", "stands"]
    assert lines[2].startswith("stands 0-15 m") and lines[3].startswith("stands 15-30 m")
    assert lines[3].rstrip().endswith("1 (50 %)") and lines[1].rstrip().endswith("-")


def test_hazard_table_counts_the_plans_that_stand():
    rows = [{"hazard": "light green, near, standing", "expert_m": 0.0, "plan_m": 0.4},
            {"hazard": "light green, near, standing", "expert_m": 2.0, "plan_m": 6.0},
            {"hazard": "light green, near, standing", "expert_m": 1.0, "plan_m": 0.9},
            {"hazard": "none, moving", "expert_m": 30.0, "plan_m": 28.0}]
    lines = po.hazard_table(rows, 1.0)
    assert lines[0].rstrip().endswith("plan under 1 m")
    assert lines[1].startswith("light green, near, standing") and lines[1].split()[4] == "3"
    assert lines[1].rstrip().endswith("2 (67 %)") and "+1.00 ± 0.58" in lines[1]
    assert lines[2].startswith("none, moving") and lines[2].rstrip().endswith("0 (0 %)")


def test_report_ends_with_the_displacement_errors():
    rows = [{"lead": "none", "expert_m": 40.0, "plan_m": 38.0, "past": None, "ade": 1.0,
             "fde": 2.0, "group": "straight", "turn": 0.0, "plan_turn": 0.0, "off1": 0.0,
             "offT": 0.0, "hazard": "none, moving"},
            {"lead": "none", "expert_m": 0.0, "plan_m": 1.0, "past": None, "ade": 3.0,
             "fde": 4.0, "hazard": "light red, near, standing"}]
    lines = po.report(rows, "head")
    assert lines[0] == "head" and lines[2].startswith("group")
    assert lines[-5:-1] == ["hazard ahead:", *po.hazard_table(rows, 1.0)]
    assert lines[-1] == ("plan against the expert over 2 frames: ADE +2.00 ± 1.00 m, "
                         "FDE +3.00 ± 1.00 m")


def test_twin_shifts_are_the_recorded_position_seen_from_the_twin():
    import pandas as pd

    from harness.collect.augment import TWIN_INDEX_OFFSET
    # Frame 3 at the origin facing +x; its twin 1.5 m to the left (+y world) facing +x: the
    # recorded position is 1.5 m to the twin's right. Frame 4 has no twin.
    index = pd.DataFrame({"route": ["7", "7", "7"], "index": [3, 4, TWIN_INDEX_OFFSET + 3],
                          "ego_x": [0.0, 2.0, 0.0], "ego_y": [0.0, 0.0, 1.5],
                          "ego_yaw": [0.0, 0.0, 0.0]})
    assert po.twin_shifts(index) == {2: pytest.approx(1.5)}


def test_twin_table_measures_the_share_taken_back():
    rows = [{"shift": 1.5, "offT": -1.5, "back": 0.0},   # runs parallel
            {"shift": 1.0, "offT": 0.0, "back": 1.0},    # ends on the path
            {"shift": -2.0, "offT": 1.0, "back": 0.5},   # half way back
            {"shift": 0.5, "offT": 0.0}]                 # no back: not a measured twin
    lines = po.twin_table(rows)
    assert lines[1].split()[:2] == ["left", "2"] and "+0.50 ± 0.50" in lines[1]
    assert lines[2].split()[:2] == ["right", "1"] and lines[2].rstrip().endswith("+0.50 ± 0.00")
    assert po.report([{**r, "lead": "none", "expert_m": 20.0, "plan_m": 20.0, "past": None,
                       "ade": 1.0, "fde": 1.0, "hazard": "none, moving"} for r in rows[:1]],
                     "h")[-4] == "twins:"
