"""Dynamic objects of one traversal: parked and oncoming cars, pedestrians, bicycles.

They are placed independently in every traversal (its own random stream) and may move
along the route while it is driven, so no two traversals see the same ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from night_pipeline.synthetic import textures as tx
from night_pipeline.synthetic.world import UP, Surface, World, WorldObject, vertical_quad

CAR_SIZE_M = (4.3, 1.8, 1.5)  # length, width, height


@dataclass
class Mover:
    """An object placed at arc length ``s0`` and lateral offset, moving at ``speed`` m/s
    along the route (negative: against the driving direction)."""

    instance: int
    category: str
    object_id: str
    s0: float
    lateral: float
    speed: float
    heading_sign: int  # +1 faces along the route, -1 against it
    textures: dict

    def at(self, world: World, t: float) -> WorldObject:
        """The object's surfaces at time ``t`` seconds after the traversal started."""
        s = self.s0 + self.speed * t
        base, _ = world.route.at(s, self.lateral)
        forward = world.route.tangent(s) * self.heading_sign
        if self.category == "car":
            surfaces = _car_surfaces(base, forward, self.textures, self.instance)
        elif self.category == "person":
            surfaces = [Surface(vertical_quad(base, -forward, 0.55, 1.75), self.textures["body"],
                                80.0, self.instance)]
        else:  # bicycle, seen from the side: its plane contains the direction of travel
            side = np.cross(UP, forward)
            surfaces = [Surface(vertical_quad(base, side, 1.75, 1.15), self.textures["body"], 68.0,
                                self.instance)]
        return WorldObject(self.instance, self.category, self.object_id, surfaces, base)


def _car_surfaces(base, forward, textures, instance) -> list[Surface]:
    length, width, height = CAR_SIZE_M
    f = forward / np.linalg.norm(forward)
    left = np.cross(UP, f)
    out = []
    for sgn, key in ((1, "front"), (-1, "back")):
        c = base + f * sgn * length / 2
        out.append(Surface(vertical_quad(c, f * sgn, width, height, 0.15), textures[key], 60.0, instance))
    for sgn in (1, -1):
        c = base + left * sgn * width / 2
        out.append(Surface(vertical_quad(c, left * sgn, length, height, 0.15), textures["side"], 30.0,
                           instance))
    return out


def place_dynamic_objects(world: World, rng: np.random.Generator, densities: dict,
                          first_instance: int) -> list[Mover]:
    """Place cars, pedestrians and bicycles along the route for one traversal.

    ``densities`` gives objects per 100 m: ``parked_cars``, ``oncoming_cars``, ``pedestrians``,
    ``bicycles``. Oncoming cars are spread far enough ahead to be met throughout the drive.
    """
    length = world.length_m
    lane, half = world.lane_width, world.road_half_width
    movers: list[Mover] = []
    instance = first_instance
    counts = {"car": 0, "person": 0, "bicycle": 0}

    def add(category, motion, textures):
        """``motion``: start arc length, lateral offset, speed and heading sign."""
        nonlocal instance
        s0, lateral, speed, heading_sign = motion
        movers.append(Mover(instance, category, f"{category}_{counts[category]:03d}", float(s0),
                            float(lateral), float(speed), heading_sign, textures))
        counts[category] += 1
        instance += 1

    def car_textures():
        body = rng.uniform(30, 230, 3)
        return {"front": tx.car_end(rng, body, 72, 60, True), "back": tx.car_end(rng, body, 72, 60, False),
                "side": tx.car_side(rng, body, 129, 45)}

    def spaced(n, lo, hi, min_gap):
        """``n`` positions in ``[lo, hi]`` at least ``min_gap`` apart (fewer if they do not fit)."""
        picks: list[float] = []
        for _ in range(n * 20):
            if len(picks) == n:
                break
            p = rng.uniform(lo, hi)
            if all(abs(p - q) >= min_gap for q in picks):
                picks.append(p)
        return sorted(picks)

    n = rng.poisson(densities.get("parked_cars", 0.0) * length / 100)
    for s0 in spaced(int(n), 5, length + 30, 6.0):
        side = 1 if rng.random() < 0.4 else -1
        add("car", (s0, side * (half - 1.0), 0.0, 1 if rng.random() < 0.8 else -1), car_textures())
    n = rng.poisson(densities.get("oncoming_cars", 0.0) * length / 100)
    for s0 in spaced(int(n), 20, 2.5 * length, 12.0):
        add("car", (s0, lane / 2, -rng.uniform(6, 12), -1), car_textures())
    n = rng.poisson(densities.get("pedestrians", 0.0) * length / 100)
    for s0 in spaced(int(n), 3, length + 30, 1.0):
        side = 1 if rng.random() < 0.5 else -1
        lateral = side * (half + rng.uniform(0.4, 2.0))
        direction = 1 if rng.random() < 0.5 else -1
        motion = (s0, lateral, direction * rng.uniform(0.0, 1.5), direction)
        add("person", motion, {"body": tx.pedestrian(rng)})
    n = rng.poisson(densities.get("bicycles", 0.0) * length / 100)
    for s0 in spaced(int(n), 3, length + 30, 3.0):
        side = 1 if rng.random() < 0.5 else -1
        speed = rng.uniform(0, 5) if side < 0 else 0.0
        add("bicycle", (s0, side * (half - 0.6), speed, 1), {"body": tx.bicycle(rng)})
    return movers
