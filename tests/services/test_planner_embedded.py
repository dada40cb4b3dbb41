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


@pytest.mark.parametrize("rgb, name", [
    ((200, 30, 25), "red"), ((30, 140, 50), "green"), ((40, 70, 200), "blue"), ((240, 210, 40), "yellow"),
    ((245, 140, 20), "orange"), ((120, 40, 170), "purple"), ((245, 160, 200), "pink"), ((240, 240, 240), "white"),
    ((20, 20, 20), "black"), ((110, 70, 30), "brown"), ((150, 150, 150), "grey"),
])  # fmt: skip
def test_colour_names_from_pixels(rgb, name):
    from services.planner.colour_naming import COLOUR_NAMES, colour_scores

    pixels = np.tile(np.array(rgb, dtype=np.float32), (50, 1))
    pixels[:15] *= 0.6  # a face in shade keeps the name
    assert COLOUR_NAMES[int(np.argmax(colour_scores(pixels)))] == name


def test_category_model_is_fitted_on_the_seen_objects_only():
    from services.planner.categories import FEATURE_NAMES, CategoryModel, fit_softmax
    from sim_robot import library

    model = CategoryModel.load()
    assert set(model.categories) == {o.category for o in library.seen_objects()}
    assert "drink" in model.words["bottle"] and "snack" in model.words["snack_bag"]
    assert model.accuracy["held_out_seen_scenes"] > 0.4  # 12 categories: chance is 0.08
    p = model.probabilities(np.zeros(len(FEATURE_NAMES)))
    assert p.shape == (1, len(model.categories)) and abs(p.sum() - 1) < 1e-9
    rng = np.random.default_rng(0)
    x = np.vstack([rng.normal(0, 1, (40, 2)), rng.normal(4, 1, (40, 2))])
    y = np.repeat([0, 1], 40)
    mean, scale, w = fit_softmax(x, y, 2)
    fitted = CategoryModel(("a", "b"), {}, mean, scale, w, {})
    assert (fitted.probabilities(x).argmax(1) == y).mean() > 0.95
