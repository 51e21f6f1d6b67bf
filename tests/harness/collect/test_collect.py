"""ib-collect end to end: collect a short route, load it, train each stage, drive the agent.

The smoke version records 12 frames (3 s) of smoke route 0 with an 8-step horizon (the
tiny model's T); the slow version records a whole smoke route.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import torch

from agents.interactionnet.agent import DEFAULT_DET_MIN_SCORE, InteractionNetAgent
from agents.interactionnet.config import CPU
from agents.interactionnet.dataset import InteractionNetDataset, camera_projections, collate_fn
from agents.interactionnet.train import ORDER, TrainSettings, train
from harness.collect.cli import main
from harness.collect.manifest import check_resumable
from harness.collect.storage import ShardCache, read_index, read_manifest
from harness.sensors.semantic import SemanticClass

TINY = replace(CPU, name="tiny", image_hw=(16, 24), x_range=(-8.0, 24.0), y_range=(-16.0, 16.0),
               crop_pixels=12, crop_size_m=24.0, crop_rear_m=3.0, num_waypoints=8,
               embed_dim=64, transformer_dropout=0.0, max_others=4)


@pytest.fixture(scope="module")
def collected(tmp_path_factory):
    out = tmp_path_factory.mktemp("collect") / "smoke"
    torch.set_num_threads(1)
    with pytest.raises(SystemExit) as e:
        main(["--suite", "smoke", "--route-ids", "0", "--out", str(out), "--max-frames", "12",
              "--horizon", "8", "--frames-per-shard", "5", "--quiet"])
    assert e.value.code == 0
    return out


def test_manifest_index_and_shards(collected):
    m = read_manifest(collected)
    assert m["suite"] == "smoke" and m["agent"] == "expert" and m["horizon"] == 8
    assert m["navigator"] is None  # the default command rule
    assert m["routes"]["0"]["status"] == "complete" and m["routes"]["0"]["truncated"]
    assert m["counts"]["frames"] == 12 and m["counts"]["routes"] == 1
    df = read_index(collected)
    assert len(df) == 12 and df["shard"].nunique() == 3  # 5 + 5 + 2 frames
    np.testing.assert_allclose(np.diff(df["t"]), 0.25)  # 4 Hz
    assert list(df["future_steps"]) == [8] * 4 + [7, 6, 5, 4, 3, 2, 1, 0]
    assert not list((collected / "routes").glob(".*"))


def test_rerun_resumes_without_recollecting(collected, capsys):
    before = (collected / "index.csv").read_text()
    with pytest.raises(SystemExit) as e:
        main(["--suite", "smoke", "--route-ids", "0", "--out", str(collected), "--max-frames",
              "12", "--horizon", "8", "--frames-per-shard", "5", "--quiet"])
    out = capsys.readouterr().out
    assert e.value.code == 0 and "this run 0 frames" in out
    assert "1/1 routes of this run complete; the collection holds 1 routes" in out
    assert (collected / "index.csv").read_text() == before


def test_hold_turns_is_a_recorded_resume_key(tmp_path, capsys):
    out = tmp_path / "held"
    args = ["--suite", "smoke", "--route-ids", "0", "--out", str(out), "--max-frames", "4",
            "--horizon", "2", "--quiet"]
    with pytest.raises(SystemExit) as e:
        main([*args, "--hold-turns"])
    assert e.value.code == 0 and read_manifest(out)["navigator"] == {"hold_turns": True}
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(args)  # the labels' rule may not change within a collection
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and "different navigator" in err[0]


def test_world_is_a_recorded_resume_key_and_v1_reads_as_before(tmp_path, collected, capsys):
    m = read_manifest(collected)
    assert m["world"] is None  # v1
    check_resumable({k: v for k, v in m.items() if k != "world"}, m, collected)  # before --world
    out = tmp_path / "v2"
    args = ["--suite", "smoke", "--route-ids", "0", "--out", str(out), "--max-frames", "4",
            "--horizon", "2", "--quiet"]
    with pytest.raises(SystemExit) as e:
        main([*args, "--world", "v2"])
    assert e.value.code == 0 and read_manifest(out)["world"] == "v2"
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(args)  # v1 may not resume a v2 collection
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and "different world" in err[0]


def test_telephoto_is_recorded_last_and_the_model_still_reads_three_cameras(tmp_path, collected):
    from agents.interactionnet.light import LightConfig, light_input
    from agents.interactionnet.light_train import read_frames

    out = tmp_path / "tel"
    with pytest.raises(SystemExit) as e:
        main(["--suite", "smoke", "--route-ids", "0", "--out", str(out), "--max-frames", "4",
              "--horizon", "8", "--telephoto", "--quiet"])
    assert e.value.code == 0
    ids = [s["id"] for s in read_manifest(out)["sensors"] if s["type"] == "sensor.camera.rgb"]
    assert ids == ["rgb_left", "rgb_front", "rgb_right", "tel_rgb"]
    row = read_index(out).iloc[0]
    f = ShardCache(out).read(row["shard"], "0", int(row["index"]))
    assert [im.shape for im in f.rgb] == [(160, 320, 3)] * 3 + [(288, 480, 3)]
    ds = InteractionNetDataset(out, TINY, require_full_future=False)
    plain = InteractionNetDataset(collected, TINY, require_full_future=False)
    assert ds[0].images.shape == plain[0].images.shape  # (3, 3, H, W): no fourth camera
    assert torch.equal(ds.projections, plain.projections)
    frames = read_frames([str(out)])
    assert len(frames.jpeg) == len(frames.group) == len(read_index(out))
    assert light_input(f.rgb[3], LightConfig()).shape == (3, 160, 480)
    with pytest.raises(ValueError, match="collect with ib-collect --telephoto"):
        read_frames([str(collected)])


def test_changed_settings_refuse_to_resume(collected, capsys):
    with pytest.raises(SystemExit) as e:
        main(["--suite", "smoke", "--route-ids", "0", "--out", str(collected), "--horizon", "20"])
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and "different horizon" in err[0]


def test_frames_are_consistent(collected):
    df = read_index(collected)
    row = df.iloc[6]
    f = ShardCache(collected).read(row["shard"], "0", int(row["index"]))
    # The expert drives forward along a straight road: its future is ahead of it.
    assert (np.diff(f.ego_future[f.ego_future_valid, 0]) >= -1e-3).all()
    # The ego's recorded future matches the index's later poses.
    later = df.iloc[7]
    c, s = np.cos(row["ego_yaw"]), np.sin(row["ego_yaw"])
    dx, dy = later["ego_x"] - row["ego_x"], later["ego_y"] - row["ego_y"]
    np.testing.assert_allclose(f.ego_future[0], [c * dx + s * dy, s * dx - c * dy], atol=1e-4)
    # PointPainting geometry: LiDAR points on vehicle boxes project onto vehicle pixels.
    proj = camera_projections(read_manifest(collected)["sensors"], f.semantic[0].shape).numpy()
    pts = f.lidar[f.lidar[:, 2] > 0.3].astype(float)
    on_box = np.zeros(len(pts), bool)
    for x, y, yaw, length, width in f.box[f.box_cls != 1]:
        d = pts[:, :2] - (x, y)
        u = d[:, 0] * np.cos(yaw) + d[:, 1] * np.sin(yaw)
        v = -d[:, 0] * np.sin(yaw) + d[:, 1] * np.cos(yaw)
        on_box |= (np.abs(u) <= length / 2 + 0.1) & (np.abs(v) <= width / 2 + 0.1)
    hits = total = 0
    for k, sem in enumerate(f.semantic):
        uvw = np.c_[pts[on_box, :3], np.ones(on_box.sum())] @ proj[k].T
        ok = uvw[:, 2] > 0.1
        col = np.floor(uvw[ok, 0] / uvw[ok, 2]).astype(int)
        r = np.floor(uvw[ok, 1] / uvw[ok, 2]).astype(int)
        seen = (col >= 0) & (col < sem.shape[1]) & (r >= 0) & (r < sem.shape[0])
        hits += int((sem[r[seen], col[seen]] == SemanticClass.VEHICLE).sum())
        total += int(seen.sum())
    assert total > 50 and hits / total > 0.8


def test_train_each_stage_then_drive(collected, tmp_path):
    ds = InteractionNetDataset(collected, TINY)
    assert len(ds) == 4  # frames with the full 8-step future
    batch, targets = collate_fn(ds)([ds[0], ds[1]])
    assert batch.images.shape == (2, 3, 3, 16, 24) and targets.ego_future.shape == (2, 8, 2)
    settings = TrainSettings(stages=ORDER, epochs=(1, 1, 1), batch_size=2, val_fraction=0.0,
                             max_batches=1, threads=1)
    final = train(TINY, collected, tmp_path / "run", settings, quiet=True)
    raw = torch.load(final, weights_only=True)
    assert raw["manifest"]["suite"] == "smoke" and raw["manifest"]["counts"]["frames"] == 12
    assert raw["manifest"]["navigator"] is None
    conf = tmp_path / "agent.json"
    conf.write_text(json.dumps({"checkpoint": str(final), "model_every": 1}))
    agent = InteractionNetAgent()
    agent.setup(str(conf))
    # The agent drives with its own detection floors; everything else is the trained config.
    assert agent.config == replace(TINY, det_min_score=DEFAULT_DET_MIN_SCORE)
    assert agent.checkpoint["stages_done"] == [s.value for s in ORDER]
    _drive(agent, ticks=3)
    assert len(agent.model_ms) == 3


def _drive(agent, ticks):
    from harness.runner.plan import gps_plan, world_plan
    from harness.sensors.gnss import world_to_gnss
    from harness.sensors.rig import SensorRig
    from harness.world.world import World
    from routes import load_suite

    route = load_suite("smoke").routes[0]
    world = World()
    state = world.reset(route, route.seed)
    rig = SensorRig(agent.sensors(), world.map, route.weather, route.daytime, route.seed)
    plan = world_plan(world.route)
    agent.set_global_plan(
        gps_plan(plan, lambda x, y, z: dict(zip(("lat", "lon", "z"), world_to_gnss(x, y, z)))),
        plan)
    for _ in range(ticks):
        state = world.step(agent.run_step(rig.render(state), state.t))


@pytest.mark.slow
def test_whole_smoke_route(tmp_path):
    out = tmp_path / "full"
    with pytest.raises(SystemExit) as e:
        main(["--suite", "smoke", "--route-ids", "1", "--out", str(out), "--quiet"])
    assert e.value.code == 0
    m = read_manifest(out)
    entry = m["routes"]["1"]
    assert entry["status"] == "complete" and not entry["truncated"]
    df = pd.read_csv(out / "index.csv")
    assert entry["frames"] == len(df) > 100 and (df["future_steps"] == 20).sum() == len(df) - 20


@pytest.mark.parametrize("extra, words", [
    (["--suite", "nope"], "unknown suite"),
    (["--suite", "smoke", "--frames-per-second", "3"], "does not divide"),
    (["--suite", "smoke", "--route-ids", "99"], "unknown route id"),
    (["--suite", "smoke", "--agent", "no_such_agent"], "unknown agent"),
    (["--suite", "smoke", "--ray-address", "x:1"], "needs --backend ray"),
    (["--suite", "smoke", "--horizon", "0"], "must be > 0"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, extra, words):
    out = tmp_path / "never"
    with pytest.raises(SystemExit) as e:
        main([*extra, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and words in err[0] and not out.exists()


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SystemExit) as e:
        main(["--suite", "smoke", "--out", str(f)])
    assert e.value.code == 2 and "is a file" in capsys.readouterr().err
