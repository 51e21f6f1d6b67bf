"""Uniform-grid spatial hashes for the ground plane.

* :class:`BoxGrid` indexes axis-aligned boxes (lane or junction bounding
  boxes, static obstacles) once; a query returns the ids whose box overlaps
  the query region. Cost per query: the number of cells touched plus the
  number of candidates, independent of the total number of boxes.
* :class:`PointGrid` indexes (N, 2) points (actor centres) and is cheap to
  rebuild every tick (one ``argsort``); radius queries return exact hits.

Both are deterministic: candidates come back sorted by id.
"""

from __future__ import annotations

import math

import numpy as np


class BoxGrid:
    """Hash of axis-aligned boxes into square cells of ``cell`` m.

    Args:
        boxes: (N, 4) array of (xmin, ymin, xmax, ymax), m. Box i gets id i.
        cell: cell edge length, m (about the typical box size works well).
    """

    def __init__(self, boxes: np.ndarray, cell: float = 10.0) -> None:
        self.cell = float(cell)
        self.boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
        cells: dict[tuple[int, int], list[int]] = {}
        for i, (x0, y0, x1, y1) in enumerate(self.boxes):
            for cx in range(self._c(x0), self._c(x1) + 1):
                for cy in range(self._c(y0), self._c(y1) + 1):
                    cells.setdefault((cx, cy), []).append(i)
        self._cells = {k: tuple(v) for k, v in cells.items()}
        self._blist = [tuple(float(v) for v in b) for b in self.boxes]

    def __len__(self) -> int:
        return len(self.boxes)

    def _c(self, v: float) -> int:
        return math.floor(v / self.cell)

    def query_point(self, x: float, y: float) -> tuple[int, ...]:
        """Ids of boxes in the cell of (x, y) whose box contains the point."""
        c = self.cell
        cand = self._cells.get((math.floor(x / c), math.floor(y / c)), ())
        out = []
        for i in cand:
            x0, y0, x1, y1 = self._blist[i]
            if x0 <= x <= x1 and y0 <= y <= y1:
                out.append(i)
        return tuple(out)

    def cell_candidates(self, x: float, y: float) -> tuple[int, ...]:
        """All ids registered in the cell of (x, y) (no exact box test)."""
        return self._cells.get((self._c(x), self._c(y)), ())

    def query_box(self, x0: float, y0: float, x1: float, y1: float) -> list[int]:
        """Sorted ids of boxes overlapping the query box."""
        found: set[int] = set()
        for cx in range(self._c(x0), self._c(x1) + 1):
            for cy in range(self._c(y0), self._c(y1) + 1):
                found.update(self._cells.get((cx, cy), ()))
        bl = self._blist
        return sorted(
            i for i in found if bl[i][0] <= x1 and bl[i][2] >= x0 and bl[i][1] <= y1
            and bl[i][3] >= y0
        )

    def query_radius(self, x: float, y: float, r: float) -> list[int]:
        """Sorted ids of boxes overlapping the square of half-side ``r`` at (x, y)."""
        return self.query_box(x - r, y - r, x + r, y + r)


class PointGrid:
    """Hash of (N, 2) points into cells of ``cell`` m; rebuild per tick.

    Args:
        points: (N, 2) positions, m. Point i gets id i.
        cell: cell edge length, m (about the usual query radius).
    """

    def __init__(self, points: np.ndarray, cell: float = 20.0) -> None:
        self.cell = float(cell)
        self.points = np.asarray(points, dtype=float).reshape(-1, 2)
        keys = np.floor(self.points / self.cell).astype(np.int64)
        self._order = np.lexsort((keys[:, 1], keys[:, 0])) if len(keys) else np.zeros(0, int)
        sk = keys[self._order]
        self._buckets: dict[tuple[int, int], np.ndarray] = {}
        if len(sk):
            change = np.flatnonzero(np.any(np.diff(sk, axis=0) != 0, axis=1)) + 1
            starts = np.concatenate([[0], change])
            ends = np.concatenate([change, [len(sk)]])
            for a, b in zip(starts, ends):
                self._buckets[(int(sk[a, 0]), int(sk[a, 1]))] = self._order[a:b]

    def __len__(self) -> int:
        return len(self.points)

    def query_radius(self, x: float, y: float, r: float) -> np.ndarray:
        """Sorted ids of points within Euclidean distance ``r`` of (x, y)."""
        c = self.cell
        parts = [
            self._buckets[(cx, cy)]
            for cx in range(math.floor((x - r) / c), math.floor((x + r) / c) + 1)
            for cy in range(math.floor((y - r) / c), math.floor((y + r) / c) + 1)
            if (cx, cy) in self._buckets
        ]
        if not parts:
            return np.zeros(0, dtype=np.int64)
        ids = np.concatenate(parts)
        d2 = (self.points[ids, 0] - x) ** 2 + (self.points[ids, 1] - y) ** 2
        return np.sort(ids[d2 <= r * r])

    def pairs_within(self, r: float) -> np.ndarray:
        """(K, 2) sorted unique pairs (i < j) of points closer than ``r``."""
        out = []
        for i in range(len(self.points)):
            js = self.query_radius(self.points[i, 0], self.points[i, 1], r)
            js = js[js > i]
            out.extend((i, int(j)) for j in js)
        return np.array(out, dtype=np.int64).reshape(-1, 2)
