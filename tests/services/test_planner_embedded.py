"""The embedded planner on emulator scenes, judged against the emulator's ground truth."""

import numpy as np
import pytest

from services.planner import evaluation
from services.planner.core import Planner
from services.planner.embedded_backend import EmbeddedBackend
from services.planner.embedding import Embedder
from services.planner.language import parse_request
from services.planner.workspace import DEFAULT_WORKSPACE
from sim_robot.emulator import Emulator
from sim_robot.splits import generate


@pytest.fixture(scope="module")
def embedder():
    return Embedder()


@pytest.fixture(scope="module")
def make_planner(embedder):
    return lambda background: Planner(EmbeddedBackend(DEFAULT_WORKSPACE, background=background, embedder=embedder),
                                      DEFAULT_WORKSPACE)


def test_prompts_are_understood():
    r = parse_request("Grasp all green objects")
    assert r.every and r.colours == {"green"} and r.noun == "" and not r.everything
    r = parse_request("grasp the blue yogurt in the middle")
    assert not r.every and r.colours == {"blue"} and r.places == {"center"} and r.noun == "yogurt"
    assert parse_request("Clear the table").everything
    assert parse_request("Grasp all edible objects, including food and drinks").noun == "edible food drinks"


def test_drinks_find_the_bottle_shape_by_embedding(embedder):
    from services.planner.language import Matcher

    fit = Matcher(embedder).shape_fit("drinks")
    assert max(fit, key=fit.get) == "tall"
    fit = Matcher(embedder).shape_fit("chips")
    assert max(fit, key=fit.get) == "flat"


def test_grounding_matches_the_emulator_boxes(make_planner):
    items = []
    for scene in generate("train", 3, 0):
        items += evaluation.eval_grounding(scene, make_planner, use_background=True)
    accuracy = np.mean([i["correct"] for i in items])
    assert len(items) >= 12 and accuracy >= 0.6, [i for i in items if not i["correct"]]


def test_completion_follows_what_is_left_on_the_table(make_planner):
    scene = generate("train", 1, 3)[0]
    with Emulator(scene) as emu:
        full = emu.render("head")
        empty = evaluation._empty_table(emu)
        planner = make_planner(empty)
        assert planner.check_completion("Clear the table", full, full).done is False
        assert planner.check_completion("Clear the table", full, empty).done is True
        proposal = planner.propose("Clear the table", full, full)
        box = planner.ground(proposal.instruction, full).box
        truth = evaluation._truth_boxes(emu)
        assert evaluation._matched(box, truth)[0] is not None, (proposal.instruction, box, truth)


def test_verification_tells_a_held_object_from_a_dropped_one(make_planner):
    scene = generate("single-seen", 1, 0)[0]
    items = evaluation.eval_verification(scene, make_planner, seed=0)
    assert [i["truth"] for i in items] == [True, False]  # the expert holds it, then drops it
    assert all(i["correct"] for i in items), items
