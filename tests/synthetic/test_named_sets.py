"""The harder benchmarks of conf/quality (``synthetic.named_sets``): the generator honours them —
query traversals a lane aside with their own headings, and a harsher night (less light, more
noise, motion smear, glare) — and the default drive is what it was without them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.conftest import load_parameters

from night_pipeline.geometry import Intrinsics, Pose, camera_rotation, quaternion_to_rotation
from night_pipeline.synthetic import spec
from night_pipeline.synthetic.drive import plan_traversal
from night_pipeline.synthetic.render import Lighting, Shot, render
from night_pipeline.synthetic.world import build_world

INTR = Intrinsics.from_fov(320, 256, 60.0)


@pytest.fixture(scope="module")
def quality():
    return load_parameters("quality")["synthetic"]


@pytest.fixture(scope="module")
def world():
    return build_world(
        {
            "route_length_m": 80.0,
            "texture_px_per_m": 24.0,
            "sign_spacing_m": [8.0, 10.0],
            "tree_spacing_m": 20.0,
        },
        seed=3,
    )


def _plan(world, params, name):
    trav = next(t for t in params["traversals"] if t["name"] == name)
    return plan_traversal(world, trav, params, "png", np.random.default_rng(0))


def _yaw(row) -> float:
    r = quaternion_to_rotation([row.qw, row.qx, row.qy, row.qz])
    forward = r[:, 2]  # the camera's optical axis in the world
    return float(np.degrees(np.arctan2(forward[1], forward[0])))


def test_the_named_sets_are_valid_drives_and_none_is_the_default(quality):
    assert quality["named_set"] is None
    assert set(quality["named_sets"]) == {"viewpoint", "harsh_night", "hard"}
    default = spec.apply_named_set(quality)
    assert "named_sets" not in default and "named_set" not in default
    for name in quality["named_sets"]:
        spec.validate(spec.apply_named_set({**quality, "named_set": name}))
    hard = spec.apply_named_set({**quality, "named_set": "hard"})
    assert hard["traversals"] == spec.apply_named_set({**quality, "named_set": "viewpoint"})["traversals"]
    assert hard["lighting"] == quality["named_sets"]["harsh_night"]["lighting"]
    assert hard["world"] == default["world"] and hard["seed"] == default["seed"]
    offsets = {t["name"]: abs(t.get("lateral_offset_m", 0.0)) for t in hard["traversals"]}
    assert offsets["day_1"] == 0.0 and max(offsets.values()) == pytest.approx(3.0)


def test_a_query_traversal_drives_where_its_offsets_say(world, quality):
    hard = spec.apply_named_set({**quality, "named_set": "viewpoint"})
    base = spec.apply_named_set(quality)
    for name in ("night_1", "night_2", "day_2"):
        trav = next(t for t in hard["traversals"] if t["name"] == name)
        moved, same = (
            _plan(world, hard, name),
            _plan(
                world,
                {**base, "traversals": [{**trav, "lateral_offset_m": 0.0, "heading_offset_deg": 0.0}]},
                name,
            ),
        )
        shift = moved[["x", "y"]].to_numpy() - same[["x", "y"]].to_numpy()
        # the same frames and timing, displaced sideways by the offset (perpendicular to the road)
        assert np.linalg.norm(shift, axis=1) == pytest.approx(abs(trav["lateral_offset_m"]), abs=1e-6)
        turn = np.array(
            [_yaw(a) - _yaw(b) for a, b in zip(moved.itertuples(), same.itertuples(), strict=True)]
        )
        turn = (turn + 180) % 360 - 180
        assert turn == pytest.approx(trav["heading_offset_deg"], abs=0.05)


def test_the_harsh_night_is_darker_noisier_smeared_and_glares(world, quality):
    harsh = Lighting(**quality["named_sets"]["harsh_night"]["lighting"])
    p, h = world.route.at(30.0, -1.75)
    shot = Shot(Pose(p + [0.0, 0.0, 1.4], camera_rotation(float(h), np.radians(-2.0))), INTR, "night")

    def frame(lighting, seed=0):
        return render(world.all_surfaces(), shot, world.lamp_lights, lighting, np.random.default_rng(seed))[0]

    default, default_b, night, night_b = (
        frame(Lighting()),
        frame(Lighting(), 1),
        frame(harsh),
        frame(harsh, 1),
    )
    assert night.mean() < default.mean()
    assert np.std(night.astype(float) - night_b) > 1.3 * np.std(default.astype(float) - default_b)
    noiseless = {"read_noise": 0.0, "shot_noise": 0.0}
    still = frame(dataclasses.replace(Lighting(), **noiseless))
    smeared = frame(dataclasses.replace(Lighting(), night_motion_blur_px=6.0, **noiseless))
    # the smear is horizontal: it removes horizontal detail, far less vertical
    dx = lambda im: np.abs(np.diff(im.astype(float), axis=1)).mean()  # noqa: E731
    dy = lambda im: np.abs(np.diff(im.astype(float), axis=0)).mean()  # noqa: E731
    assert dx(smeared) < 0.8 * dx(still) and dy(smeared) > 0.95 * dy(still)  # 0.76, 0.97 measured
    glare = frame(dataclasses.replace(Lighting(), glare_gain=0.5, **noiseless))
    assert glare.mean() > still.mean() + 1.0 and (glare.astype(int) >= still).all()


def test_the_default_drive_is_unchanged_by_the_new_knobs(world, quality):
    """Off by default, the knobs leave every pixel and pose as it was."""
    base = spec.apply_named_set(quality)
    explicit = {**base, "traversals": [{**t, "heading_offset_deg": 0.0} for t in base["traversals"]]}
    assert _plan(world, base, "night_1").equals(_plan(world, explicit, "night_1"))
    p, h = world.route.at(30.0, -1.75)
    shot = Shot(Pose(p + [0.0, 0.0, 1.4], camera_rotation(float(h), np.radians(-2.0))), INTR, "night")
    off = dataclasses.replace(Lighting(), night_motion_blur_px=0.0, glare_gain=0.0)
    a = render(world.all_surfaces(), shot, world.lamp_lights, Lighting(), np.random.default_rng(0))[0]
    b = render(world.all_surfaces(), shot, world.lamp_lights, off, np.random.default_rng(0))[0]
    assert np.array_equal(a, b)


def test_a_named_set_naming_an_unknown_key_or_set_is_refused(quality):
    with pytest.raises(spec.ParameterError, match="named_set is 'harder'"):
        spec.apply_named_set({**quality, "named_set": "harder"})
    bad = {**quality, "named_set": "x", "named_sets": {"x": {"lighting": {"glare": 1.0}}}}
    with pytest.raises(spec.ParameterError, match=r"named_sets\.x\.lighting has unknown fields \['glare'\]"):
        spec.apply_named_set(bad)
    bad = {**quality, "named_set": "x", "named_sets": {"x": {"world": {"lane_with_m": 3.0}}}}
    with pytest.raises(spec.ParameterError, match=r"named_sets\.x\.world\.lane_with_m is not a parameter"):
        spec.apply_named_set(bad)
    wide = {**quality, "traversals": [{**quality["traversals"][0], "heading_offset_deg": 40.0}]}
    with pytest.raises(spec.ParameterError, match=r"heading_offset_deg must be a number within \+-30"):
        spec.validate(wide)


def test_conf_base_hard_is_quality_s_hard_set_on_the_demo_drive(quality):
    """`kedro run --env base_hard`: conf/base's drive (its route, world and seed) rendered with
    conf/quality's `hard` set on the traversals conf/base has, in a data folder of its own."""
    base, base_hard = load_parameters("base")["synthetic"], load_parameters("base_hard")["synthetic"]
    drive = spec.apply_named_set(base_hard)
    spec.validate(drive)
    hard = spec.apply_named_set({**quality, "named_set": "hard"})
    by_name = {t["name"]: t for t in hard["traversals"]}
    assert drive["traversals"] == [by_name[t["name"]] for t in base["traversals"]]
    assert drive["lighting"] == hard["lighting"]
    assert drive["world"] == base["world"] and drive["seed"] == base["seed"]
    assert load_parameters("base_hard")["synthetic"]["named_set"] == "hard"


def test_conf_base_viewpoint_is_quality_s_viewpoint_set_on_the_demo_drive(quality):
    """`kedro run --env base_viewpoint`: conf/base_hard's geometry with conf/base's night (one of
    its two factors alone), in a data folder of its own."""
    base = load_parameters("base")["synthetic"]
    drive = spec.apply_named_set(load_parameters("base_viewpoint")["synthetic"])
    spec.validate(drive)
    viewpoint = spec.apply_named_set({**quality, "named_set": "viewpoint"})
    by_name = {t["name"]: t for t in viewpoint["traversals"]}
    assert drive["traversals"] == [by_name[t["name"]] for t in base["traversals"]]
    hard = spec.apply_named_set(load_parameters("base_hard")["synthetic"])
    assert drive["traversals"] == hard["traversals"] and drive["lighting"] == base["lighting"]
    assert drive["world"] == base["world"] and drive["seed"] == base["seed"]


def test_conf_base_harsh_night_is_quality_s_harsh_night_on_the_demo_drive(quality):
    """`kedro run --env base_harsh_night`: conf/base's traversals under conf/base_hard's night (its
    other factor alone), in a data folder of its own."""
    base = load_parameters("base")["synthetic"]
    drive = spec.apply_named_set(load_parameters("base_harsh_night")["synthetic"])
    spec.validate(drive)
    harsh = spec.apply_named_set({**quality, "named_set": "harsh_night"})
    hard = spec.apply_named_set(load_parameters("base_hard")["synthetic"])
    assert drive["lighting"] == harsh["lighting"] == hard["lighting"] != base["lighting"]
    assert drive["traversals"] == base["traversals"] != hard["traversals"]
    assert drive["world"] == base["world"] and drive["seed"] == base["seed"]
