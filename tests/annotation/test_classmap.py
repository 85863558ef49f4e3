"""The class map: aliases, roles, ignore list and its own validation."""

import pytest

from night_pipeline.annotation.classmap import ClassMap, UnknownClassError


def test_resolve_aliases_case_insensitive_and_ignore():
    cmap = ClassMap.from_params(
        {
            "classes": ["traffic_sign", "street_lamp", "car"],
            "aliases": {"sign": "traffic_sign", "Traffic-Sign": "traffic_sign"},
            "static": ["traffic_sign", "street_lamp"],
            "dynamic": ["car"],
            "ignore": ["tree"],
        }
    )
    assert cmap.resolve("SIGN") == "traffic_sign"
    assert cmap.resolve("traffic-sign") == "traffic_sign"
    assert cmap.resolve(" car ") == "car"
    assert cmap.resolve("Tree") is None
    with pytest.raises(UnknownClassError, match="unknown class 'boat' in f.json"):
        cmap.resolve("boat", where="f.json")
    assert cmap.label("car") == 3
    assert [c["supercategory"] for c in cmap.categories()] == ["static", "static", "dynamic"]


def test_unlisted_classes_are_dynamic():
    cmap = ClassMap(classes=["traffic_sign", "dog"], static=["traffic_sign"])
    assert cmap.role("dog") == "dynamic"
    assert ClassMap(classes=["dog"], unlisted_dynamic=False).role("dog") == "static"


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"classes": []}, "'classes' is empty"),
        ({"classes": ["a"], "aliases": {"b": "c"}}, "alias 'b' points to 'c'"),
        ({"classes": ["a"], "static": ["z"]}, "static lists"),
        ({"classes": ["a"], "static": ["a"], "dynamic": ["a"]}, "both static and dynamic"),
        ({"classes": ["a"], "ignore": ["a"]}, "ignored but also canonical"),
        ({"classes": ["a", "A"]}, "duplicate canonical"),
        ({"classes": ["a"], "colour": 1}, "unknown keys"),
    ],
)
def test_bad_class_maps(params, message):
    with pytest.raises(ValueError, match=message):
        ClassMap.from_params(params)
