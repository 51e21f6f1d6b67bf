"""Pinhole cameras: one exact z-buffer renderer, three outputs (RGB, semantic, depth).

Per camera, :class:`CameraModel` precomputes the pixel rays and their hits on
the ground plane (ray-plane, exact per pixel centre). Each frame:

1. ground pixels read their material from the town raster at the ray's hit;
2. every visible face (box sides and tops, building walls, lamp and sign
   panels) is clipped at the near plane, projected, filled with
   ``cv2.fillConvexPoly`` (sub-pixel, 3 fractional bits) over its bounding box,
   and its exact per-pixel inverse depth (affine in the pixel coordinates for a
   plane) is z-tested against the buffer;
3. the buffers give the semantic ids, metric depth along the optical axis (as
   CARLA's depth camera, sky = 1000 m) and, on request, the RGB picture
   (:mod:`harness.sensors.shading`).

The semantic and depth images are pixel-aligned with the RGB one by
construction. Cost grows with the number of visible faces, not the town size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from harness.sensors.ground import MATERIAL_SEMANTIC
from harness.sensors.projection import camera_from_ego, intrinsics, invert, world_to_ego
from harness.sensors.scene import BoxKind, Scene
from harness.sensors.semantic import SemanticClass
from harness.sensors.specs import SensorSpec

NEAR_M = 0.05
"""Near clipping plane, m."""
SKY_DEPTH_M = 1000.0
"""Depth reported for the sky (CARLA's depth camera far plane)."""
SHIFT = 3
"""Fractional bits of the polygon vertices given to OpenCV."""
SMALL_FACE_PX = 400
"""Faces whose pixel box is at most this many pixels are rasterised in one vectorised batch
(edge functions); larger ones one by one with ``cv2.fillConvexPoly``."""


class FaceKind:
    """Face roles the shading needs (plain ints, stored per face)."""

    PLAIN = 0
    VEHICLE_SIDE = 1
    VEHICLE_FRONT = 2
    VEHICLE_BACK = 3
    PEDESTRIAN = 4


@dataclass(frozen=True)
class Faces:
    """The faces of one frame in the camera's optical frame.

    ``verts`` (F, 8, 3) padded by repeating the last vertex, ``count`` (F,),
    ``normal_w`` (F, 3) world outward normals, ``sem`` (F,) uint8, ``bgr``
    (F, 3) albedo, ``kind`` (F,) FaceKind, ``emissive`` (F,) bool, ``z0, z1``
    (F,) height range of the owner box, ``centre`` (F, 2), ``axis`` (F, 2),
    ``half`` (F,) horizontal frame of the face (world) for the shading patterns.
    """

    verts: np.ndarray
    count: np.ndarray
    normal_w: np.ndarray
    sem: np.ndarray
    bgr: np.ndarray
    kind: np.ndarray
    emissive: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    centre: np.ndarray
    axis: np.ndarray
    half: np.ndarray


@dataclass(frozen=True)
class Raster:
    """Raw buffers of one render, flat over H*W pixels.

    ``inv_depth`` (N,) float32 1/m (0 = sky), ``face`` (N,) int32 face index
    (-1 = ground or sky), ``material`` (N,) uint8 ground material (ground
    pixels only meaningful), ``ground`` (N,) bool, ``faces`` the frame's faces,
    ``cell`` (G,) int64 world raster cell of each ground-ray pixel
    (``CameraModel.ground_idx`` order) or None.
    """

    inv_depth: np.ndarray
    face: np.ndarray
    material: np.ndarray
    ground: np.ndarray
    faces: Faces
    cell: np.ndarray | None = None


# Box corner order: bottom (+l,+w), (-l,+w), (-l,-w), (+l,-w), then the same on top
# (local x along yaw, y to the left). Faces: front, back, left, right, top.
_BOX_FACES = np.array([[0, 3, 7, 4], [2, 1, 5, 6], [1, 0, 4, 5], [3, 2, 6, 7], [4, 7, 6, 5]])
_CORNER_SIGNS = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]] * 2, float)


class CameraModel:
    """A declared camera with its precomputed rays (reused every frame)."""

    def __init__(self, spec: SensorSpec) -> None:
        if spec.camera is None:
            raise ValueError(f"sensor '{spec.id}' is not a camera")
        self.spec = spec
        w, h, fov = spec.camera.width, spec.camera.height, spec.camera.fov
        self.width, self.height = w, h
        self.k = intrinsics(w, h, fov)
        self.f = float(self.k[0, 0])
        self.cv_from_ego = camera_from_ego(spec)
        ego_from_cv = invert(self.cv_from_ego)
        self.pos_ego = ego_from_cv[:3, 3].copy()
        self.uc = (np.arange(w) + 0.5).astype(np.float32)
        self.vc = (np.arange(h) + 0.5).astype(np.float32)
        xn = (self.uc[None, :] - self.k[0, 2]) / self.f
        yn = (self.vc[:, None] - self.k[1, 2]) / self.f
        d_cv = np.stack(np.broadcast_arrays(xn, yn, np.ones_like(xn)), -1).reshape(-1, 3)
        self.rays_ego = (d_cv @ ego_from_cv[:3, :3].T).astype(np.float32)  # (N, 3), cv z = 1
        dz = self.rays_ego[:, 2]
        hit = dz < -1e-6
        t = np.where(hit, -self.pos_ego[2] / np.where(hit, dz, -1.0), 0.0)
        self.ground_idx = np.flatnonzero(hit & (self.pos_ego[2] > 0))
        tg = t[self.ground_idx]
        self.ground_inv = (1.0 / tg).astype(np.float32)
        self.ground_xy = (self.pos_ego[None, :2] + tg[:, None] * self.rays_ego[self.ground_idx, :2])
        self._mask = np.zeros((h, w), np.uint8)  # per-face coverage, cleared after use
        self._tmp = np.zeros((h, w), np.float32)

    # -- faces -------------------------------------------------------------
    def faces(self, scene: Scene) -> tuple[Faces, np.ndarray]:
        """Faces of the scene facing this camera, in its optical frame, and the
        camera position in the world."""
        cv_from_world = self.cv_from_ego @ world_to_ego(scene.ego)
        cam_w = invert(cv_from_world)[:3, 3]
        parts = [self._box_faces(scene, cam_w), self._wall_faces(scene, cam_w),
                 self._panel_faces(scene, cam_w)]
        parts = [p for p in parts if p is not None]
        cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        vw = cat.pop("verts_w")
        vc = vw @ cv_from_world[:3, :3].T + cv_from_world[:3, 3]
        keep = self._in_frustum(vc)
        fields = {k: v[keep] for k, v in cat.items()}
        return Faces(verts=vc[keep], **fields), cam_w

    def _in_frustum(self, vc: np.ndarray) -> np.ndarray:
        """(F, 8, 3) -> (F,) bool: not entirely outside one frustum plane."""
        cx, cy, f = self.k[0, 2], self.k[1, 2], self.f
        x, y, z = vc[..., 0], vc[..., 1], vc[..., 2]
        out = (z < NEAR_M).all(1)
        out |= (x * f + z * cx < 0).all(1) | (-x * f + z * (self.width - cx) < 0).all(1)
        out |= (y * f + z * cy < 0).all(1) | (-y * f + z * (self.height - cy) < 0).all(1)
        return ~out

    @staticmethod
    def _pack(verts_w: np.ndarray, **kw: np.ndarray) -> dict[str, np.ndarray]:
        f, k = verts_w.shape[:2]
        pad = np.concatenate([verts_w, np.repeat(verts_w[:, -1:], 8 - k, axis=1)], 1)
        return {"verts_w": pad, "count": np.full(f, k, np.int32), **kw}

    def _box_faces(self, scene: Scene, cam_w: np.ndarray) -> dict[str, np.ndarray] | None:
        b = scene.boxes
        n = len(b)
        if n == 0:
            return None
        c, s = np.cos(b.yaw), np.sin(b.yaw)
        lx = _CORNER_SIGNS[None, :, 0] * (b.length / 2)[:, None]
        ly = _CORNER_SIGNS[None, :, 1] * (b.width / 2)[:, None]
        corners = np.empty((n, 8, 3))
        corners[..., 0] = b.cx[:, None] + c[:, None] * lx - s[:, None] * ly
        corners[..., 1] = b.cy[:, None] + s[:, None] * lx + c[:, None] * ly
        corners[:, :4, 2] = b.z0[:, None]
        corners[:, 4:, 2] = b.z1[:, None]
        z = np.zeros(n)
        normals = np.stack([np.stack([c, s, z], 1), np.stack([-c, -s, z], 1),
                            np.stack([-s, c, z], 1), np.stack([s, -c, z], 1),
                            np.stack([z, z, z + 1], 1)], 1)  # (n, 5, 3)
        verts = corners[:, _BOX_FACES]  # (n, 5, 4, 3)
        facing = np.einsum("nfk,nfk->nf", cam_w - verts[:, :, 0], normals) > 1e-9
        bi, fi = np.nonzero(facing)
        veh = b.kind[bi] == BoxKind.VEHICLE
        kind = np.where(veh, FaceKind.VEHICLE_SIDE, FaceKind.PLAIN)
        kind = np.where(veh & (fi == 0), FaceKind.VEHICLE_FRONT, kind)
        kind = np.where(veh & (fi == 1), FaceKind.VEHICLE_BACK, kind)
        kind = np.where(b.kind[bi] == BoxKind.PEDESTRIAN, FaceKind.PEDESTRIAN, kind)
        kind = np.where(fi == 4, FaceKind.PLAIN, kind)
        side = fi >= 2
        axis = np.where(side[:, None], np.stack([c[bi], s[bi]], 1), np.stack([-s[bi], c[bi]], 1))
        half = np.where(side, b.length[bi] / 2, b.width[bi] / 2)
        return self._pack(
            verts[bi, fi], normal_w=normals[bi, fi], sem=b.sem[bi], bgr=b.bgr[bi],
            kind=kind.astype(np.int8), emissive=np.zeros(len(bi), bool), z0=b.z0[bi], z1=b.z1[bi],
            centre=np.stack([b.cx[bi], b.cy[bi]], 1), axis=axis, half=half)

    def _wall_faces(self, scene: Scene, cam_w: np.ndarray) -> dict[str, np.ndarray] | None:
        w = scene.walls
        d = np.stack([w.x1 - w.x0, w.y1 - w.y0], 1)
        length = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
        normal = np.stack([d[:, 1] / length, -d[:, 0] / length, np.zeros(len(length))], 1)
        facing = ((cam_w[0] - w.x0) * normal[:, 0] + (cam_w[1] - w.y0) * normal[:, 1]) > 1e-9
        sel = np.flatnonzero(facing & w.camera)
        if len(sel) == 0:
            return None
        w = w.take(sel)
        verts = np.stack([np.stack([w.x0, w.y0, w.z0], 1), np.stack([w.x1, w.y1, w.z0], 1),
                          np.stack([w.x1, w.y1, w.z1], 1), np.stack([w.x0, w.y0, w.z1], 1)], 1)
        m = len(sel)
        return self._pack(
            verts, normal_w=normal[sel], sem=w.sem, bgr=w.bgr, kind=np.zeros(m, np.int8),
            emissive=np.zeros(m, bool), z0=w.z0, z1=w.z1, centre=np.stack([w.x0, w.y0], 1),
            axis=d[sel] / length[sel, None], half=length[sel])

    def _panel_faces(self, scene: Scene, cam_w: np.ndarray) -> dict[str, np.ndarray] | None:
        p = scene.panels
        if not p.verts:
            return None
        facing = np.array([np.dot(cam_w - v[0], n) > 1e-9 for v, n in zip(p.verts, p.normal)])
        sel = np.flatnonzero(facing)
        if len(sel) == 0:
            return None
        verts = np.stack([
            np.concatenate([p.verts[i], np.repeat(p.verts[i][-1:], 8 - len(p.verts[i]), 0)])
            for i in sel])
        m = len(sel)
        out = self._pack(verts, normal_w=p.normal[sel], sem=p.sem[sel], bgr=p.bgr[sel],
                         kind=np.zeros(m, np.int8), emissive=p.emissive[sel], z0=np.zeros(m),
                         z1=np.ones(m), centre=np.zeros((m, 2)), axis=np.zeros((m, 2)),
                         half=np.ones(m))
        out["count"] = np.array([len(p.verts[i]) for i in sel], np.int32)
        return out

    # -- rasterisation -----------------------------------------------------
    def rasterize(self, scene: Scene, want_cells: bool = False) -> Raster:
        """Z-buffer pass: ground, then every face; exact per-pixel depth."""
        w, h = self.width, self.height
        inv = np.zeros(h * w, np.float32)
        face = np.full(h * w, -1, np.int32)
        ego = scene.ego
        c, s = math.cos(ego.yaw), math.sin(ego.yaw)
        gx, gy = self.ground_xy[:, 0], self.ground_xy[:, 1]
        material = np.zeros(h * w, np.uint8)
        mat, cell = scene.ground.lookup_cells(ego.x + c * gx + s * gy, ego.y + s * gx - c * gy)
        material[self.ground_idx] = mat
        inv[self.ground_idx] = self.ground_inv
        faces, _ = self.faces(scene)
        self._draw_faces(faces, inv.reshape(h, w), face.reshape(h, w))
        ground = np.zeros(h * w, bool)
        ground[self.ground_idx] = True
        ground &= face < 0
        return Raster(inv, face, material, ground, faces, cell if want_cells else None)

    def _draw_faces(self, faces: Faces, inv2: np.ndarray, face2: np.ndarray) -> None:
        """Rasterise all faces into the buffers (projection and planes vectorised)."""
        nf = len(faces.count)
        if nf == 0:
            return
        f, cx, cy = self.f, self.k[0, 2], self.k[1, 2]
        p = faces.verts  # (F, 8, 3), padding repeats the last vertex
        clip = p[..., 2].min(1) < NEAR_M
        z = np.where(clip[:, None], 1.0, p[..., 2])
        u = f * p[..., 0] / z + cx
        v = f * p[..., 1] / z + cy
        # plane n . X = d from vertices 0, 1, 2 (faces are planar and convex)
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        d = np.einsum("fk,fk->f", n, p[:, 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            a = n[:, 0] / (f * d)
            b = n[:, 1] / (f * d)
            c0 = (n[:, 2] - n[:, 0] * cx / f - n[:, 1] * cy / f) / d
        xa_, xb_ = np.floor(u.min(1) - 0.5), np.ceil(u.max(1) + 0.5)
        ya_, yb_ = np.floor(v.min(1) - 0.5), np.ceil(v.max(1) + 0.5)
        box = np.stack([np.clip(xa_, 0, self.width), np.clip(xb_, 0, self.width),
                        np.clip(ya_, 0, self.height), np.clip(yb_, 0, self.height)], 1)
        box = box.astype(np.int64)  # (F, 4) x0, x1, y0, y1 of each face's pixel box
        good = np.abs(d) > 1e-9
        area = (box[:, 1] - box[:, 0]).clip(0) * (box[:, 3] - box[:, 2]).clip(0)
        small = good & ~clip & (area > 0) & (area <= SMALL_FACE_PX)
        if small.any():
            sel = np.flatnonzero(small)
            self._draw_small(sel, faces.count[sel], u, v, a, b, c0, box, inv2, face2)
        x0, x1, y0, y1 = (box[:, k].tolist() for k in range(4))
        ok = (good & ~small).tolist()
        clip_l = clip.tolist()
        lim = float(1 << 27)  # keep fixed-point coordinates inside int32
        pts_all = np.round(np.clip(np.stack([u - 0.5, v - 0.5], -1) * (1 << SHIFT), -lim, lim))
        pts_all = pts_all.astype(np.int32)
        au = (a[:, None] * self.uc[None, :]).astype(np.float32)  # (F, W) inverse-depth terms
        bv = (b[:, None] * self.vc[None, :] + c0[:, None]).astype(np.float32)  # (F, H)
        mask_full, tmp_full = self._mask, self._tmp
        counts = faces.count.tolist()
        for i in range(nf):
            if not ok[i]:
                continue  # degenerate or seen edge-on
            if clip_l[i]:
                q = clip_near(p[i, : counts[i]], NEAR_M)
                if len(q) < 3:
                    continue
                qu = f * q[:, 0] / q[:, 2] + cx
                qv = f * q[:, 1] / q[:, 2] + cy
                xa = max(0, int(math.floor(qu.min() - 0.5)))
                xb = min(self.width, int(math.ceil(qu.max() + 0.5)))
                ya = max(0, int(math.floor(qv.min() - 0.5)))
                yb = min(self.height, int(math.ceil(qv.max() + 0.5)))
                pts = np.round(np.clip(np.stack([qu - 0.5, qv - 0.5], 1) * (1 << SHIFT),
                                       -lim, lim)).astype(np.int32)
            else:
                xa, xb, ya, yb = x0[i], x1[i], y0[i], y1[i]
                pts = pts_all[i, : counts[i]]
            if xb <= xa or yb <= ya:
                continue
            cv2.fillConvexPoly(mask_full, pts, 1, cv2.LINE_8, SHIFT)
            m = mask_full[ya:yb, xa:xb].view(bool)
            zi = tmp_full[ya:yb, xa:xb]
            np.add(au[i, xa:xb][None, :], bv[i, ya:yb][:, None], out=zi)
            zr = inv2[ya:yb, xa:xb]
            np.logical_and(m, zi > zr, out=m)
            np.copyto(zr, zi, where=m)
            np.copyto(face2[ya:yb, xa:xb], i, where=m)
            mask_full[ya:yb, xa:xb] = 0

    def _draw_small(self, idx: np.ndarray, count: np.ndarray, u: np.ndarray, v: np.ndarray,
                    a: np.ndarray, b: np.ndarray, c0: np.ndarray, box: np.ndarray,
                    inv2: np.ndarray, face2: np.ndarray) -> None:
        """Small faces in one batch: coverage by edge functions (conservative, as the
        loop's cv2 fill), exact plane depth, z-test by ``np.maximum.at``."""
        bx = box[idx]
        w = bx[:, 1] - bx[:, 0]
        n = w * (bx[:, 3] - bx[:, 2])
        fid = np.repeat(idx, n)
        local = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
        ww = np.repeat(w, n)
        px = np.repeat(bx[:, 0], n) + local % ww
        py = np.repeat(bx[:, 2], n) + local // ww
        uc, vc = px + 0.5, py + 0.5
        # edge functions E_k = A_k u + B_k v + C_k >= 0 inside, per face (F, 8)
        kmax = int(count.max())
        k = np.arange(kmax)[None, :]
        nxt = np.where(k + 1 < count[:, None], k + 1, 0)  # (F, kmax): polygon closes to vertex 0
        fu, fv = u[idx, :kmax], v[idx, :kmax]
        nu, nv = np.take_along_axis(u[idx], nxt, 1), np.take_along_axis(v[idx], nxt, 1)
        real = k < count[:, None]  # edges beyond a polygon's vertex count are padding
        sign = -np.sign(np.where(real, fu * nv - fv * nu, 0.0).sum(1))[:, None]  # orientation
        ea = np.where(real, sign * (nv - fv), 0.0)
        eb = np.where(real, -sign * (nu - fu), 0.0)
        # conservative like cv2's fill (which draws the outline too): a pixel counts when
        # its square reaches the half-plane, so sub-pixel poles stay visible
        ec = np.where(real, -(ea * fu + eb * fv) + 0.5 * (np.abs(ea) + np.abs(eb)), 1.0)
        slot = np.repeat(np.arange(len(idx)), n)  # face slot of each pixel
        inside = np.ones(len(uc), bool)
        for j in range(kmax):
            inside &= ea[slot, j] * uc + eb[slot, j] * vc + ec[slot, j] >= 0
        zi = (a[fid] * uc + b[fid] * vc + c0[fid]).astype(np.float32)
        flat = py * self.width + px
        inv, face = inv2.reshape(-1), face2.reshape(-1)
        cand = inside & (zi > inv[flat])
        flat, zi, fid = flat[cand], zi[cand], fid[cand]
        np.maximum.at(inv, flat, zi)
        win = zi == inv[flat]
        face[flat[win]] = fid[win]

    # -- outputs -----------------------------------------------------------
    def semantic(self, r: Raster) -> np.ndarray:
        """(H, W) uint8 semantic ids."""
        sem = np.full(r.face.shape, SemanticClass.SKY, np.uint8)
        sem[r.ground] = MATERIAL_SEMANTIC[r.material[r.ground]]
        hit = r.face >= 0
        sem[hit] = r.faces.sem[r.face[hit]]
        return sem.reshape(self.height, self.width)

    def depth(self, r: Raster) -> np.ndarray:
        """(H, W) float32 depth along the optical axis, m (sky and beyond: 1000)."""
        with np.errstate(divide="ignore"):
            d = np.where(r.inv_depth > 1.0 / SKY_DEPTH_M, 1.0 / r.inv_depth, SKY_DEPTH_M)
        return d.astype(np.float32).reshape(self.height, self.width)


def clip_near(p: np.ndarray, near: float) -> np.ndarray:
    """Clip a convex (K, 3) polygon to z >= near (Sutherland-Hodgman, one plane)."""
    out = []
    k = len(p)
    for i in range(k):
        a, b = p[i], p[(i + 1) % k]
        ina, inb = a[2] >= near, b[2] >= near
        if ina:
            out.append(a)
        if ina != inb:
            t = (near - a[2]) / (b[2] - a[2])
            out.append(a + t * (b - a))
    return np.array(out).reshape(-1, 3)
