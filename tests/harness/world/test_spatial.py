"""Spatial hashes return exactly the brute-force answers."""

import numpy as np

from harness.world.spatial import BoxGrid, PointGrid


def test_box_grid_matches_brute_force():
    rng = np.random.default_rng(0)
    lo = rng.uniform(0, 200, (300, 2))
    boxes = np.concatenate([lo, lo + rng.uniform(1, 30, (300, 2))], axis=1)
    grid = BoxGrid(boxes, cell=10.0)
    for x, y in rng.uniform(-10, 230, (200, 2)):
        brute = sorted(i for i, b in enumerate(boxes) if b[0] <= x <= b[2] and b[1] <= y <= b[3])
        assert sorted(grid.query_point(x, y)) == brute
        r = 7.0
        brute_r = sorted(i for i, b in enumerate(boxes)
                         if b[0] <= x + r and b[2] >= x - r and b[1] <= y + r and b[3] >= y - r)
        assert grid.query_radius(x, y, r) == brute_r


def test_point_grid_radius_and_pairs():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-50, 50, (400, 2))
    grid = PointGrid(pts, cell=8.0)
    for x, y in rng.uniform(-60, 60, (100, 2)):
        d = np.hypot(pts[:, 0] - x, pts[:, 1] - y)
        assert grid.query_radius(x, y, 6.0).tolist() == np.flatnonzero(d <= 6.0).tolist()
    pairs = grid.pairs_within(3.0)
    dm = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    brute = {(i, j) for i in range(len(pts)) for j in range(i + 1, len(pts)) if dm[i, j] <= 3.0}
    assert {tuple(p) for p in pairs.tolist()} == brute
    assert len(PointGrid(np.zeros((0, 2))).query_radius(0, 0, 5)) == 0
