"""Rasteriser of textured planar surfaces with a depth buffer, and its day and night shading.

Each surface is clipped against the near plane, its polygon filled, its texture warped by
the plane's homography (mip level chosen from the texel footprint), and its depth tested
per pixel. Inverse depth is affine in pixel coordinates for a plane, so the depth test costs
one multiply-add per pixel. The geometry pass gives albedo, emission, inverse depth and the
index of the surface seen at each pixel; ``shade`` turns them into a day or a night frame.

The night model is local by construction (street lamps with fall-off and glow, a headlight
cone, retro-reflective signs, lit windows and car lights, signal-dependent noise, blur), so
no global tone curve maps a night frame onto its day frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from night_pipeline.geometry import Intrinsics, Pose
from night_pipeline.synthetic.world import Surface

NEAR_M = 0.2
FAR_M = 120.0
MATERIAL_CODES = {"diffuse": 0, "retro": 1}


@dataclass
class GBuffer:
    """What the geometry pass saw at every pixel."""

    albedo: np.ndarray  # (H, W, C) float32 in [0, 1]
    emission: np.ndarray  # (H, W) float32 in [0, 1]
    inv_depth: np.ndarray  # (H, W) float32, 0 where nothing was hit (sky)
    surface: np.ndarray  # (H, W) int32 index into the drawn surfaces, -1 for sky
    normals: np.ndarray  # (S + 1, 3) world normal of each drawn surface; last row for sky
    materials: np.ndarray  # (S + 1,) material code of the side seen
    instances: np.ndarray  # (S + 1,) instance id of each drawn surface (0: background)

    @property
    def instance(self) -> np.ndarray:
        """Instance id per pixel (0: background)."""
        return self.instances[self.surface]


def _clip_near(pc: np.ndarray, near: float) -> np.ndarray:
    """Sutherland-Hodgman clip of a polygon (camera coordinates) against ``z >= near``."""
    out = []
    n = len(pc)
    for i in range(n):
        a, b = pc[i], pc[(i + 1) % n]
        ina, inb = a[2] >= near, b[2] >= near
        if ina:
            out.append(a)
        if ina != inb:
            t = (near - a[2]) / (b[2] - a[2])
            out.append(a + t * (b - a))
    return np.array(out)


def geometry_pass(surfaces: list[Surface], pose: Pose, intr: Intrinsics, channels: int) -> GBuffer:
    """Rasterise ``surfaces`` seen from ``pose``; nearest surface wins at each pixel."""
    h, w = intr.height, intr.width
    k = intr.matrix
    k_inv = np.linalg.inv(k)
    albedo = np.zeros((h, w, channels), np.float32)
    emission = np.zeros((h, w), np.float32)
    inv_depth = np.zeros((h, w), np.float32)
    index = np.full((h, w), -1, np.int32)
    r_cw = pose.rotation.T
    t_cw = -r_cw @ pose.centre
    f = max(intr.fx, intr.fy)
    kept: list[tuple[np.ndarray, int, int]] = []  # (normal, material, instance) per drawn surface
    for surf in surfaces:
        pc = surf.corners @ r_cw.T + t_cw
        if pc[:, 2].max() < NEAR_M or pc[:, 2].min() > FAR_M:
            continue
        texture, material = surf.texture, MATERIAL_CODES[surf.material]
        normal_c = r_cw @ surf.normal
        facing = float(np.dot(normal_c, -pc[0]))
        if facing < 0 and surf.back is not None:
            texture, material = surf.back, MATERIAL_CODES["diffuse"]
        poly = _clip_near(pc, NEAR_M) if pc[:, 2].min() < NEAR_M else pc
        if len(poly) < 3:
            continue
        uv = (poly[:, :2] / poly[:, 2:3]) * [intr.fx, intr.fy] + [intr.cx, intr.cy]
        x0, y0 = np.floor(uv.min(0)).astype(int)
        x1, y1 = np.ceil(uv.max(0)).astype(int) + 1
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
        if x1 <= x0 or y1 <= y0:
            continue
        rw, rh = x1 - x0, y1 - y0
        mask = np.zeros((rh, rw), np.uint8)
        cv2.fillPoly(mask, [np.round((uv - [x0, y0]) * 16).astype(np.int32)], 1, cv2.LINE_8, 4)
        # plane depth: 1/z = g . [u, v, 1] with g = K^-T n / (n . p)
        d = float(np.dot(normal_c, pc[0]))
        if abs(d) < 1e-9:
            continue
        g = (k_inv.T @ normal_c) / d
        us = np.arange(x0, x1, dtype=np.float32)
        vs = np.arange(y0, y1, dtype=np.float32)
        inv_z = (g[0] * us)[None, :] + (g[1] * vs)[:, None] + np.float32(g[2])
        cover = mask.astype(bool) & (inv_z > inv_depth[y0:y1, x0:x1])
        if not cover.any():
            continue
        # mip level from the texel footprint at the surface's nearest visible depth
        z_near = max(float(poly[:, 2].min()), NEAR_M)
        footprint = surf.px_per_m * z_near / f
        level = int(np.clip(np.floor(np.log2(max(footprint, 1e-6))), 0, 6))
        alb, alpha, emit = texture.level(level)
        th, tw = alb.shape[:2]
        m_tex = surf.texel_to_world(tw, th)
        if texture is not surf.texture:  # a back face shows its texture mirrored
            m_tex = m_tex @ np.array([[-1.0, 0, tw], [0, 1, 0], [0, 0, 1]])
        hom = k @ np.column_stack([r_cw, t_cw]) @ m_tex
        shift = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1]], np.float64)
        hom = shift @ hom
        flags = cv2.INTER_LINEAR
        warped = cv2.warpPerspective(alb, hom, (rw, rh), flags=flags, borderMode=cv2.BORDER_REPLICATE)
        if warped.ndim == 2:
            warped = warped[..., None]
        if alpha is not None:
            a = cv2.warpPerspective(alpha, hom, (rw, rh), flags=flags, borderValue=0)
            cover &= a >= 128
        if not cover.any():
            continue
        idx = len(kept)
        kept.append((surf.normal, material, surf.instance))
        sub = albedo[y0:y1, x0:x1]
        sub[cover] = warped[cover].astype(np.float32) / 255.0
        if emit is not None:
            e = cv2.warpPerspective(emit, hom, (rw, rh), flags=flags, borderValue=0)
            emission[y0:y1, x0:x1][cover] = e[cover].astype(np.float32) / 255.0
        else:
            emission[y0:y1, x0:x1][cover] = 0.0
        inv_depth[y0:y1, x0:x1][cover] = inv_z[cover]
        index[y0:y1, x0:x1][cover] = idx
    normals = np.array([k[0] for k in kept] + [[0.0, 0.0, 1.0]], np.float32)
    materials = np.array([k[1] for k in kept] + [0], np.int8)
    instances = np.array([k[2] for k in kept] + [0], np.int32)
    return GBuffer(albedo, emission, inv_depth, index, normals, materials, instances)


def _world_points(gb: GBuffer, pose: Pose, intr: Intrinsics) -> np.ndarray:
    """World position of the surface seen at every pixel (sky pixels: far away)."""
    h, w = gb.inv_depth.shape
    u = (np.arange(w, dtype=np.float32) + 0.5 - intr.cx) / intr.fx
    v = (np.arange(h, dtype=np.float32) + 0.5 - intr.cy) / intr.fy
    z = np.where(gb.inv_depth > 0, 1.0 / np.maximum(gb.inv_depth, 1e-6), FAR_M * 10).astype(np.float32)
    pc = np.stack([u[None, :] * z, v[:, None] * z, z], -1)
    return pc @ pose.rotation.T.astype(np.float32) + pose.centre.astype(np.float32)


@dataclass
class Lighting:
    """Parameters of the day and night illumination and of the sensor."""

    sun_direction: tuple = (0.4, -0.3, 0.85)
    day_ambient: float = 0.55
    day_sun: float = 0.5
    night_ambient: float = 0.025
    lamp_power: float = 30.0
    lamp_reach_m: float = 2.5
    headlight_power: float = 60.0
    headlight_half_angle_deg: float = 16.0
    retro_gain: float = 6.0
    emission_gain: float = 1.6
    glow_sigma_px: float = 9.0
    glow_gain: float = 0.9
    night_exposure: float = 1.0
    night_gamma: float = 0.8
    read_noise: float = 0.012
    shot_noise: float = 0.015
    night_blur_px: float = 1.1
    day_noise: float = 0.006
    # harsher nights (0: off, the default drive unchanged): a horizontal motion smear of this many
    # pixels during the exposure (camera yaw and shake), and veiling glare, a wide halo of every
    # bright source (lamps, lit windows, headlights) over the whole frame, as a dirty windscreen
    # or the lens scatters it
    night_motion_blur_px: float = 0.0
    glare_gain: float = 0.0
    glare_sigma_px: float = 60.0


@dataclass(frozen=True)
class Shot:
    """One frame to render: the camera's pose and intrinsics, the condition (``day`` | ``night``)
    and the image's channels (1 grayscale, 3 RGB)."""

    pose: Pose
    intr: Intrinsics
    condition: str
    channels: int = 1


def shade(
    gb: GBuffer, shot: Shot, lamp_lights: np.ndarray, lighting: Lighting, rng: np.random.Generator
) -> np.ndarray:
    """Shade a geometry buffer into an 8-bit frame for ``shot.condition`` ``day`` or ``night``."""
    pose, intr, condition = shot.pose, shot.intr, shot.condition
    h, w = gb.inv_depth.shape
    ch = gb.albedo.shape[2]
    n = gb.normals[gb.surface]
    sky = gb.surface < 0
    rows = np.linspace(0, 1, h, dtype=np.float32)[:, None]
    if condition == "day":
        sun = np.asarray(lighting.sun_direction, np.float32)
        sun /= np.linalg.norm(sun)
        lambert = np.abs(n @ sun)  # two-sided: facades on either side get light
        irr = lighting.day_ambient + lighting.day_sun * lambert
        img = gb.albedo * irr[..., None]
        sky_val = (0.92 - 0.25 * rows) * np.ones((1, w), np.float32)
        img[sky] = sky_val[sky][:, None]
        img = img + rng.normal(0, lighting.day_noise, img.shape).astype(np.float32)
    elif condition == "night":
        px, py, pz = np.moveaxis(_world_points(gb, pose, intr), -1, 0)
        nx, ny, nz = np.moveaxis(n, -1, 0)
        irr = np.full((h, w), lighting.night_ambient, np.float32)
        reach2 = np.float32(lighting.lamp_reach_m**2)
        near = np.linalg.norm(lamp_lights - pose.centre, axis=1) < 60.0 if len(lamp_lights) else []
        for lx, ly, lz in np.asarray(lamp_lights, np.float32)[near]:
            dx, dy, dz = lx - px, ly - py, lz - pz
            dist2 = dx * dx + dy * dy + dz * dz
            cos = np.abs(dx * nx + dy * ny + dz * nz) / np.sqrt(dist2 + 1e-6)
            irr += np.float32(lighting.lamp_power) * cos / (dist2 + reach2)
        # headlights sit below the camera and look along its axis, a little down
        hx, hy, hz = pose.centre.astype(np.float32) - np.float32([0, 0, 0.7])
        axis = pose.rotation[:, 2].astype(np.float32) - np.float32([0, 0, 0.05])
        axis /= np.linalg.norm(axis)
        dx, dy, dz = px - hx, py - hy, pz - hz
        dist = np.sqrt(dx * dx + dy * dy + dz * dz) + np.float32(1e-6)
        cos_axis = (dx * axis[0] + dy * axis[1] + dz * axis[2]) / dist
        angle = np.degrees(np.arccos(np.clip(cos_axis, -1, 1)))
        cone = np.exp(-((angle / np.float32(lighting.headlight_half_angle_deg)) ** 2))
        cos_in = np.abs(dx * nx + dy * ny + dz * nz) / dist
        head_irr = np.float32(lighting.headlight_power) * cone / (dist * dist + 4.0)
        retro = gb.materials[gb.surface] == 1
        irr += np.where(retro, np.float32(lighting.retro_gain) * head_irr, head_irr * cos_in)
        img = gb.albedo * irr[..., None]
        img += lighting.emission_gain * gb.emission[..., None]
        sky_val = (0.03 + 0.04 * rows) * np.ones((1, w), np.float32)
        img[sky] = sky_val[sky][:, None]
        bright = np.clip(img.max(-1) - 0.6, 0, None) + gb.emission
        glow = cv2.GaussianBlur(bright, (0, 0), lighting.glow_sigma_px)
        img += lighting.glow_gain * glow[..., None]
        if lighting.glare_gain > 0:
            veil = cv2.GaussianBlur(bright, (0, 0), lighting.glare_sigma_px)
            img += lighting.glare_gain * veil[..., None]
        img = np.clip(img * lighting.night_exposure, 0, None)
        if lighting.night_blur_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), lighting.night_blur_px)
            if img.ndim == 2:
                img = img[..., None]
        if lighting.night_motion_blur_px >= 1:
            length = int(round(lighting.night_motion_blur_px))
            kernel = np.full((1, length), 1.0 / length, np.float32)
            img = cv2.filter2D(img, -1, kernel, borderType=cv2.BORDER_REFLECT)
            if img.ndim == 2:
                img = img[..., None]
        # signal-dependent (shot) noise plus read noise, then the camera's tone curve
        sigma = np.sqrt(lighting.read_noise**2 + lighting.shot_noise * np.clip(img, 0, 1) / 10)
        img = img + sigma * rng.standard_normal(img.shape).astype(np.float32)
        img = np.clip(img, 0, 1) ** lighting.night_gamma
    else:
        raise ValueError(f"condition must be 'day' or 'night', got {condition!r}")
    out = np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return out[..., 0] if ch == 1 else out


def render(
    surfaces: list[Surface], shot: Shot, lamp_lights: np.ndarray, lighting: Lighting, rng: np.random.Generator
) -> tuple[np.ndarray, GBuffer]:
    """Render one frame; returns the 8-bit image and the geometry buffer (for masks)."""
    gb = geometry_pass(surfaces, shot.pose, shot.intr, shot.channels)
    return shade(gb, shot, lamp_lights, lighting, rng), gb
