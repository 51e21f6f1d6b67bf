"""Recovery data: steering perturbations, shifted twins and their futures, end to end."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.collect.augment import TWIN_INDEX_OFFSET, AugmentConfig, Augmenter, shifted_ego
from harness.collect.cli import main
from harness.collect.futures import FutureBuffer, Snapshot, futures
from harness.collect.perturb import PerturbConfig, Perturber
from harness.collect.sample import random_frame
from harness.collect.storage import read_index, read_manifest
from harness.world.state import ActorTable, EgoState, WorldState


def _ego(x=0.0, y=0.0, yaw=0.0, speed=8.0) -> EgoState:
    return EgoState(x, y, 0.0, yaw, speed, 0.0, 0.0, 0.0, 0.0, 4.8, 2.0, 1.5, None)


def _state(ego, actors_xy=()) -> WorldState:
    actors = ActorTable.empty()
    if len(actors_xy):
        xy = np.asarray(actors_xy, float).reshape(-1, 2)
        n = len(xy)
        z = np.zeros(n)
        actors = ActorTable(np.arange(n, dtype=np.int64), np.zeros(n, np.int8), xy[:, 0],
                            xy[:, 1], z, z, z, z, z, z + 4.8, z + 2.0, z + 1.5)
    return WorldState(0.0, 0, ego, actors, {}, (), "town01")


# ---------------------------------------------------------------- perturbations
def test_perturbation_is_a_triangle_on_the_held_steer():
    cfg = PerturbConfig(every_s=5.0, first_s=1.0, duration_s=(1.0, 1.0), peak_steer=(0.2, 0.2))
    p = Perturber(cfg, seed=3)
    assert not p.update(0.5, 8.0) and p.steer(0.3) == 0.3  # before first_s: untouched
    assert p.update(1.0, 8.0)
    assert p.steer(0.1) == pytest.approx(0.1)  # held at 0.1, offset 0 at the start
    p.update(1.5, 8.0)
    assert abs(p.steer(-0.9) - 0.1) == pytest.approx(0.2)  # peak, on the held 0.1
    p.update(1.75, 8.0)
    assert abs(p.steer(0.0) - 0.1) == pytest.approx(0.1)
    assert not p.update(2.0, 8.0) and p.steer(0.4) == 0.4  # ended: the agent steers again
    assert 2.0 + 2.5 <= p.next_start <= 2.0 + 7.5 and p.count == 1


def test_perturbation_waits_for_speed_and_clips():
    cfg = PerturbConfig(first_s=0.0, duration_s=(1.0, 1.0), peak_steer=(1.0, 1.0))
    p = Perturber(cfg, seed=0)
    assert not p.update(0.0, 1.0) and not p.update(3.0, 2.9)  # below min_speed (3 m/s)
    assert p.update(3.05, 3.0) and p.start == 3.05
    p.update(3.55, 3.0)
    assert p.steer(0.9 * (1 if p.peak > 0 else -1)) in (1.0, -1.0)


def test_perturbations_are_deterministic_in_the_seed():
    def schedule(seed):
        p = Perturber(PerturbConfig(), seed)
        return [round(p.steer(0.0), 9) for t in np.arange(0, 60, 0.05) if p.update(t, 8.0)
                or True]
    assert schedule(7) == schedule(7) and schedule(7) != schedule(8)


def test_perturb_config_rejects_nonsense():
    with pytest.raises(ValueError):
        PerturbConfig(duration_s=(2.0, 1.0))


# ---------------------------------------------------------------- twins
def test_shifted_ego_moves_left_of_its_heading():
    # Facing north (+y), "left" is west (-x); the turn adds to the yaw.
    e = shifted_ego(_ego(10.0, 5.0, math.pi / 2), lateral_m=1.5, yaw_rad=0.1)
    assert (e.x, e.y) == pytest.approx((8.5, 5.0)) and e.yaw == pytest.approx(math.pi / 2 + 0.1)
    assert e.speed == 8.0 and e.length == 4.8


def test_twins_respect_probability_speed_and_clearance():
    always = Augmenter(AugmentConfig(probability=1.0), seed=1)
    twins = [always.twin(_state(_ego())) for _ in range(50)]
    offsets = [math.hypot(t.ego.x, t.ego.y) for t in twins]
    assert all(0.5 <= o <= 2.0 + 1e-9 for o in offsets)
    assert {np.sign(t.ego.y) for t in twins} == {-1.0, 1.0}  # both sides
    assert all(abs(t.ego.yaw) <= math.radians(10) + 1e-9 for t in twins)
    assert always.twin(_state(_ego(speed=1.0))) is None  # below min_speed
    assert always.twin(_state(_ego(), [[0.0, 2.5]])) is None  # too close to an actor
    assert always.twin(_state(_ego(), [[30.0, 0.0]])) is not None
    never = Augmenter(AugmentConfig(probability=0.0), seed=1)
    assert all(never.twin(_state(_ego())) is None for _ in range(20))


def test_twin_draws_do_not_depend_on_earlier_frames():
    a, b = Augmenter(AugmentConfig(), 5), Augmenter(AugmentConfig(), 5)
    a.twin(_state(_ego(speed=0.0)))  # no twin, but the draws are made
    b.twin(_state(_ego()))
    ta, tb = a.twin(_state(_ego())), b.twin(_state(_ego()))
    assert (ta is None) == (tb is None) and (ta is None or ta.ego == tb.ego)


def _snap(ego):
    return Snapshot(np.asarray(ego, float), np.zeros(0, np.int64), np.zeros((0, 2)))


def test_twin_future_fades_back_onto_the_recorded_path():
    # Recorded: east at 2 m per step from the origin. Twin: 1 m left (north), same yaw.
    snaps = [_snap([2.0 * k, 0.0, 0.0]) for k in range(5)]
    ego, valid, _, _ = futures(snaps, np.zeros(0, np.int64), 4, pose=np.array([0.0, 1.0, 0.0]),
                               recover_m=4.0)
    # World path: (2, 0.5), (4, 0), (6, 0), (8, 0); seen from (0, 1) facing east (y right).
    np.testing.assert_allclose(ego, [[2, 0.5], [4, 1], [6, 1], [8, 1]], atol=1e-6)
    assert valid.all()
    same, _, _, _ = futures(snaps, np.zeros(0, np.int64), 4)
    np.testing.assert_allclose(same, [[2, 0], [4, 0], [6, 0], [8, 0]], atol=1e-6)


def test_buffer_completes_twins_and_skips_empty_frame_times():
    buf = FutureBuffer(horizon=2, recover_m=100.0)
    frame = random_frame(seed=0, index=0, horizon=2, n_boxes=1)
    twin = random_frame(seed=1, index=TWIN_INDEX_OFFSET, horizon=2, n_boxes=1)
    twin = type(twin)(**{**twin.__dict__, "ego_pose": np.array([0.0, 1.0, 0.0])})
    out = buf.push([frame], _snap([0.0, 0.0, 0.0]), [twin])
    out += buf.push([], _snap([1.0, 0.0, 0.0]))  # a frame time with no sample
    assert [s.index for s in buf.waiting()] == [0, TWIN_INDEX_OFFSET]
    out += buf.push([], _snap([2.0, 0.0, 0.0]))
    assert [s.index for s in out] == [0, TWIN_INDEX_OFFSET] and not buf.flush()
    np.testing.assert_allclose(out[0].ego_future, [[1, 0], [2, 0]], atol=1e-6)
    # 1 m left of the path, the shift fading over 100 m: the future runs nearly parallel to
    # the path, 0.01 m to the right per metre of it.
    np.testing.assert_allclose(out[1].ego_future, [[1, 0.01], [2, 0.02]], atol=1e-6)


# ---------------------------------------------------------------- ib-collect
def _collect(out, *extra):
    with pytest.raises(SystemExit) as e:
        main(["--suite", "smoke", "--route-ids", "0", "--out", str(out), "--horizon", "8",
              "--quiet", *extra])
    return e.value.code


def test_augment_writes_shifted_twins(tmp_path):
    out = tmp_path / "aug"
    assert _collect(out, "--max-frames", "24", "--augment") == 0
    m = read_manifest(out)
    entry = m["routes"]["0"]
    assert m["augment"]["probability"] == 0.5 and m["perturb"] is None
    df = read_index(out)
    twins = df[df["index"] >= TWIN_INDEX_OFFSET]
    assert entry["twins"] == len(twins) > 0 and entry["frames"] == len(df) == 24 + len(twins)
    frames = df.set_index("index")
    for _, t in twins.iterrows():
        f = frames.loc[t["index"] - TWIN_INDEX_OFFSET]
        assert t["t"] == f["t"] and t["speed"] == f["speed"]
        d = math.hypot(t["ego_x"] - f["ego_x"], t["ego_y"] - f["ego_y"])
        assert 0.5 - 1e-6 <= d <= 2.0 + 1e-6
    assert _collect(out, "--max-frames", "24") == 2  # no --augment: refuses to resume


def test_recovery_drops_the_frames_whose_horizon_is_perturbed(tmp_path):
    out = tmp_path / "rec"
    assert _collect(out, "--max-frames", "48", "--recovery", "--recovery-every", "2") == 0
    entry = read_manifest(out)["routes"]["0"]
    assert entry["perturbations"] >= 1 and entry["dropped"] >= 8  # a horizon and more
    if not entry["collided"]:
        assert entry["frames"] + entry["dropped"] == 48
    df = read_index(out)
    assert len(df) == entry["frames"] and df["index"].is_unique


def test_recovery_every_needs_recovery(tmp_path, capsys):
    assert _collect(tmp_path / "never", "--recovery-every", "5") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--recovery-every needs --recovery" in err[0]
    assert not (tmp_path / "never").exists()
