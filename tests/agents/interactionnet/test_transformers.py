"""Local and global transformers: shapes, attention maps, the key padding mask."""

from __future__ import annotations

import pytest
import torch

from agents.interactionnet.config import CPU, PAPER
from agents.interactionnet.global_transformer import GlobalTransformer
from agents.interactionnet.local_transformer import LocalTransformer, token_attention_map

from .conftest import TINY


@pytest.mark.parametrize("config", [TINY, CPU, PAPER])
def test_local_transformer_shapes_and_first_layer_attention(config):
    net = LocalTransformer(config).eval()
    c, s = config.feature_channels, config.crop_pixels
    crops = torch.randn(2, c, s, s)
    with torch.no_grad():
        out, attn = net(crops, return_attention=True)
        plain, none = net(crops)
    assert out.shape == crops.shape and none is None
    torch.testing.assert_close(out, plain)
    assert attn.shape == (2, config.local_heads, 36, 36)  # 6 x 6 tokens
    heat = token_attention_map(attn, config.local_tokens)
    assert heat.shape == (2, 6, 6)
    torch.testing.assert_close(heat.sum(dim=(1, 2)), torch.full((2,), 36.0))  # 36 queries
    assert len(net.encoder.blocks) == config.local_layers


def _global_inputs(config, v=5):
    g = torch.Generator().manual_seed(3)
    s = config.crop_pixels
    feats = torch.randn(2, v, config.feature_channels, s, s, generator=g)
    poses = torch.randn(2, v, 3, generator=g) * 10
    valid = torch.tensor([[True, True, True, False, False], [True, False, False, False, False]])
    return feats, poses, valid


def test_key_padding_mask_really_masks():
    net = GlobalTransformer(TINY).eval()
    feats, poses, valid = _global_inputs(TINY)
    with torch.no_grad():
        out = net(feats, poses, valid)
        feats2, poses2 = feats.clone(), poses.clone()
        feats2[~valid] = torch.randn_like(feats2[~valid]) * 100  # change every padded token
        poses2[~valid] = 7.0
        out2 = net(feats2, poses2, valid)
        unmasked = net(feats2, poses2, torch.ones_like(valid))
    torch.testing.assert_close(out[valid], out2[valid])  # real vehicles: unchanged
    torch.testing.assert_close(out2[~valid], feats2[~valid])  # padding: nothing added
    assert (unmasked[valid] - out2[valid]).abs().max() > 1e-3  # without the mask they leak


def test_global_transformer_adds_one_vector_per_vehicle():
    net = GlobalTransformer(TINY).eval()
    feats, poses, valid = _global_inputs(TINY)
    with torch.no_grad():
        delta = net(feats, poses, valid) - feats  # (B, V, C, S, S)
    # Broadcast residual: constant over the crop for every (vehicle, channel).
    spread = delta.amax(dim=(-2, -1)) - delta.amin(dim=(-2, -1))
    assert spread.max() < 1e-5
    assert len(net.encoder.blocks) == TINY.global_layers
