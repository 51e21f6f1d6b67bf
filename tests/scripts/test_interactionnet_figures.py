"""scripts/interactionnet_figures.py and agents/interactionnet/fig4.py: both PNGs from a
few ticks of a tiny checkpoint, the Fig. 4 map against a direct call of the first encoder
layer, the crop geometry, CLI errors."""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from agents.interactionnet import checkpoint as ckpt
from agents.interactionnet import fig4
from agents.interactionnet.config import CPU
from agents.interactionnet.model import InteractionNet

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "interactionnet_figures.py"
_spec = importlib.util.spec_from_file_location("interactionnet_figures", _PATH)
figs = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = figs  # dataclasses look their module up by name
_spec.loader.exec_module(figs)

TINY = replace(CPU, name="tiny", image_hw=(16, 24), x_range=(-8.0, 24.0), y_range=(-16.0, 16.0),
               crop_pixels=12, crop_size_m=24.0, crop_rear_m=3.0, num_waypoints=8,
               embed_dim=64, transformer_dropout=0.0, max_others=4, crop_jitter_m=0.0,
               crop_jitter_deg=0.0)
"""64 x 64 pillars, 12 px crops (2 px per token), 8 waypoints."""


@pytest.fixture(autouse=True)
def _one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def tiny_ckpt(tmp_path_factory):
    path = tmp_path_factory.mktemp("ckpt") / "tiny.pt"
    torch.manual_seed(0)
    model = InteractionNet(TINY)
    ckpt.save(path, {"config": ckpt.config_to_dict(TINY), "model": model.state_dict(),
                     "stage": "joint", "epoch": 1})
    return path


@pytest.fixture(scope="module")
def result(tiny_ckpt, tmp_path_factory):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("figs")
    yield figs.make_figures(figs.FigureOptions(checkpoint=str(tiny_ckpt), at_seconds=0.0,
                                               max_seconds=1.0, out=out))
    torch.set_num_threads(threads)


def test_main_writes_both_figures(tiny_ckpt, tmp_path, capsys):
    out = tmp_path / "figs"
    rc = figs.main(["--checkpoint", str(tiny_ckpt), "--at-seconds", "0.1", "--max-seconds", "1",
                    "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == [figs.FIG4_NAME, figs.FIG5_NAME]
    img4 = cv2.imread(str(out / figs.FIG4_NAME))
    img5 = cv2.imread(str(out / figs.FIG5_NAME))
    assert img4.shape == (288 + 56, 2 * 288 + 86, 3)  # two 288 px panels, titles, colour bar
    assert img5.shape == (figs.FIG5_LAYOUT.height, figs.FIG5_LAYOUT.width, 3)
    text = capsys.readouterr().out
    assert "t=0.10 s" in text and "attention sum 36.000" in text and "'stage': 'joint'" in text


def test_attention_map_is_the_first_layer_summed_over_queries(tiny_ckpt, result):
    res = result
    assert res.capture.state.t == 0.0 and res.attention.shape == (6, 6)
    # The same input through a fresh model; catch the ego crop entering the local transformer.
    model, _ = ckpt.load_model(tiny_ckpt)
    crops = []
    model.jpp.local.register_forward_pre_hook(lambda mod, args: crops.append(args[0]))
    with torch.no_grad():
        model(res.capture.batch)
        local = model.jpp.local
        ego = crops[0][:1]  # (1, C, S, S): the ego is vehicle 0 of the only sample
        tokens = local.tokenize(ego).flatten(2).transpose(1, 2) + local.pos  # (1, 36, d)
        block = local.encoder.blocks[0]
        h = block.ln_1(tokens)
        _, w = block.attn(h, h, h, need_weights=True, average_attn_weights=True)  # (1, 36, 36)
    np.testing.assert_allclose(w.sum(-1).numpy(), 1.0, atol=1e-5)  # each query sums to 1
    expected = w[0].sum(0).view(6, 6).double().numpy()  # attention each key token receives
    np.testing.assert_allclose(res.attention, expected, atol=1e-5)
    assert res.attention.sum() == pytest.approx(36.0, abs=1e-4)
    assert res.attention.min() > 0.0


def test_vehicles_in_crop_by_hand(result):
    from harness.world.state import ActorClass, ActorTable

    # Ego at the origin facing world +y (north): forward = +y, right = +x. TINY's crop spans
    # forward -3 .. 21 m and right -12 .. 12 m.
    state = result.capture.state
    ego = replace(state.ego, x=0.0, y=0.0, yaw=np.pi / 2)
    xy = [(5.0, 10.0), (-13.0, 0.0), (0.0, -4.0), (0.0, 20.9), (1.0, 1.0), (-2.0, 3.0)]
    cls = [ActorClass.VEHICLE, ActorClass.VEHICLE, ActorClass.VEHICLE, ActorClass.BICYCLE,
           ActorClass.PEDESTRIAN, ActorClass.PARKED]
    speed = np.array([5.0, 5.0, 5.0, 3.0, 1.5, 0.0])
    n = len(xy)
    x, y = np.array(xy).T
    actors = ActorTable(np.arange(1, n + 1), np.array([int(c) for c in cls], np.int8), x, y,
                        np.zeros(n), np.zeros(n), speed, np.zeros(n), np.zeros(n),
                        np.full(n, 4.5), np.full(n, 2.0), np.full(n, 1.5))
    crafted = replace(state, ego=ego, actors=actors)
    assert figs.vehicles_in_crop(crafted, TINY) == 3  # (5, 10), (0, 20.9) and the parked car
    assert figs.vehicles_in_crop(crafted, TINY, figs.MOVING_MPS) == 2


def test_crop_panel_geometry():
    # Ego at the origin: middle column, crop_rear_m (3 of 24 m) above the bottom edge.
    col, row = fig4.crop_px(np.array([0.0, 0.0]), TINY, 240)
    assert col == pytest.approx(120.0) and row == pytest.approx(240 * (1 - 3.0 / 24.0))
    # A forward / right point: 1 m = 10 px here.
    col, row = fig4.crop_px(np.array([5.0, -4.0]), TINY, 240)
    assert (col, row) == (pytest.approx(80.0), pytest.approx(160.0))
    # A BEV cell at ego (x=11, y=5) m lands where crop_px puts (11, 5) in the resampled crop.
    (x0, x1), (y0, y1) = TINY.x_range, TINY.y_range
    res = TINY.pillar_size
    prob = torch.zeros(3, round((x1 - x0) / res), round((y1 - y0) / res))
    i, j = int((x1 - 11.0) / res), int((5.0 - y0) / res)
    prob[0, i, j] = 1.0
    crop = fig4.crop_bev(prob, TINY, 240)[0]
    r, c = np.unravel_index(int(crop.argmax()), crop.shape)
    cx, cy = fig4.crop_px(np.array([x1 - (i + 0.5) * res, y0 + (j + 0.5) * res]), TINY, 240)
    assert abs(c + 0.5 - cx) <= 5 and abs(r + 0.5 - cy) <= 5  # within one 0.5 m cell


def test_segmentation_colours():
    prob = torch.zeros(3, 1, 4)
    prob[0, 0, 1] = prob[1, 0, 2] = prob[2, 0, 3] = 0.9
    prob[0, 0, 2] = 0.9  # lane line drawn over road
    img = fig4.segmentation_image(prob)
    pal = fig4.PAPER_PALETTE
    assert [tuple(p) for p in img[0]] == [pal.background[::-1], pal.road[::-1],
                                          pal.lane_line[::-1], pal.unavailable[::-1]]


@pytest.mark.parametrize("args, words", [
    (["--checkpoint", "{tmp}/missing.pt"], "does not exist"),
    (["--checkpoint", "{ckpt}", "--route-id", "99"], "unknown route id"),
    (["--checkpoint", "{ckpt}", "--suite", "nope"], "unknown suite"),
    (["--checkpoint", "{ckpt}", "--bogus"], "unrecognized arguments"),
    (["--checkpoint", "{ckpt}", "--at-seconds", "5", "--max-seconds", "0.2"],
     "no model tick at or after 5 s"),
])
def test_cli_errors_are_one_line_exit_2(tiny_ckpt, tmp_path, capsys, args, words):
    out = tmp_path / "figs"
    argv = [a.format(tmp=tmp_path, ckpt=tiny_ckpt) for a in args] + ["--out", str(out)]
    assert figs.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "Traceback" not in err
    assert not out.exists()  # nothing half-written


def test_ablation_without_local_transformer_is_refused(tmp_path, capsys):
    cfg = replace(TINY, use_local_transformer=False)
    path = tmp_path / "abl.pt"
    ckpt.save(path, {"config": ckpt.config_to_dict(cfg),
                     "model": InteractionNet(cfg).state_dict()})
    assert figs.main(["--checkpoint", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "no local transformer" in capsys.readouterr().err
