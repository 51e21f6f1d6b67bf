"""The RGB picture of a camera render: albedo, light, weather (BGR uint8).

Pipeline per pixel: albedo (ground material with a world-anchored grain and
wet darkening, or the face colour with sun/sky shading and the vehicle and
pedestrian patterns: windows, bumpers, clothes) -> times the light of the
look (brightness x tint, plus the ego's headlights at night) -> emissive
pixels (lit lamps, vehicle lights at night) keep their colour -> wet roads
reflect the sky -> haze with the metric depth -> sky gradient -> contrast and
saturation -> seeded rain streaks. All deterministic given the look and rng.
"""

from __future__ import annotations

import cv2
import numpy as np

from harness.sensors.camera import CameraModel, FaceKind, Raster
from harness.sensors.ground import MATERIAL_BGR, MATERIAL_WETS
from harness.sensors.weather import Look, add_rain, grade
from harness.world.state import EgoState

GLASS_BGR = np.array((0.20, 0.17, 0.15), np.float32)
TYRE_BGR = np.array((0.06, 0.06, 0.06), np.float32)
SKIN_BGR = np.array((0.45, 0.58, 0.75), np.float32)
TROUSERS_BGR = np.array((0.28, 0.18, 0.12), np.float32)
HEADLIGHT_BGR = np.array((0.80, 0.95, 1.00), np.float32)
TAILLIGHT_BGR = np.array((0.10, 0.05, 0.95), np.float32)


def _sky(cam: CameraModel, look: Look) -> np.ndarray:
    """(3, N) sky colour of every pixel (cached per camera and look)."""
    cache = cam.__dict__.setdefault("_sky_cache", {})
    sky = cache.get(look)
    if sky is None:
        r = cam.rays_ego
        elev = r[:, 2] / np.linalg.norm(r, axis=1)
        t = np.clip(elev / 0.6, 0.0, 1.0)[:, None] ** 0.7
        sky = (1 - t) * np.asarray(look.sky_horizon) + t * np.asarray(look.sky_top)
        sky = np.ascontiguousarray(sky.T, dtype=np.float32)  # (3, N)
        cache.clear()
        cache[look] = sky
    return sky


def _fresnel(cam: CameraModel) -> np.ndarray:
    fr = cam.__dict__.get("_fresnel")
    if fr is None:
        r = cam.rays_ego[cam.ground_idx]
        cosv = -r[:, 2] / np.linalg.norm(r, axis=1)
        fr = (0.04 + 0.96 * (1.0 - cosv) ** 5).astype(np.float32)
        cam.__dict__["_fresnel"] = fr
    return fr


def _face_shade(r: Raster, look: Look) -> np.ndarray:
    n = r.faces.normal_w
    sun = np.asarray(look.sun_dir)
    lam = np.clip(n @ sun, 0.0, None)
    return (0.62 + 0.22 * n[:, 2] + 0.45 * look.direct * lam).astype(np.float32)


def _patterns(cam: CameraModel, r: Raster, hit: np.ndarray, fi: np.ndarray, depth: np.ndarray,
              col: np.ndarray, emis: np.ndarray, look: Look, ego: EgoState) -> None:
    """Windows, bumpers, clothes; vehicle lights at night (in place on the planar
    (3, N) ``col`` and on ``emis``)."""
    fc = r.faces
    kind = fc.kind[fi]
    sel = kind != FaceKind.PLAIN
    if not sel.any():
        return
    pix = np.flatnonzero(hit)[sel]
    f = fi[sel]
    k = kind[sel]
    p = cam.pos_ego + depth[pix, None] * cam.rays_ego[pix]  # ego frame (x fwd, y right), f64
    zr = (p[:, 2] - fc.z0[f]) / np.maximum(fc.z1[f] - fc.z0[f], 1e-6)
    c, s = np.cos(ego.yaw), np.sin(ego.yaw)
    wx = ego.x + c * p[:, 0] + s * p[:, 1]
    wy = ego.y + s * p[:, 0] - c * p[:, 1]
    t = (wx - fc.centre[f, 0]) * fc.axis[f, 0] + (wy - fc.centre[f, 1]) * fc.axis[f, 1]
    at = np.abs(t / fc.half[f])
    veh = k != FaceKind.PEDESTRIAN
    # cabin glass: a window band over the middle of the sides, wind screens front and back
    glass = veh & (zr > 0.62) & (zr < 0.92) & (at < np.where(k == FaceKind.VEHICLE_SIDE, 0.5, 0.82))
    col[:, pix[glass]] = GLASS_BGR[:, None]
    low = pix[veh & (zr < 0.2)]
    col[:, low] *= np.float32(0.35)
    wheel = (k == FaceKind.VEHICLE_SIDE) & (zr < 0.33) & (at > 0.52) & (at < 0.8)
    col[:, pix[wheel]] = TYRE_BGR[:, None]
    ped = ~veh
    col[:, pix[ped & (zr < 0.47)]] = TROUSERS_BGR[:, None]
    col[:, pix[ped & (zr > 0.86)]] = SKIN_BGR[:, None]
    if look.night:
        lamp = (zr > 0.36) & (zr < 0.52) & (at > 0.55) & (at < 0.92)
        front = lamp & (k == FaceKind.VEHICLE_FRONT)
        back = lamp & (k == FaceKind.VEHICLE_BACK)
        col[:, pix[front]] = HEADLIGHT_BGR[:, None]
        col[:, pix[back]] = TAILLIGHT_BGR[:, None]
        emis[pix[front | back]] = True


def _headlights(cam: CameraModel, depth: np.ndarray, lit: np.ndarray) -> np.ndarray:
    """(N,) extra light of the ego's low beams at each pixel's 3-D point."""
    p = cam.pos_ego.astype(np.float32) + depth[:, None] * cam.rays_ego
    fwd = p[:, 0] - 2.3
    cone = np.exp(-((p[:, 1] / (0.45 * np.maximum(fwd, 0) + 0.6)) ** 2))
    g = np.where((fwd > 0) & (p[:, 2] < 2.5) & lit, cone / (1.0 + (fwd / 16.0) ** 2), 0.0)
    return (1.3 * g).astype(np.float32)


def render_rgb(cam: CameraModel, r: Raster, look: Look, ego: EgoState,
               rng: np.random.Generator) -> np.ndarray:
    """(H, W, 3) uint8 BGR image of a raster under a look (computed in planar (3, N) float32)."""
    f32 = np.float32
    h, w = cam.height, cam.width
    n = h * w
    nm = len(MATERIAL_BGR)
    fc = r.faces
    light = np.asarray(look.light, f32)[:, None]
    # one palette: ground materials (wet-darkened), faces (shaded), then the sky slot
    wet = np.where(MATERIAL_WETS, 1.0 - 0.45 * look.wet, 1.0).astype(f32)
    lut = np.concatenate([MATERIAL_BGR * wet[:, None], fc.bgr * _face_shade(r, look)[:, None],
                          np.zeros((1, 3), f32)]).astype(f32).T.copy()  # (3, M)
    g, hit = r.ground, r.face >= 0
    idx = np.where(hit, r.face + nm, np.where(g, r.material, nm + len(fc.count)))
    col = np.take(lut, idx, axis=1)  # (3, N)
    gi = cam.ground_idx
    gsel = g[gi]
    gpix = gi[gsel]
    if r.cell is not None:  # world-anchored asphalt grain, +-7 %
        grain = np.ones(n, f32)
        bits = ((r.cell[gsel] * 2654435761) >> 13) & 255
        grain[gpix] = f32(0.93) + f32(0.14 / 255.0) * bits.astype(f32)
        col *= grain
    with np.errstate(divide="ignore"):
        depth = np.where(r.inv_depth > 0, f32(1.0) / r.inv_depth, f32(0.0)).astype(f32)
    emis = np.zeros(n, bool)
    fi = r.face[hit]
    _patterns(cam, r, hit, fi, depth, col, emis, look, ego)
    emis[np.flatnonzero(hit)[fc.emissive[fi]]] = True
    solid = g | hit
    if look.night:
        out = col * (light + _headlights(cam, depth, solid)[None, :] * HEADLIGHT_BGR[:, None])
    else:
        out = col * light
    if emis.any():
        out[:, emis] = col[:, emis]
    if look.wet > 0:
        wets = MATERIAL_WETS[r.material[gpix]]
        sel = gpix[wets]
        refl = f32(0.6 * look.wet) * _fresnel(cam)[gsel][wets]
        sky_h = np.asarray(look.sky_horizon, f32)[:, None]
        out[:, sel] += refl[None, :] * (sky_h - out[:, sel])
    trans = np.exp(depth * f32(-3.912 / look.visibility_m))[None, :]  # haze transmittance
    out *= trans
    out += (f32(1.0) - trans) * np.asarray(look.haze, f32)[:, None]
    out = np.where(solid[None, :], out, _sky(cam, look))
    if look.night and emis.any():
        glow = np.zeros((3, n), f32)
        glow[:, emis] = col[:, emis]
        k = max(3, (w // 64) | 1)
        for ch in range(3):
            out[ch] += f32(0.8) * cv2.GaussianBlur(glow[ch].reshape(h, w), (k, k), 0).ravel()
    img = cv2.merge([out[0].reshape(h, w), out[1].reshape(h, w), out[2].reshape(h, w)])
    out8 = grade(img, look)
    add_rain(out8, look, rng)
    return out8
