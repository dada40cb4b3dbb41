"""The object library: sizes, disjointness of seen and unseen, graspability, determinism."""

from __future__ import annotations

import itertools
from collections import Counter

import pytest

from sim_robot import library
from sim_robot.scene import COLOR_NAMES, SHAPE_FAMILIES
from sim_robot.scene_errors import UnknownNameError


def test_sizes():
    assert len(library.seen_objects()) == 36
    assert len(library.unseen_objects()) >= 360
    assert len(library.unseen_subset()) == 103
    unseen = {o.name for o in library.unseen_objects()}
    assert {o.name for o in library.unseen_subset()} <= unseen


def test_names_unique_and_seen_unseen_disjoint():
    names = [o.name for o in library.all_objects()]
    assert len(names) == len(set(names))
    seen, unseen = library.seen_objects(), library.unseen_objects()
    clashes = [(a.name, b.name) for a in seen for b in unseen if library.too_similar(a, b)]
    assert not clashes, f"unseen objects that repeat a seen one: {clashes[:5]}"


def test_no_two_objects_alike():
    objs = library.all_objects()
    pairs = [(a.name, b.name) for a, b in itertools.combinations(objs, 2) if library.too_similar(a, b)]
    assert not pairs


def test_every_object_is_graspable():
    issues = [i for o in library.all_objects() for i in library.graspability_issues(o)]
    assert not issues, issues[:5]


def test_diversity():
    for objs in (library.seen_objects(), library.unseen_objects()):
        assert {o.shape.family for o in objs} == set(SHAPE_FAMILIES)
        assert {o.category for o in objs} == set(library.CATEGORIES)
        assert {o.color_name for o in objs} <= set(COLOR_NAMES)
        assert sum(o.texture is not None for o in objs) >= 2
    unseen = library.unseen_objects()
    assert len({o.color_name for o in unseen}) == len(COLOR_NAMES)
    assert sum(o.texture is not None for o in unseen) >= 20
    assert len({o.texture.pattern for o in unseen if o.texture}) == 4
    # Language attributes the long-horizon prompts rely on ("grasp all food", "all bottles").
    attrs = Counter(a for o in unseen for a in o.attributes)
    for a in ("food", "drink", "edible", "fruit", "toy", "snack", "container"):
        assert attrs[a] >= 10, a


def test_descriptions_carry_the_colour_name():
    for o in library.all_objects():
        assert o.description.startswith(o.color_name + " "), o.name
        assert o.name.startswith(o.color_name + "_")


def test_deterministic():
    again_seen, again_unseen = library._library.__wrapped__()
    assert again_seen == library.seen_objects()
    assert again_unseen == library.unseen_objects()


def test_lookup():
    obj = library.unseen_objects()[17]
    assert library.get_object(obj.name) is obj
    assert not library.is_seen(obj.name) and library.is_seen(library.seen_objects()[0].name)
    with pytest.raises(UnknownNameError, match="unknown library object 'red_can_99'"):
        library.get_object("red_can_99")
