"""Presets, validation and ablation variants."""

from __future__ import annotations

import dataclasses

import pytest

from agents.interactionnet.config import (
    CPU,
    CPU_DEVIATIONS,
    PAPER,
    PRESETS,
    Ablation,
    Behavior,
    ablation,
)


def test_paper_preset_has_the_papers_dimensions():
    assert PAPER.grid_hw == (320, 320)  # 0.25 m over 80 m x 80 m
    assert PAPER.feature_hw == (160, 160)
    assert PAPER.feature_channels == 384
    assert (PAPER.local_layers, PAPER.local_heads) == (6, 8)
    assert (PAPER.global_layers, PAPER.global_heads) == (6, 8)
    assert PAPER.crop_pixels // PAPER.local_tokens == 16  # 6 x 6 tokens of a 96 px crop
    assert PAPER.max_others + 1 == 10
    assert PAPER.embed_dim == 512
    assert PAPER.num_waypoints / PAPER.waypoint_hz == 5.0
    assert PAPER.num_behaviors == 6


def test_cpu_preset_lists_every_deviation():
    changed = {
        f.name
        for f in dataclasses.fields(PAPER)
        if getattr(PAPER, f.name) != getattr(CPU, f.name) and f.name != "name"
    }
    assert changed == set(CPU_DEVIATIONS)
    assert PRESETS == {"paper": PAPER, "cpu": CPU}


def test_configs_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER.local_layers = 1  # type: ignore[misc]


@pytest.mark.parametrize(
    "change",
    [
        {"crop_pixels": 100},  # not divisible by 6 tokens
        {"image_hw": (30, 64)},  # not divisible by 8
        {"bev_up_channels": (128, 128)},  # stage lists of different length
        {"local_dim": 100},  # not divisible by 8 heads
        {"crop_rear_m": 60.0},
        {"pillar_size": 0.3},  # 267 pillars: odd
    ],
)
def test_invalid_configs_are_rejected(change):
    with pytest.raises(ValueError):
        dataclasses.replace(PAPER, **change)


def test_ablation_variants():
    i, ii, iii = (ablation(CPU, v) for v in (Ablation.I, Ablation.II, Ablation.III))
    assert (i.use_local_transformer, i.use_global_transformer) == (False, True)
    assert (ii.use_local_transformer, ii.use_global_transformer) == (True, False)
    assert (iii.use_local_transformer, iii.use_global_transformer) == (False, False)
    assert iii.name == "cpu-III" and ablation(CPU, Ablation.FULL) == CPU
    assert CPU.use_local_transformer and CPU.use_global_transformer  # not mutated


def test_behavior_from_road_option():
    assert Behavior.from_road_option(1) is Behavior.LEFT
    assert Behavior.from_road_option(4) is Behavior.FOLLOW
    assert Behavior.from_road_option(6) is Behavior.CHANGE_RIGHT
    assert Behavior.from_road_option(-1) is Behavior.FOLLOW
