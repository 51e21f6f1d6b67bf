"""Checkpoints: weights_only round trip, export, and one-line errors."""

from __future__ import annotations

import pytest
import torch

from agents.interactionnet import checkpoint as ckpt
from agents.interactionnet.model import InteractionNet


def test_round_trip_with_weights_only(tiny, tmp_path):
    model = InteractionNet(tiny)
    payload = {"config": ckpt.config_to_dict(tiny), "model": model.state_dict(),
               "optimizer": {"state": {}}, "rng": torch.get_rng_state()}
    ckpt.save(tmp_path / "a.pt", ckpt.export(payload))
    raw = torch.load(tmp_path / "a.pt", weights_only=True)
    assert "optimizer" not in raw and "rng" not in raw and raw["format"] == "interactionnet"
    loaded, _ = ckpt.load_model(tmp_path / "a.pt")
    assert loaded.config == tiny and not loaded.training
    for k, v in model.state_dict().items():
        assert torch.equal(v, loaded.state_dict()[k])


def test_config_from_dict_rejects_unknown_fields(tiny):
    data = ckpt.config_to_dict(tiny) | {"warp_speed": 9}
    with pytest.raises(ckpt.CheckpointError, match="warp_speed"):
        ckpt.config_from_dict(data)
    listed = {k: list(v) if isinstance(v, tuple) else v
              for k, v in ckpt.config_to_dict(tiny).items()}
    assert ckpt.config_from_dict(listed) == tiny  # JSON-style lists become tuples


def test_weights_that_do_not_fit_the_config(tiny, tmp_path):
    from dataclasses import replace

    other = replace(tiny, embed_dim=32)
    ckpt.save(tmp_path / "b.pt", {"config": ckpt.config_to_dict(other),
                                  "model": InteractionNet(tiny).state_dict()})
    with pytest.raises(ckpt.CheckpointError, match="do not fit"):
        ckpt.load_model(tmp_path / "b.pt")


def test_truncated_file_is_corrupt(tiny, tmp_path):
    path = tmp_path / "c.pt"
    model = InteractionNet(tiny)
    ckpt.save(path, {"config": ckpt.config_to_dict(tiny), "model": model.state_dict()})
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(ckpt.CheckpointError, match="corrupt"):
        ckpt.load(path)
