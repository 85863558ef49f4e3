"""The renderer: masks, projection, and the night model."""

from __future__ import annotations

import numpy as np
import pytest

from night_pipeline.geometry import Intrinsics, Pose, camera_rotation, project
from night_pipeline.synthetic import textures as tx
from night_pipeline.synthetic.render import Lighting, Shot, geometry_pass, render
from night_pipeline.synthetic.world import Surface, build_world, vertical_quad

INTR = Intrinsics.from_fov(320, 256, 60.0)
NO_NOISE = Lighting(day_noise=0.0)


@pytest.fixture(scope="module")
def world():
    return build_world({"route_length_m": 80.0, "texture_px_per_m": 24.0, "sign_spacing_m": [8.0, 10.0],
                        "tree_spacing_m": 20.0}, seed=3)


def _pose(world, s, lateral=-1.75):
    p, h = world.route.at(s, lateral)
    return Pose(p + [0.0, 0.0, 1.4], camera_rotation(float(h), np.radians(-2.0)))


def _sign_in_view(world, min_px=60):
    """A pose and a traffic sign well visible from it."""
    for obj in world.objects:
        if obj.category != "traffic_sign":
            continue
        for back in (12.0, 9.0, 15.0, 7.0):
            pose = _pose(world, obj.attributes["s"] - back)
            gb = geometry_pass(world.all_surfaces(), pose, INTR, 1)
            if (gb.instance == obj.instance).sum() >= min_px:
                return pose, obj, gb
    raise AssertionError("no traffic sign is visible anywhere on the test route")


def test_mask_covers_exactly_the_pixels_the_object_was_drawn_on(world):
    pose, sign, gb = _sign_in_view(world)
    mask = gb.instance == sign.instance
    rng = np.random.default_rng
    with_sign, _ = render(world.all_surfaces(), Shot(pose, INTR, "day"), world.lamp_lights, NO_NOISE, rng(0))
    others = [s for s in world.all_surfaces() if s.instance != sign.instance]
    without, _ = render(others, Shot(pose, INTR, "day"), world.lamp_lights, NO_NOISE, rng(0))
    changed = with_sign != without
    assert not (changed & ~mask).any(), "pixels outside the mask changed when the sign was drawn"
    assert changed[mask].mean() > 0.9, "the mask claims pixels the sign did not change"


def test_occlusion_keeps_the_nearest_surface():
    far = Surface(vertical_quad([10.0, 0, 0], [-1.0, 0, 0], 4.0, 4.0), tx.plain((200, 200, 200)), 16, 1)
    near = Surface(vertical_quad([5.0, 0, 0], [-1.0, 0, 0], 1.0, 1.0, 1.0), tx.plain((50, 50, 50)), 16, 2)
    for texture in (far.texture, near.texture):
        tx.to_gray(texture)
    pose = Pose(np.array([0.0, 0.0, 1.5]), camera_rotation(0.0))
    for order in ([far, near], [near, far]):
        gb = geometry_pass(order, pose, INTR, 1)
        centre = gb.instance[INTR.height // 2, INTR.width // 2]
        assert centre == 2, "the nearer quad must win whatever the drawing order"
        assert (gb.instance == 1).sum() > (gb.instance == 2).sum() > 0


def test_known_point_projects_where_the_pose_says():
    marker_centre = np.array([12.0, 1.3, 2.1])
    size = 0.3
    quad = vertical_quad(marker_centre - [0, 0, size / 2], [-1.0, 0.0, 0.0], size, size)
    marker = Surface(quad, tx.to_gray(tx.plain((255, 255, 255))), 64, 7)
    pose = Pose(np.array([0.5, -0.4, 1.5]), camera_rotation(np.radians(4.0), np.radians(3.0), 0.02))
    gb = geometry_pass([marker], pose, INTR, 1)
    ys, xs = np.nonzero(gb.instance == 7)
    assert len(xs) > 20
    uv, z = project(marker_centre, pose, INTR)
    # pixel (i, j) covers [i, i+1): its centre is at i + 0.5
    assert z[0] > 0
    assert abs(xs.mean() + 0.5 - uv[0, 0]) < 0.5
    assert abs(ys.mean() + 0.5 - uv[0, 1]) < 0.5


def test_night_is_darker_and_noisier_yet_signs_stay_visible(world):
    pose, sign, gb = _sign_in_view(world)
    mask = gb.instance == sign.instance
    rng = np.random.default_rng
    day, _ = render(world.all_surfaces(), Shot(pose, INTR, "day"), world.lamp_lights, Lighting(), rng(0))
    night = Shot(pose, INTR, "night")
    night_a, _ = render(world.all_surfaces(), night, world.lamp_lights, Lighting(), rng(0))
    night_b, _ = render(world.all_surfaces(), night, world.lamp_lights, Lighting(), rng(1))
    day_b, _ = render(world.all_surfaces(), Shot(pose, INTR, "day"), world.lamp_lights, Lighting(), rng(1))
    assert night_a.mean() < 0.5 * day.mean()
    night_noise = np.std(night_a.astype(float) - night_b)
    day_noise = np.std(day.astype(float) - day_b)
    assert night_noise > 1.5 * day_noise
    # the retro-reflective face stands out of its dark surroundings
    ys, xs = np.nonzero(mask)
    y0, y1 = max(ys.min() - 8, 0), min(ys.max() + 9, INTR.height)
    x0, x1 = max(xs.min() - 8, 0), min(xs.max() + 9, INTR.width)
    ring = np.zeros_like(mask)
    ring[y0:y1, x0:x1] = True
    ring &= gb.instance == 0
    assert night_a[mask].mean() > 2.0 * night_a[ring].mean()
    assert night_a[mask].std() > 8, "the sign's face keeps its design at night"


def _best_lut_r2(night: np.ndarray, day: np.ndarray) -> float:
    """Share of day variance explained by the best global mapping night -> day (least squares)."""
    n, d = night.ravel().astype(int), day.ravel().astype(float)
    counts = np.bincount(n, minlength=256)
    sums = np.bincount(n, weights=d, minlength=256)
    lut = np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)
    residual = d - lut[n]
    return 1.0 - residual.var() / d.var()


def test_no_global_tone_curve_undoes_the_night(world):
    from skimage.exposure import match_histograms

    r2, hist_err = [], []
    for s in (15.0, 35.0, 55.0):
        pose = _pose(world, s)
        day, _ = render(world.all_surfaces(), Shot(pose, INTR, "day"), world.lamp_lights, Lighting(),
                        np.random.default_rng(0))
        night, _ = render(world.all_surfaces(), Shot(pose, INTR, "night"), world.lamp_lights, Lighting(),
                          np.random.default_rng(0))
        r2.append(_best_lut_r2(night, day))
        matched = match_histograms(night, day)
        hist_err.append(np.abs(matched.astype(float) - day).mean())
    # the least-squares lookup table is the best any global curve can do, and it explains
    # well under half of what the day frame shows; histogram matching leaves a large error
    assert max(r2) < 0.5, r2
    assert min(hist_err) > 20, hist_err
