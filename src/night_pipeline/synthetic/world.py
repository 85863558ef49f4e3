"""The 3-D world of the synthetic drive: a route, textured planar surfaces and objects.

Everything is a planar quadrilateral with a texture (``Surface``). Objects (traffic signs,
street lamps, trees, cars, pedestrians, bicycles) are groups of surfaces sharing one
instance id, so the renderer's id buffer gives their instance masks directly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from night_pipeline.synthetic import textures as tx

STATIC_CLASSES = ("traffic_sign", "street_lamp")
DYNAMIC_CLASSES = ("car", "person", "bicycle")
ANNOTATED_CLASSES = STATIC_CLASSES + DYNAMIC_CLASSES
UP = np.array([0.0, 0.0, 1.0])


@dataclass
class Surface:
    """A planar quad ``p0, p1, p2, p3``; texture row 0 / column 0 sits at ``p0``,
    columns run along ``p1 - p0`` and rows along ``p3 - p0``.

    ``material`` is ``diffuse`` or ``retro`` (retro-reflective: returns the headlights to the
    camera). ``back`` is what is seen from behind (``None``: the same texture, two-sided).
    """

    corners: np.ndarray
    texture: tx.Texture
    px_per_m: float
    instance: int = 0
    material: str = "diffuse"
    back: tx.Texture | None = None

    @property
    def normal(self) -> np.ndarray:
        u = self.corners[1] - self.corners[0]
        v = self.corners[3] - self.corners[0]
        n = np.cross(v, u)
        return n / np.linalg.norm(n)

    def texel_to_world(self, width: int, height: int) -> np.ndarray:
        """4x3 map from texel ``(col, row, 1)`` of a ``width x height`` texture to homogeneous
        world points ``(X, Y, Z, W)``.

        Exact for any planar quadrilateral, not only parallelograms: the texture's corners land
        on the four corners, so road segments along a curve (trapezoids) meet without seams.
        """
        p0, p1, p2, p3 = self.corners
        u, v = p1 - p0, p3 - p0
        ab = np.linalg.lstsq(np.column_stack([u, v]), p2 - p0, rcond=None)[0]
        square = np.float32([[0, 0], [1, 0], [1, 1], [0, 1]])
        plane = np.float32([[0, 0], [1, 0], ab, [0, 1]])
        unit_to_plane = cv2.getPerspectiveTransform(square, plane).astype(np.float64)
        texel_to_plane = unit_to_plane @ np.diag([1.0 / width, 1.0 / height, 1.0])
        plane_to_world = np.vstack([np.column_stack([u, v, p0]), [0.0, 0.0, 1.0]])
        return plane_to_world @ texel_to_plane


@dataclass
class WorldObject:
    """An annotated object: class, stable identity across frames, and its surfaces."""

    instance: int
    category: str
    object_id: str
    surfaces: list[Surface]
    position: np.ndarray
    attributes: dict = field(default_factory=dict)


@dataclass
class Route:
    """The road's centre line, sampled densely by arc length ``s``."""

    s: np.ndarray
    xy: np.ndarray
    heading: np.ndarray

    @classmethod
    def generate(cls, rng: np.random.Generator, length_m: float, margin_m: float,
                 max_turn_deg: float, step_m: float = 0.25) -> Route:
        s = np.arange(-margin_m, length_m + 2 * margin_m + step_m, step_m)
        heading = np.zeros_like(s)
        for period in (length_m / 1.5, length_m / 3.7):
            amp = np.radians(max_turn_deg) * rng.uniform(0.3, 0.6)
            heading += amp * np.sin(2 * np.pi * s / period + rng.uniform(0, 2 * np.pi))
        heading += rng.uniform(0, 2 * np.pi)
        dx, dy = np.cos(heading) * step_m, np.sin(heading) * step_m
        xy = np.stack([np.cumsum(dx), np.cumsum(dy)], 1)
        xy -= np.interp(0.0, s, xy[:, 0]), np.interp(0.0, s, xy[:, 1])
        return cls(s, xy, heading)

    def at(self, s: float | np.ndarray, lateral: float | np.ndarray = 0.0):
        """Ground point at arc length ``s`` and signed lateral offset (positive = left),
        and the heading there."""
        s = np.asarray(s, dtype=float)
        x = np.interp(s, self.s, self.xy[:, 0])
        y = np.interp(s, self.s, self.xy[:, 1])
        h = np.interp(s, self.s, np.unwrap(self.heading))
        left = np.stack([-np.sin(h), np.cos(h)], -1)
        p = np.stack([x, y], -1) + left * np.asarray(lateral, dtype=float)[..., None]
        return np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], -1), h

    def tangent(self, s: float) -> np.ndarray:
        _, h = self.at(s)
        return np.array([np.cos(h), np.sin(h), 0.0])


def vertical_quad(centre_bottom: np.ndarray, facing: np.ndarray, width: float, height: float,
                  bottom: float = 0.0) -> np.ndarray:
    """Corners of an upright rectangle whose front faces direction ``facing`` (horizontal)."""
    f = np.asarray(facing, dtype=float)
    f = f / np.linalg.norm(f)
    right = np.cross(UP, f)  # seen from the front, texture columns run to the viewer's right
    c = np.asarray(centre_bottom, dtype=float) + UP * bottom
    top_left = c - right * width / 2 + UP * height
    return np.array([top_left, top_left + right * width, top_left + right * width - UP * height,
                     top_left - UP * height])


def ground_quad(
    route: Route, span: tuple[float, float], lateral: tuple[float, float], z: float = 0.0
) -> np.ndarray:
    """Ground strip between arc lengths ``span = (s0, s1)`` and lateral offsets
    ``lateral = (lat_a, lat_b)``, ``lat_a > lat_b``."""
    (s0, s1), (lat_a, lat_b) = span, lateral
    (a0, _), (a1, _) = route.at(s0, lat_a), route.at(s1, lat_a)
    (b0, _), (b1, _) = route.at(s0, lat_b), route.at(s1, lat_b)
    q = np.array([a0, a1, b1, b0])
    q[:, 2] = z
    return q


@dataclass
class World:
    """The static world; dynamic objects are placed per traversal (``dynamics.py``)."""

    route: Route
    surfaces: list[Surface]
    objects: list[WorldObject]
    lamp_lights: np.ndarray  # (L, 3) world positions of the lamps' light sources
    road_half_width: float
    lane_width: float
    length_m: float

    def all_surfaces(self, extra_objects=()):
        out = list(self.surfaces)
        for obj in list(self.objects) + list(extra_objects):
            out.extend(obj.surfaces)
        return out


def _cross_pole(
    base: np.ndarray, facing: np.ndarray, size: tuple[float, float], texture: tx.Texture, instance: int
) -> list[Surface]:
    """A pole of ``size = (width, height)`` as two crossed upright quads, so it never vanishes edge-on."""
    width, height = size
    f = np.asarray(facing, float) / np.linalg.norm(facing)
    side = np.cross(UP, f)
    out = []
    for d in ((f + side) / np.sqrt(2), (f - side) / np.sqrt(2)):
        out.append(Surface(vertical_quad(base, d, width, height), texture, 64 / max(width, 0.05),
                           instance))
    return out


def build_world(params: dict, seed: int, rgb: bool = False) -> World:
    """Build the static world from the ``world`` parameters of ``parameters_synthetic.yml``."""
    rng = np.random.default_rng(seed)
    length = float(params["route_length_m"])
    margin = 40.0
    route = Route.generate(rng, length, margin, float(params.get("max_turn_deg", 25.0)))
    lane = float(params.get("lane_width_m", 3.5))
    parking = float(params.get("parking_width_m", 2.0))
    half = lane + parking
    walk = float(params.get("sidewalk_width_m", 2.5))
    ppm = float(params.get("texture_px_per_m", 40.0))
    s_min, s_max = -margin / 2, length + 1.5 * margin
    surfaces: list[Surface] = []
    objects: list[WorldObject] = []

    seg = 4.0
    s = s_min
    while s < s_max:
        s1 = s + seg
        road = tx.asphalt(rng, (int(seg * ppm), int(2 * half * ppm)), ppm, lane, s % 9.0)
        surfaces.append(Surface(ground_quad(route, (s, s1), (half, -half)), road, ppm))
        for sign in (1, -1):
            walk_tex = tx.sidewalk(rng, int(seg * ppm), int(walk * ppm), ppm)
            a, b = (half + walk, half) if sign > 0 else (-half, -half - walk)
            surfaces.append(Surface(ground_quad(route, (s, s1), (a, b), 0.0), walk_tex, ppm))
        s = s1
    verge = tx.plain((95, 105, 80), 64, 64, rng, 12)
    s = s_min
    while s < s_max:
        for sign in (1, -1):
            a, b = (40.0, half + walk) if sign > 0 else (-half - walk, -40.0)
            surfaces.append(Surface(ground_quad(route, (s, s + 10.0), (a, b), -0.01), verge, 8.0))
        s += 10.0

    lit_share = float(params.get("lit_window_share", 0.3))
    for sign in (1, -1):
        s = s_min + rng.uniform(0, 5)
        while s < s_max:
            lot = rng.uniform(*params.get("building_length_m", [8.0, 20.0]))
            height = rng.uniform(*params.get("building_height_m", [6.0, 15.0]))
            setback = half + walk + rng.uniform(0.0, 2.0)
            lat = setback * sign
            (pa, _), (pb, _) = route.at(s, lat), route.at(s + lot, lat)
            if sign < 0:  # right side: seen from the road, texture columns run backwards
                pa, pb = pb, pa
            width = float(np.linalg.norm(pb - pa))
            tex = tx.facade(rng, int(width * ppm), int(height * ppm), ppm, lit_share)
            top_left = pa + UP * height
            top_right = pb + UP * height
            surfaces.append(Surface(np.array([top_left, top_right, pb, pa]), tex, ppm))
            depth = rng.uniform(8, 14)
            side_tex = tx.plain(tex.albedo.reshape(-1, 3).mean(0) * 0.8, 32, 32, rng, 8)
            away = np.array([*route.at(s, 0)[0][:2] - route.at(s, lat)[0][:2], 0.0])
            away = -away / (np.linalg.norm(away) + 1e-9)
            for corner in (pa, pb):
                quad = np.array([corner + UP * height, corner + away * depth + UP * height,
                                 corner + away * depth, corner])
                surfaces.append(Surface(quad, side_tex, 4.0))
            s += lot + (rng.uniform(0.5, 6.0) if rng.random() < 0.4 else 0.0)

    instance = 1
    designs = list(params.get("sign_designs", tx.SIGN_DESIGNS))
    pole_tex = tx.plain((150, 150, 155), 8, 8)
    back_tex = tx.plain((120, 120, 125), 8, 8)
    s = rng.uniform(5, 15)
    k = 0
    while s < length + 20:
        side = 1 if rng.random() < float(params.get("left_sign_share", 0.25)) else -1
        lateral = side * (half + 0.6)
        base, _ = route.at(s, lateral)
        face_dir = -route.tangent(s)
        # turn the face a little towards the road so it is seen well on approach
        yaw = np.radians(rng.uniform(10, 25)) * side
        c, sn = np.cos(yaw), np.sin(yaw)
        face_dir = np.array([c * face_dir[0] - sn * face_dir[1], sn * face_dir[0] + c * face_dir[1], 0])
        size = rng.uniform(*params.get("sign_size_m", [0.6, 0.9]))
        bottom = rng.uniform(1.9, 2.4)
        design = designs[k % len(designs)] if rng.random() < 0.7 else str(rng.choice(designs))
        face, label = tx.sign_face(rng, design)
        face_quad = vertical_quad(base, face_dir, size, size, bottom) + face_dir * 0.06
        surfaces_obj = [Surface(face_quad, face, 128 / size, instance, "retro", back_tex)]
        surfaces.extend(_cross_pole(base, face_dir, (0.06, bottom + size / 2), pole_tex, 0))
        objects.append(WorldObject(instance, "traffic_sign", f"traffic_sign_{k:03d}", surfaces_obj,
                                   face_quad.mean(0), {"design": design, "label": label,
                                                       "s": float(s), "side": side}))
        instance += 1
        k += 1
        s += rng.uniform(*params.get("sign_spacing_m", [14.0, 26.0]))

    lamps = []
    lamp_pole = tx.plain((110, 112, 118), 8, 8)
    head = tx.lamp_head()
    s = rng.uniform(0, 10)
    k = 0
    spacing = float(params.get("lamp_spacing_m", 30.0))
    while s < length + 60:
        side = 1 if k % 2 else -1
        lateral = side * (half + 0.4)
        base, _ = route.at(s, lateral)
        toward_road = np.array([*(route.at(s, 0)[0][:2] - base[:2]), 0.0])
        toward_road /= np.linalg.norm(toward_road)
        pole_h, arm = 7.0, 1.6
        surf = _cross_pole(base, -route.tangent(s), (0.16, pole_h), lamp_pole, instance)
        end = base + toward_road * arm + UP * pole_h
        tang = route.tangent(s)
        arm_quad = np.array([base + UP * (pole_h + 0.15) - tang * 0.05, end + UP * 0.15 - tang * 0.05,
                             end - tang * 0.05, base + UP * pole_h - tang * 0.05])
        surf.append(Surface(arm_quad, lamp_pole, 8.0, instance))
        hw = 0.35
        # the head's underside faces down: its texture rows run along the road
        c0 = end - toward_road * 0.5
        head_quad = np.array([c0 + tang * hw, c0 + tang * hw + toward_road * 0.7,
                              c0 - tang * hw + toward_road * 0.7, c0 - tang * hw])
        if np.dot(Surface(head_quad, head, 1.0).normal, UP) > 0:
            head_quad = head_quad[[3, 2, 1, 0]]
        surf.append(Surface(head_quad, head, 45.0, instance))
        objects.append(WorldObject(instance, "street_lamp", f"street_lamp_{k:03d}", surf,
                                   base + UP * pole_h / 2, {"s": float(s), "side": side}))
        lamps.append(end - toward_road * 0.15 - UP * 0.15)
        instance += 1
        k += 1
        s += spacing * rng.uniform(0.85, 1.15)

    tree_every = params.get("tree_spacing_m")
    if tree_every:
        s = rng.uniform(0, tree_every)
        while s < length + 40:
            side = 1 if rng.random() < 0.5 else -1
            base, _ = route.at(s, side * (half + walk - 0.6))
            t = tx.tree(rng)
            for surf in _cross_pole(base, route.tangent(s), (3.0, 5.0), t, 0):
                surf.px_per_m = 40.0
                surfaces.append(surf)
            s += tree_every * rng.uniform(0.6, 1.4)

    if not rgb:
        _to_gray(surfaces, objects)
    return World(route, surfaces, objects, np.array(lamps), half, lane, length)


def _to_gray(surfaces, objects) -> None:
    """Convert every texture to one channel once, so the renderer works on gray frames."""
    seen: set[int] = set()
    for surf in list(surfaces) + [s for o in objects for s in o.surfaces]:
        for texture in (surf.texture, surf.back):
            if texture is not None and id(texture) not in seen:
                seen.add(id(texture))
                tx.to_gray(texture)
