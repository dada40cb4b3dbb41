"""Split generators: names, determinism, overlap-free placement, and each split's conditions."""

from __future__ import annotations

import itertools
import math
from collections import Counter

import pytest

from sim_robot import library
from sim_robot.backgrounds import UNSEEN_BACKGROUNDS
from sim_robot.lighting import UNSEEN_LIGHTINGS
from sim_robot.scene import WORKSPACE_X, WORKSPACE_Y
from sim_robot.scene_errors import UnknownNameError
from sim_robot.splits import PLACEMENT_MARGIN, SINGLE_LOCATIONS, SPLIT_NAMES, generate, get_split

EXPECTED_SPLITS = ("train", "unseen-objects", "unseen-backgrounds", "unseen-lightings", "single-seen", "single-unseen")


def test_split_names():
    assert SPLIT_NAMES == EXPECTED_SPLITS


def test_unknown_split_suggests():
    with pytest.raises(UnknownNameError) as info:
        generate("unseen-object", 3)
    msg = str(info.value)
    assert "did you mean 'unseen-objects'" in msg and all(name in msg for name in EXPECTED_SPLITS)


@pytest.mark.parametrize("split", EXPECTED_SPLITS)
def test_deterministic_and_prefix_stable(split):
    a = generate(split, 12, seed=5)
    assert a == generate(split, 12, seed=5)
    assert generate(split, 5, seed=5) == a[:5]
    assert a != generate(split, 12, seed=6)


@pytest.mark.parametrize("split", EXPECTED_SPLITS)
def test_placement_is_overlap_free_and_in_the_workspace(split):
    for scene in generate(split, 40, seed=2):
        assert scene.target == scene.objects[0].name and scene.split == split
        for o in scene.objects:
            assert WORKSPACE_X[0] <= o.pose.x <= WORKSPACE_X[1] and WORKSPACE_Y[0] <= o.pose.y <= WORKSPACE_Y[1]
        for a, b in itertools.combinations(scene.objects, 2):
            gap = math.hypot(a.pose.x - b.pose.x, a.pose.y - b.pose.y) - a.footprint_radius - b.footprint_radius
            assert gap >= PLACEMENT_MARGIN - 1e-6, (scene.id, a.name, b.name)
        descriptions = [o.description for o in scene.objects]
        assert len(set(descriptions)) == len(descriptions), "ambiguous language in a scene"


def _names(objs):
    return {o.name for o in objs}


def test_train_split():
    scenes = generate("train", 72, seed=0)
    seen = _names(library.seen_objects())
    assert all(_names(s.objects) <= seen for s in scenes)
    assert {(s.background, s.lighting) for s in scenes} == {("white_table", "white")}
    assert Counter(s.target for s in scenes) == Counter({n: 2 for n in seen})
    assert min(len(s.objects) for s in scenes) >= 3 and max(len(s.objects) for s in scenes) > 5


def test_unseen_objects_split_grasps_each_object_once():
    scenes = generate("unseen-objects", 360, seed=0)
    unseen = _names(library.unseen_objects())
    assert sorted(s.target for s in scenes) == sorted(unseen)
    assert all(_names(s.objects) <= unseen for s in scenes)
    assert {(s.background, s.lighting) for s in scenes} == {("white_table", "white")}
    sizes = [len(s.objects) for s in scenes]
    assert 5.5 <= sum(sizes) / len(sizes) <= 6.5 and min(sizes) >= 4


@pytest.mark.parametrize(
    "split, conditions",
    [
        ("unseen-backgrounds", [(b, "white") for b in UNSEEN_BACKGROUNDS]),
        ("unseen-lightings", [("white_table", li) for li in UNSEEN_LIGHTINGS]),
    ],
)
def test_condition_splits_cover_subset_under_every_condition(split, conditions):
    subset = _names(library.unseen_subset())
    scenes = generate(split, 103 * len(conditions), seed=1)
    assert all(_names(s.objects) <= subset for s in scenes)
    pairs = Counter((s.background, s.lighting, s.target) for s in scenes)
    assert set(pairs) == {(*c, t) for c in conditions for t in subset} and set(pairs.values()) == {1}
    assert get_split(split).conditions == tuple(conditions)


@pytest.mark.parametrize("split, pool", [("single-seen", library.seen_objects), ("single-unseen", library.unseen_objects)])
def test_single_object_splits(split, pool):
    objs = pool()
    n = len(objs)
    count = min(n, 40) if n > 40 else n * len(SINGLE_LOCATIONS)
    scenes = generate(split, count, seed=0)
    assert all(len(s.objects) == 1 and s.target == s.objects[0].name for s in scenes)
    assert all(_names(s.objects) <= _names(objs) for s in scenes)
    if n <= 40:  # every object at every one of the five locations
        spots = Counter((s.target, (s.objects[0].pose.x, s.objects[0].pose.y)) for s in scenes)
        assert len(spots) == n * len(SINGLE_LOCATIONS)
