"""ib-train: the three stages, freezing, checkpoints (weights_only), resume, errors."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from agents.interactionnet import checkpoint as ckpt
from agents.interactionnet.config import Ablation, ablation
from agents.interactionnet.model import InteractionNet
from agents.interactionnet.train import (
    ORDER,
    Stage,
    TrainSettings,
    main,
    set_mode,
    stage_parameters,
    train,
)
from harness.collect.synthetic import write_random_collection


@pytest.fixture
def data(tmp_path):
    root = tmp_path / "data"
    write_random_collection(root, (3, 3))
    return root


def _settings(stages=ORDER, epochs=(1, 1, 1)):
    return TrainSettings(
        stages=stages, epochs=epochs, batch_size=2, val_fraction=0.5, max_batches=1, threads=1
    )


def test_jpp_stage_freezes_perception(tiny):
    model = InteractionNet(tiny)
    params = stage_parameters(model, Stage.JPP)
    assert {id(p) for p in params} == {id(p) for p in model.jpp_parameters()}
    assert not any(p.requires_grad for p in model.perception_parameters())
    set_mode(model, Stage.JPP, True)
    assert model.jpp.training and not model.backbone.training and not model.pillars.training
    assert len(stage_parameters(model, Stage.JOINT)) == len(list(model.parameters()))


def test_three_stages_save_weights_only_checkpoints(tiny, data, tmp_path):
    out = tmp_path / "run"
    final = train(tiny, data, out, _settings(), quiet=True)
    for name in ("perception.pt", "jpp.pt", "joint.pt", "last.pt", "log.csv"):
        assert (out / name).is_file()
    raw = torch.load(final, weights_only=True)  # plain containers + tensors only
    assert raw["stages_done"] == ["perception", "jpp", "joint"] and "optimizer" not in raw
    assert raw["manifest"]["suite"] == "random" and raw["manifest"]["val_routes"] == ["1"]
    model, meta = ckpt.load_model(final)
    assert model.config == tiny and not model.training
    assert [h["stage"] for h in meta["history"]] == ["perception", "jpp", "joint"]
    # Stage 2 did not touch perception (weights and BatchNorm statistics).
    per = torch.load(out / "perception.pt", weights_only=True)["model"]
    jpp = torch.load(out / "jpp.pt", weights_only=True)["model"]
    for k, v in per.items():
        if not k.startswith("jpp."):
            assert torch.equal(v, jpp[k]), k
    assert any(not torch.equal(per[k], jpp[k]) for k in per if k.startswith("jpp."))


def test_resume_continues_the_epoch_count(tiny, data, tmp_path):
    out = tmp_path / "run"
    train(tiny, data, out, _settings((Stage.PERCEPTION,), (1,)), quiet=True)
    train(tiny, data, out, _settings((Stage.PERCEPTION,), (2,)), resume=True, quiet=True)
    meta = ckpt.load(out / "last.pt")
    assert [h["epoch"] for h in meta["history"]] == [1, 2] and meta["step"] == 2
    lr = meta["optimizer"]["param_groups"][0]["lr"]
    assert lr == pytest.approx(3e-4)  # StepLR: halves after 3 epochs, not yet


def test_drop_light_stops_trains_on_the_rest_and_is_a_resume_key(tiny, tmp_path):
    root = tmp_path / "lights"  # even frames: a red light 5 m ahead; odd: no hazard
    write_random_collection(root, (5, 5), hazard=lambda r, i: (
        (1, 0, 5.0) if i % 2 == 0 else (0, -1, float("inf"))))
    out = tmp_path / "run"
    drop = replace(_settings((Stage.PERCEPTION,), (1,)), drop_light_stops=True, max_batches=None)
    train(tiny, root, out, drop, quiet=True)
    meta = ckpt.load(out / "last.pt")
    assert meta["train"]["drop_light_stops"] is True
    assert meta["history"][0]["step"] == 1  # 2 odd frames with a full future, batch 2
    with pytest.raises(ckpt.CheckpointError, match="drop-light-stops"):
        train(tiny, root, out, replace(drop, drop_light_stops=False, epochs=(2,)),
              resume=True, quiet=True)


@pytest.mark.parametrize("variant", [Ablation.I, Ablation.II, Ablation.III])
def test_an_ablation_starts_from_the_full_models_perception(tiny, data, tmp_path, variant):
    out = tmp_path / "full"
    train(tiny, data, out, _settings((Stage.PERCEPTION,), (1,)), quiet=True)
    full = ckpt.load(out / "perception.pt")["model"]
    config = ablation(tiny, variant)
    model = ckpt.load_variant(out / "perception.pt", config)
    own = model.state_dict()
    assert model.config == config
    for k, v in own.items():  # every weight of the ablation comes from the full model
        assert k in full and torch.equal(v, full[k]), k
    gone = {k.split(".")[1] for k in full if k not in own}
    assert gone == {"I": {"local"}, "II": {"global_"}, "III": {"local", "global_"}}[variant.value]
    back = ckpt.load_variant(out / "perception.pt", tiny)  # and the full model from itself
    assert all(torch.equal(v, full[k]) for k, v in back.state_dict().items())


def test_a_run_from_init_carries_its_lineage(tiny, data, tmp_path):
    full = tmp_path / "full"
    train(tiny, data, full, _settings((Stage.PERCEPTION,), (1,)), quiet=True)
    out = tmp_path / "I"
    train(ablation(tiny, Ablation.I), data, out, _settings((Stage.JPP,), (1,)), quiet=True,
          init=full / "perception.pt")
    meta = ckpt.load(out / "jpp.pt")
    assert meta["stages_done"] == ["perception", "jpp"] and meta["step"] == 2
    assert [(h["stage"], h.get("init")) for h in meta["history"]] == [
        ("perception", str(full / "perception.pt")), ("jpp", None)]


def test_init_refuses_another_preset(tiny, data, tmp_path):
    out = tmp_path / "full"
    train(tiny, data, out, _settings((Stage.PERCEPTION,), (1,)), quiet=True)
    with pytest.raises(ckpt.CheckpointError, match="another config"):
        ckpt.load_variant(out / "perception.pt", replace(tiny, embed_dim=tiny.embed_dim * 2))
    # a loss-only field may differ: the weights are the same, the next stage weights its loss
    lav = replace(tiny, plan_branch_weights=(5.0, 5.0, 5.0, 1.0, 1.0, 1.0),
                  branch_plan_weight=1.0)
    model = ckpt.load_variant(out / "perception.pt", lav)
    assert model.config == lav


def test_cli_runs_a_stage_and_refuses_a_corrupt_checkpoint(data, tmp_path, capsys):
    out = tmp_path / "cli"
    with pytest.raises(SystemExit) as e:
        main(
            [
                "--stage",
                "perception",
                "--data",
                str(data),
                "--preset",
                "cpu",
                "--epochs",
                "1",
                "--max-batches",
                "1",
                "--batch-size",
                "1",
                "--out",
                str(out),
                "--quiet",
                "--threads",
                "1",
                "--lidar-sweeps",
                "3",
            ]
        )
    assert e.value.code == 0 and (out / "model.pt").is_file()
    config = ckpt.load(out / "model.pt")["config"]  # LAV's temporal LiDAR, as an option
    assert (config["name"], config["lidar_sweeps"], config["lidar_raw_dim"]) == ("cpu-s3", 3, 7)
    assert list(config["plan_branch_weights"]) == [1.0] * 6  # uniform unless asked
    assert config["branch_plan_weight"] == 0.0  # the paper's refined-plan loss alone
    (out / "last.pt").write_bytes(b"garbage")
    with pytest.raises(SystemExit) as e:
        main(["--stage", "perception", "--data", str(data), "--out", str(out), "--resume"])
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and "corrupt" in err[0]


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--stage", "jpp"], "perception.pt does not exist"),
        (["--stage", "all", "--epochs", "1,2"], "need 3 positive"),
        (["--stage", "perception", "--resume"], "last.pt does not exist"),
        (["--stage", "perception", "--lidar-sweeps", "0"], "give 1 to 8 slices"),
        (["--stage", "perception", "--plan-branch-weights", "5", "5", "5", "1", "1", "0"],
         "give 6 weights > 0"),
        (["--stage", "perception", "--branch-plan-weight", "-1"], "give a weight >= 0"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(data, tmp_path, capsys, argv, words):
    with pytest.raises(SystemExit) as e:
        main([*argv, "--data", str(data), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and words in err[0]


def test_missing_data_dir_is_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["--stage", "perception", "--data", str(tmp_path / "nope")])
    assert e.value.code == 2 and "not a directory" in capsys.readouterr().err
