"""Shared fixtures for the InteractionNet tests: one thread, a tiny config."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from agents.interactionnet.config import CPU, InteractionNetConfig

TINY: InteractionNetConfig = replace(
    CPU,
    name="tiny",
    image_hw=(16, 24),
    x_range=(-8.0, 24.0),
    y_range=(-16.0, 16.0),
    crop_pixels=12,
    crop_size_m=24.0,
    crop_rear_m=3.0,
    num_waypoints=8,
    embed_dim=64,
    transformer_dropout=0.0,
    max_others=4,
    crop_jitter_m=0.0,
    crop_jitter_deg=0.0,
)
"""A 64 x 64 pillar grid, 12 px crops, 8 waypoints: for the fast tests."""


@pytest.fixture(autouse=True)
def _one_thread():
    """Heavy tests run on one core and from a fixed seed."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def tiny() -> InteractionNetConfig:
    """The tiny config."""
    return TINY
