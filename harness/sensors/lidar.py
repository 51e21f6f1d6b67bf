"""Pseudo-LiDAR: an exact, vectorised ray caster over the scene primitives.

Scan: ``channels`` lasers at elevations evenly spread from ``upper_fov`` down
to ``lower_fov``, ``columns`` azimuths over 360 deg (one full sweep per
``1 / rotation_frequency`` s; between sweeps the rig repeats the last one, so
at 20 Hz ticks a 10 Hz LiDAR gives a new full sweep every second tick, not
CARLA's half sweep per tick). The sensor must be level (roll = pitch = 0).

Per sweep, with no Python loop over rays:

1. every box and wall is reduced to the azimuth interval it covers, and
   expanded to (column, primitive) pairs;
2. per pair, the 2-D ray is cut with the box (slab method) or the wall
   segment, giving the horizontal entry/exit distances ``[r_in, r_out]``;
3. per pair, only the channels whose ``tan(e)`` can reach the primitive's
   height range ``[z0, z1]`` within ``[r_in, r_out]`` (an interval, found by
   ``searchsorted``) are cut exactly with ``z = h + r tan(e)`` (this hits box
   tops exactly);
4. the nearest of all candidates (``np.minimum.at`` per ray) and the ground
   plane (``r = h / tan(-e)``) wins: occlusion is exact;
5. intensity = reflectivity * exp(-attenuation * distance); the weather
   adds range noise and drops points (seeded).

Output (N, 4) float32 x, y, z, intensity in the sensor frame (x forward,
y right, z up), ordered by column then channel (top laser first).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.sensors.ground import MATERIAL_REFLECTIVITY, MATERIAL_SEMANTIC
from harness.sensors.scene import Scene
from harness.sensors.specs import SensorSpec
from harness.sensors.weather import Look


@dataclass(frozen=True)
class LidarSweep:
    """One sweep: ``points`` (N, 4) float32 x, y, z (m, sensor frame), intensity
    in [0, 1]; ``labels`` (N,) uint8 semantic class of the surface each point hit."""

    points: np.ndarray
    labels: np.ndarray


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


class LidarModel:
    """A declared LiDAR with its fixed ray geometry."""

    def __init__(self, spec: SensorSpec) -> None:
        if spec.lidar is None:
            raise ValueError(f"sensor '{spec.id}' is not a LiDAR")
        p = spec.lidar
        self.spec, self.params = spec, p
        self.elev = np.radians(np.linspace(p.upper_fov, p.lower_fov, p.channels))
        te = np.tan(self.elev)
        self.tan_e = np.where(np.abs(te) < 1e-12, 1e-12, te)
        self.cos_e = np.cos(self.elev)
        self.n_cols = p.columns
        self.step = 2 * np.pi / self.n_cols
        self.az = np.arange(self.n_cols) * self.step
        self.h = spec.z
        with np.errstate(divide="ignore"):
            rg = np.where(self.tan_e < 0, self.h / -self.tan_e, np.inf) if self.h > 0 else \
                np.full(p.channels, np.inf)
        rg[rg / self.cos_e > p.range] = np.inf
        self.ground_r = rg  # (C,) horizontal range of the ground return
        nc = p.channels
        ca, sa = np.cos(self.az), np.sin(self.az)
        # unit ray directions, flat over (column, channel): (K*C, 3) float32
        self.dirs = np.stack([(ca[:, None] * self.cos_e[None, :]).ravel(),
                              (sa[:, None] * self.cos_e[None, :]).ravel(),
                              np.tile(np.sin(self.elev), self.n_cols)], 1).astype(np.float32)
        self.best0 = np.tile(rg, self.n_cols).astype(np.float32)  # (K*C,) ground ranges
        self.inv_cos = np.tile(1.0 / self.cos_e, self.n_cols).astype(np.float32)
        g = np.flatnonzero(np.isfinite(self.best0))
        self.g_idx = g
        self.g_x = (np.repeat(ca, nc)[g] * self.best0[g]).astype(np.float64)
        self.g_y = (np.repeat(sa, nc)[g] * self.best0[g]).astype(np.float64)
        self.inv_te = (1.0 / self.tan_e).astype(np.float32)
        self._neg_tan = -self.tan_e  # ascending: channels go from the top laser down

    def _pose(self, scene: Scene) -> tuple[float, float, float]:
        e = scene.ego
        c, s = math.cos(e.yaw), math.sin(e.yaw)
        sx = e.x + c * self.spec.x + s * self.spec.y
        sy = e.y + s * self.spec.x - c * self.spec.y
        return sx, sy, e.yaw - math.radians(self.spec.yaw)

    def _pairs(self, ang_lo: np.ndarray, ang_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Expand azimuth intervals [lo, hi] (rad, hi - lo < 2 pi) to (column, primitive) pairs."""
        k0 = np.ceil(ang_lo / self.step).astype(np.int64)
        k1 = np.floor(ang_hi / self.step).astype(np.int64)
        cnt = np.clip(k1 - k0 + 1, 0, self.n_cols)
        prim = np.repeat(np.arange(len(cnt)), cnt)
        start = np.repeat(np.cumsum(cnt) - cnt, cnt)
        col = (np.repeat(k0, cnt) + np.arange(int(cnt.sum())) - start) % self.n_cols
        return col, prim

    def _box_hits(self, scene: Scene, sx: float, sy: float, psi: float) -> tuple:
        b = scene.boxes
        dx, dy = b.cx - sx, b.cy - sy
        cf, sf = math.cos(psi), math.sin(psi)
        bx = dx * cf + dy * sf  # sensor frame, y right
        by = dx * sf - dy * cf
        beta = -(b.yaw - psi)
        hl, hw = b.length / 2, b.width / 2
        near = np.hypot(bx, by) - np.hypot(hl, hw) < self.params.range
        cb, sb = np.cos(beta), np.sin(beta)
        # corners in the sensor frame -> azimuth interval
        sgn = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], float)
        lx, ly = sgn[:, 0] * hl[:, None], sgn[:, 1] * hw[:, None]  # (B, 4) box-frame corners
        cx_ = bx[:, None] + cb[:, None] * lx - sb[:, None] * ly
        cy_ = by[:, None] + sb[:, None] * lx + cb[:, None] * ly
        th = np.arctan2(by, bx)
        dlt = _wrap(np.arctan2(cy_, cx_) - th[:, None])
        ox = -(cb * bx + sb * by)  # sensor origin in the box frame
        oy = -(-sb * bx + cb * by)
        inside = (np.abs(ox) <= hl) & (np.abs(oy) <= hw)
        lo = np.where(inside, 0.0, th + dlt.min(1))
        hi = np.where(inside, 2 * np.pi - 1e-9, th + dlt.max(1))
        sel = np.flatnonzero(near)
        col, pi = self._pairs(lo[sel], hi[sel])
        j = sel[pi]
        a = self.az[col] - beta[j]
        with np.errstate(divide="ignore", invalid="ignore"):
            dbx, dby = np.cos(a), np.sin(a)
            t1, t2 = (-hl[j] - ox[j]) / dbx, (hl[j] - ox[j]) / dbx
            t3, t4 = (-hw[j] - oy[j]) / dby, (hw[j] - oy[j]) / dby
            r_in = np.fmax(np.fmin(t1, t2), np.fmin(t3, t4))
            r_out = np.fmin(np.fmax(t1, t2), np.fmax(t3, t4))
        ok = r_out >= np.maximum(r_in, 0.0)
        return (col[ok], np.maximum(r_in[ok], 0.0), r_out[ok], b.z0[j[ok]], b.z1[j[ok]],
                b.sem[j[ok]], b.reflect[j[ok]])

    def _wall_hits(self, scene: Scene, sx: float, sy: float, psi: float) -> tuple:
        w = scene.walls
        cf, sf = math.cos(psi), math.sin(psi)
        px0, py0 = (w.x0 - sx) * cf + (w.y0 - sy) * sf, (w.x0 - sx) * sf - (w.y0 - sy) * cf
        px1, py1 = (w.x1 - sx) * cf + (w.y1 - sy) * sf, (w.x1 - sx) * sf - (w.y1 - sy) * cf
        a0, a1 = np.arctan2(py0, px0), np.arctan2(py1, px1)
        dlt = _wrap(a1 - a0)
        lo, hi = np.minimum(a0, a0 + dlt), np.maximum(a0, a0 + dlt)
        ex, ey = px1 - px0, py1 - py0
        # distance of the segment's line to the sensor bounds what it can hide
        seg_len = np.maximum(np.hypot(ex, ey), 1e-9)
        tproj = np.clip(-(px0 * ex + py0 * ey) / seg_len**2, 0, 1)
        dist = np.hypot(px0 + tproj * ex, py0 + tproj * ey)
        sel = np.flatnonzero((dist < self.params.range) & (dist > 1e-6))
        col, pi = self._pairs(lo[sel], hi[sel])
        j = sel[pi]
        dx, dy = np.cos(self.az[col]), np.sin(self.az[col])
        det = ex[j] * dy - dx * ey[j]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ex[j] * py0[j] - ey[j] * px0[j]) / det
            s = (dx * py0[j] - dy * px0[j]) / det
        ok = (t > 0) & (s >= 0) & (s <= 1) & np.isfinite(t)
        return (col[ok], t[ok], t[ok], w.z0[j[ok]], w.z1[j[ok]], w.sem[j[ok]], w.reflect[j[ok]])

    def sweep(self, scene: Scene, look: Look | None = None,
              rng: np.random.Generator | None = None) -> LidarSweep:
        """Cast one full sweep in the scene."""
        sx, sy, psi = self._pose(scene)
        hits = [self._box_hits(scene, sx, sy, psi), self._wall_hits(scene, sx, sy, psi)]
        col, r_in, r_out, z0, z1, sem, refl = (np.concatenate(x) for x in zip(*hits))
        best = self.best0.copy()  # (K*C,) horizontal range of the nearest surface
        n = best.shape[0]
        label = np.zeros(n, np.uint8)
        reflect = np.zeros(n, np.float32)
        is_obj = np.zeros(n, bool)
        if len(col):
            self._resolve(col, r_in, r_out, z0, z1, sem, refl, best, label, reflect, is_obj)
        gsel = ~is_obj[self.g_idx]
        gi = self.g_idx[gsel]
        if len(gi):
            cf, sf = math.cos(psi), math.sin(psi)
            gx, gy = self.g_x[gsel], self.g_y[gsel]  # sensor frame, y right
            mat = scene.ground.lookup(sx + cf * gx + sf * gy, sy + sf * gx - cf * gy)
            label[gi] = MATERIAL_SEMANTIC[mat]
            reflect[gi] = MATERIAL_REFLECTIVITY[mat]
        dist = best * self.inv_cos
        idx = np.flatnonzero(dist <= self.params.range)
        return self._emit(idx, dist[idx], label, reflect, look, rng)

    def _resolve(self, col: np.ndarray, r_in: np.ndarray, r_out: np.ndarray, z0: np.ndarray,
                 z1: np.ndarray, sem: np.ndarray, refl: np.ndarray, best: np.ndarray,
                 label: np.ndarray, reflect: np.ndarray, is_obj: np.ndarray) -> None:
        """Cut every (column, primitive) pair with the channels that can reach its height
        range and keep the nearest surface per ray (in place on the flat ray arrays)."""
        nc = len(self.elev)
        dz0, dz1 = z0 - self.h, z1 - self.h
        rin = np.maximum(r_in, 1e-3)
        # tan(e) of the rays that can meet [z0, z1] somewhere in [r_in, r_out]: an interval
        t_lo = np.minimum(dz0 / rin, dz0 / r_out)
        t_hi = np.maximum(dz1 / rin, dz1 / r_out)
        c0 = np.searchsorted(self._neg_tan, -t_hi, "left")
        c1 = np.searchsorted(self._neg_tan, -t_lo, "right")
        cnt = np.maximum(c1 - c0, 0)
        pair = np.repeat(np.arange(len(col)), cnt)
        ch = np.repeat(c0, cnt) + np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        it = self.inv_te[ch]
        za = dz0[pair].astype(np.float32) * it
        zb = dz1[pair].astype(np.float32) * it
        lo = np.maximum(np.maximum(np.minimum(za, zb), r_in[pair].astype(np.float32)), 0.0)
        hi = np.minimum(np.maximum(za, zb), r_out[pair].astype(np.float32))
        ok = lo <= hi
        ray = col[pair[ok]] * nc + ch[ok]
        r = lo[ok]
        np.minimum.at(best, ray, r)
        win = r == best[ray]
        ray, src = ray[win], pair[ok][win]
        label[ray] = sem[src]
        reflect[ray] = refl[src]
        is_obj[ray] = True

    def _emit(self, idx: np.ndarray, d: np.ndarray, label: np.ndarray, reflect: np.ndarray,
              look: Look | None, rng: np.random.Generator | None) -> LidarSweep:
        p = self.params
        drop = p.dropoff_general_rate + (look.lidar_dropout if look else 0.0)
        sigma = p.noise_stddev + (look.lidar_noise_m if look else 0.0)
        if (drop > 0 or sigma > 0) and rng is None:
            rng = np.random.default_rng(0)
        if sigma > 0:
            d = np.maximum(d + rng.normal(0.0, sigma, d.shape).astype(np.float32), 0.0)
        if drop > 0:
            keep = rng.random(d.shape) >= drop
            idx, d = idx[keep], d[keep]
        pts = np.empty((len(d), 4), np.float32)
        pts[:, :3] = np.take(self.dirs, idx, axis=0) * d[:, None]
        pts[:, 3] = reflect[idx] * np.exp(np.float32(-p.atmosphere_attenuation_rate) * d)
        return LidarSweep(pts, label[idx])
