"""The telephoto traffic-light classifier: labels, input, checkpoint, a tiny fit."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import torch

from agents.interactionnet.checkpoint import CheckpointError
from agents.interactionnet.light import (
    IGNORE_M,
    STOP_LINE_M,
    LightClassifier,
    LightConfig,
    light_input,
    light_label,
    load_light,
    save_light,
)
from agents.interactionnet.light_train import (
    LightFrames,
    hazard_group,
    main,
    predict,
    score_table,
    train,
)
from harness.collect.collector import HAZARD_STOP_M
from harness.world.layout import LightState

RED, YELLOW, GREEN = int(LightState.RED), int(LightState.YELLOW), int(LightState.GREEN)


def test_the_label_range_is_the_collectors_stop_label_range():
    assert STOP_LINE_M == HAZARD_STOP_M and IGNORE_M > STOP_LINE_M


@pytest.mark.parametrize("kind, state, distance, want", [
    (1, RED, 0.0, 1.0), (1, RED, 15.0, 1.0), (1, YELLOW, 7.0, 1.0),
    (1, RED, 15.5, math.nan), (1, YELLOW, 30.0, math.nan), (1, RED, 30.5, 0.0),
    (1, RED, -1.0, 0.0),  # past its stop line: inside the junction, go on
    (1, GREEN, 5.0, 0.0), (2, -1, 5.0, 0.0), (0, -1, math.inf, 0.0), (1, RED, math.inf, 0.0),
])
def test_light_label(kind, state, distance, want):
    got = light_label(kind, state, distance)
    assert (math.isnan(got) and math.isnan(want)) or got == want


def test_hazard_group_names():
    assert hazard_group(1, RED, 3.0, 0.1) == "light red, near, standing"
    assert hazard_group(1, GREEN, 40.0, 5.0) == "light green, far, moving"
    assert hazard_group(2, -1, 10.0, 0.0) == "stop sign, near, standing"
    assert hazard_group(0, -1, math.inf, 3.0) == "none, moving"


def test_light_input_crops_the_rows_and_turns_bgr_to_rgb():
    cfg = LightConfig()
    img = np.zeros((*cfg.image_hw, 3), np.uint8)
    img[10, 5] = (0, 0, 255)  # BGR red
    img[cfg.rows[1] + 5, 5] = 255  # below the crop
    x = light_input(img, cfg)
    assert x.shape == (3, cfg.rows[1] - cfg.rows[0], cfg.image_hw[1])
    assert x[0, 10 - cfg.rows[0], 5] == 1.0 and x[2, 10 - cfg.rows[0], 5] == 0.0
    assert float(x.sum()) == 1.0
    with pytest.raises(ValueError, match="expects 480x288"):
        light_input(np.zeros((160, 320, 3), np.uint8), cfg)


def test_checkpoint_round_trip_and_errors(tmp_path):
    model = LightClassifier().eval()
    x = torch.rand(2, 3, 160, 480)
    path = tmp_path / "light.pt"
    save_light(path, model, {"frames": 2})
    back, card = load_light(path)
    assert card == {"frames": 2} and back.config == model.config
    with torch.no_grad():
        assert torch.allclose(back(x), model(x)) and back(x).shape == (2,)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_light(tmp_path / "none.pt")
    (tmp_path / "bad.pt").write_bytes(b"\x00" * 64)
    with pytest.raises(CheckpointError, match="cannot be loaded"):
        load_light(tmp_path / "bad.pt")


def _frames(n: int, seed: int) -> LightFrames:
    """Dark telephoto images with one 5-px lamp: red at the middle (positive) or green."""
    rng = np.random.default_rng(seed)
    jpeg, label, group = [], [], []
    for i in range(n):
        img = rng.integers(20, 60, (288, 480, 3)).astype(np.uint8)
        r, c = int(rng.integers(40, 110)), int(rng.integers(200, 380))
        red = i % 2 == 0
        img[r:r + 5, c:c + 5] = (40, 40, 255) if red else (60, 255, 110)
        jpeg.append(cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].ravel())
        label.append(1.0 if red else 0.0)
        group.append("light red, near, standing" if red else "light green, near, standing")
    return LightFrames(jpeg, np.array(label, np.float32), group)


def test_a_tiny_fit_tells_a_red_lamp_from_a_green_one():
    torch.set_num_threads(1)
    frames, val = _frames(64, 0), _frames(16, 1)
    model = train(frames, LightConfig(), epochs=10, batch=8, log=lambda _: None)
    prob = predict(model, val)
    red = val.label == 1.0
    assert (prob[red] >= 0.5).sum() >= 7 and prob[~red].max() < 0.5  # unseen images
    assert prob[red].mean() - prob[~red].mean() > 0.5
    rows = score_table(val, prob)
    green_row = f"| light green, near, standing | 8 | 0.00 | {prob[~red].mean():.2f} | 0.00 |"
    red_row = (f"| light red, near, standing | 8 | 1.00 | {prob[red].mean():.2f} "
               f"| {(prob[red] >= 0.5).mean():.2f} |")
    assert rows[2:4] == [green_row, red_row]
    assert "precision 1.000 over 16 labelled frames" in rows[-1]


def test_score_table_counts_by_hand():
    frames = LightFrames([np.zeros(1, np.uint8)] * 4, np.array([1.0, 1.0, 0.0, np.nan], np.float32),
                         ["a", "a", "b", "c"])
    rows = score_table(frames, np.array([0.9, 0.2, 0.7, 0.99]))
    assert rows[2] == "| a | 2 | 1.00 | 0.55 | 0.50 |"
    assert rows[-1].strip() == ("recall 0.500 (1/2), precision 0.500 over 3 labelled frames, "
                                "threshold 0.5")


def test_main_writes_the_checkpoint_and_its_card(tmp_path, capsys):
    import json

    from harness.collect.synthetic import write_random_collection

    data = tmp_path / "tel"
    write_random_collection(data, frames_per_route=(3, 2), telephoto=True)
    out = tmp_path / "light.pt"
    assert main(["--data", str(data), "--val", str(data), "--out", str(out), "--epochs", "1",
                 "--threads", "1"]) == 0
    model, card = load_light(out)
    assert card["frames"] == 5 and card["epochs"] == 1
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["manifest"]["train_routes"] == ["0", "1"] and side["manifest"]["val_routes"] == []
    assert side["bytes"] == out.stat().st_size and side["config"]["rows"] == [0, 160]
    assert "recall" in capsys.readouterr().out
    plain = tmp_path / "plain"
    write_random_collection(plain, frames_per_route=(2,))
    assert main(["--data", str(plain), "--out", str(tmp_path / "x.pt")]) == 2
    assert "collect with ib-collect --telephoto" in capsys.readouterr().err
    assert not (tmp_path / "x.pt").exists()
