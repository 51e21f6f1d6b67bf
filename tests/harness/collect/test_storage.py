"""Round trip of the shard storage: write frames, read them back, compare."""

from __future__ import annotations

import numpy as np
import pytest

from harness.collect.sample import random_frame
from harness.collect.storage import (
    RouteWriter,
    ShardCache,
    StorageError,
    crop_lidar,
    pack_bev,
    read_hazards,
    read_index,
    rebuild_index,
    unpack_bev,
)


def _write(tmp_path, n=5, per_shard=2):
    w = RouteWriter(tmp_path, "r/1", frames_per_shard=per_shard, jpeg_quality=95)
    frames = [random_frame(seed=i, route="r/1", index=i) for i in range(n)]
    for f in frames:
        w.add(f)
    return w, frames


def test_round_trip_exact_and_tolerances(tmp_path):
    w, frames = _write(tmp_path)
    summary = w.close()
    assert summary.frames == 5 and summary.shards == 3  # 2 + 2 + 1
    assert not (tmp_path / "routes" / ".r_1.partial").exists()
    df = rebuild_index(tmp_path, ["r/1"])
    assert list(df["index"]) == [0, 1, 2, 3, 4]
    assert list(read_index(tmp_path)["shard"])[2] == "routes/r_1/shard_00001.npz"
    cache = ShardCache(tmp_path, size=2)
    for row, orig in zip(df.itertuples(), frames):
        got = cache.read(row.shard, row.route, int(row.index))
        for a, b in zip(got.semantic, orig.semantic):  # PNG: exact
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(got.bev, orig.bev)
        for a, b in zip(got.rgb, orig.rgb):  # JPEG q95 of smooth images: within a few levels
            assert a.shape == b.shape
            err = np.abs(a.astype(int) - b.astype(int))
            assert err.mean() < 2.0 and np.percentile(err, 99) <= 12
        x, y = orig.lidar[:, 0], orig.lidar[:, 1]
        inside = (x >= -10) & (x <= 70) & (y >= -40) & (y <= 40)
        assert got.lidar.dtype == np.float32 and got.lidar.shape == (inside.sum(), 4)
        # float16 keeps 11 significant bits: |error| <= |value| * 2^-11
        ref = orig.lidar[inside]
        assert (np.abs(got.lidar - ref) <= np.abs(ref) * 2.0**-11 + 1e-7).all()
        np.testing.assert_array_equal(got.agent_future_valid, orig.agent_future_valid)
        np.testing.assert_array_equal(got.agent_future, orig.agent_future)
        np.testing.assert_array_equal(got.box_id, orig.box_id)
        assert got.stop == orig.stop and got.command == orig.command
        assert got.hazard_distance == orig.hazard_distance
    cache.close()


def test_bev_packing_is_lossless():
    bev = np.random.default_rng(3).random((3, 7, 9)) > 0.5
    np.testing.assert_array_equal(unpack_bev(pack_bev(bev)), bev)


def test_lidar_crop_keeps_the_pointpillars_region():
    pts = np.array([[0, 0, 0, 1], [75, 0, 0, 1], [-11, 0, 0, 1], [5, -41, 0, 1], [69, 39, 1, .5]],
                   np.float32)
    kept = crop_lidar(pts)
    assert kept.dtype == np.float16 and kept.shape == (2, 4)


def test_abort_removes_the_partial_route(tmp_path):
    w, _ = _write(tmp_path, n=3)
    w.abort()
    assert not any((tmp_path / "routes").iterdir())


def test_corrupt_shard_is_a_storage_error(tmp_path):
    w, _ = _write(tmp_path, n=2)
    w.close()
    df = rebuild_index(tmp_path, ["r/1"])
    (tmp_path / df.shard[0]).write_bytes(b"not a zip")
    with pytest.raises(StorageError, match="cannot be read"):
        ShardCache(tmp_path).read(df.shard[0], "r/1", 0)


def test_missing_index_is_a_storage_error(tmp_path):
    with pytest.raises(StorageError, match="no\\s+complete route"):
        read_index(tmp_path)


def test_read_hazards_gives_each_index_rows_recorded_hazard(tmp_path):
    from harness.collect.synthetic import write_random_collection

    table = {(0, 0): (1, 2, 4.5), (0, 1): (2, -1, 11.0), (0, 2): (0, -1, float("inf")),
             (1, 0): (1, 0, 29.0), (1, 1): (1, 1, -3.0)}
    write_random_collection(tmp_path, (3, 2), hazard=lambda r, i: table[(r, i)])
    index = read_index(tmp_path)
    rows = index.iloc[[4, 0, 2]]  # any rows, in any order
    want = [table[(int(r), int(i))] for r, i in zip(rows["route"], rows["index"])]
    assert read_hazards(tmp_path, rows) == want and len(want) == 3
