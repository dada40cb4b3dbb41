"""The embedded planner on emulator scenes, judged against the emulator's ground truth."""

import dataclasses

import cv2
import numpy as np
import pytest

from services.planner import evaluation
from services.planner.core import Planner
from services.planner.embedded_backend import EmbeddedBackend
from services.planner.embedding import Embedder
from services.planner.language import parse_request
from services.planner.workspace import DEFAULT_WORKSPACE, crop_to_workspace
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
    # What the reasoning names: "The red object is no longer on the table", "No red objects left".
    assert parse_request("grasp the red one").what() == "red object"
    assert parse_request("grasp all red objects").what() == "red objects"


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
        done = planner.check_completion("Clear the table", full, empty)
        assert done.done is True and done.reasoning == "No objects left on the table"
        proposal = planner.propose("Clear the table", full, full)
        box = planner.ground(proposal.instruction, full).box
        truth = evaluation._truth_boxes(emu)
        assert evaluation._matched(box, truth)[0] is not None, (proposal.instruction, box, truth)


def test_a_pushed_target_is_not_done_a_removed_one_is(make_planner):
    from services.cli.demo import default_prompt
    from sim_robot.expert import DROP_ZONE

    for scene in generate("single-unseen", 3, 0):
        prompt = default_prompt(scene)
        with Emulator(scene) as emu:
            planner = make_planner(None)
            initial = emu.render("head")
            assert planner.check_completion(prompt, initial, initial).done is False, prompt
            pos, quat = emu.object_pose(scene.target)
            emu.set_object_pose(scene.target, pos + [0.0, 0.07, 0.0], quat)  # a failed grasp pushed it
            pushed = emu.render("head")
            assert planner.check_completion(prompt, initial, pushed).done is False, prompt
            emu.set_object_pose(scene.target, DROP_ZONE, quat)  # grasped and placed
            for _ in range(20):
                emu.step(emu.last_action())
            assert planner.check_completion(prompt, initial, emu.render("head")).done is True, prompt


def test_a_neighbour_of_the_targets_colour_carried_off_leaves_the_target_not_done(make_planner):
    # The orange mandarin stands beside an orange bottle: a hand closed beside the mandarin lifts the bottle.
    # One orange object fewer there, but the one left is the mandarin — in place and size.
    from services.cli.demo import default_prompt
    from sim_robot.expert import DROP_ZONE

    scene = generate("unseen-objects", 5, 0)[4]
    prompt = default_prompt(scene)
    assert prompt == "grasp the orange fruit"
    for carried, done in (("orange_soda_bottle_02", False), (scene.target, True)):
        with Emulator(scene) as emu:
            planner = make_planner(evaluation._empty_table(emu))
            initial = emu.render("head")
            emu.set_object_pose(carried, DROP_ZONE, emu.object_pose(carried)[1])
            for _ in range(20):
                emu.step(emu.last_action())
            assert planner.check_completion(prompt, initial, emu.render("head")).done is done, carried


def test_a_prompt_for_a_colour_nothing_on_the_table_has_is_refused_not_grasped_otherwise(make_planner):
    from dexgrasp_client.errors import FailedPrecondition

    scene = generate("unseen-objects", 18, 0)[17]  # the orange mandarin is hidden behind a purple box
    with Emulator(scene) as emu:
        head = emu.render("head")
    planner = make_planner(None)
    with pytest.raises(FailedPrecondition, match="nothing orange is seen"):
        planner.propose("grasp the orange fruit", head, head)  # not the pink yogurt, the closest in shape
    assert "pink" in planner.propose("grasp the pink yogurt", head, head).instruction
    # Grounding an instruction whose colour is foreign to every object refuses too, rather than box another one;
    # a near miss of colour naming (the words name a colour close to the object's seen one) still grounds.
    with pytest.raises(FailedPrecondition, match="nothing orange is seen .* the closest is"):
        planner.ground("Grasp the orange round object on the left.", head)
    assert planner.ground("Grasp the purple box.", head).label.startswith("purple")


def test_the_target_completion_benchmark_checks_start_push_and_removal(make_planner):
    scene = generate("single-unseen", 1, 0)[0]
    items = evaluation.eval_target_completion(scene, make_planner, use_background=False, seed=0)
    assert [(i["case"], i["truth"]) for i in items] == [("start", False), ("pushed", False), ("removed", True)]
    assert all(i["correct"] for i in items), items
    assert evaluation.aggregate(items)["all"]["target_completion_count"] == 3


def test_verification_tells_a_held_object_from_a_dropped_one(make_planner):
    scene = generate("single-seen", 1, 0)[0]
    items = evaluation.eval_verification(scene, make_planner, seed=0)
    assert [i["truth"] for i in items] == [True, False]  # the expert holds it, then drops it
    assert all(i["correct"] for i in items), items


@pytest.mark.parametrize("rgb, name", [
    ((200, 30, 25), "red"), ((30, 140, 50), "green"), ((40, 70, 200), "blue"), ((240, 210, 40), "yellow"),
    ((245, 140, 20), "orange"), ((120, 40, 170), "purple"), ((245, 160, 200), "pink"), ((240, 240, 240), "white"),
    ((20, 20, 20), "black"), ((110, 70, 30), "brown"), ((150, 150, 150), "grey"),
    ((15, 5, 35), "black"),  # a black box's lit face, tinted navy: its hue is noise (it was named pink)
    ((115, 80, 140), "purple"),  # a purple can's dull side, hue 314° (it was named pink)
    ((135, 75, 110), "pink"),  # a pink jar in shade, as dull but hue 343°
])  # fmt: skip
def test_colour_names_from_pixels(rgb, name):
    from services.planner.colour_naming import COLOUR_NAMES, colour_scores

    pixels = np.tile(np.array(rgb, dtype=np.float32), (50, 1))
    pixels[:15] *= 0.6  # a face in shade keeps the name
    assert COLOUR_NAMES[int(np.argmax(colour_scores(pixels)))] == name


def test_category_model_is_fitted_on_the_seen_objects_only():
    from services.planner.categories import FEATURE_NAMES, CategoryModel, Softmax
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
    fitted = CategoryModel(("a", "b"), {}, (Softmax.fit((0, 1), x, y, 2), Softmax.fit((1,), x, y, 2)), {})
    assert (fitted.probabilities(x).argmax(1) == y).mean() > 0.95
    assert len(model.views) == 2 and len(model.views[0].columns) < len(FEATURE_NAMES)


def test_an_outlines_height_in_the_image_is_a_category_cue_of_both_views():
    """Two outlines of one area, one standing twice as tall: their height feature differs by log 2 (how tall
    the object stands, which the area blurs with its width), and the shipped model reads it in both views."""
    from services.planner.categories import FEATURE_NAMES, CategoryModel, region_features

    image = np.full((100, 100, 3), 200.0, dtype=np.float32)
    tall, wide = np.zeros((100, 100), dtype=bool), np.zeros((100, 100), dtype=bool)
    tall[30:70, 40:60] = True
    wide[40:60, 30:70] = True
    column = FEATURE_NAMES.index("log_height")
    gap = region_features(tall, image)[column] - region_features(wide, image)[column]
    assert abs(gap - np.log(2)) < 0.05
    views = CategoryModel.load().views
    assert all({column, FEATURE_NAMES.index("body_log_height")} & set(v.columns) for v in views)


def test_lit_faces_tell_a_closed_top_from_an_open_one_under_any_light_level():
    """A yogurt's lit lid fills its upper band; a cup's opening shows its shaded inner wall there instead. The
    features are relative to the object's own brightest, so a dimmer light leaves them as they are."""
    from services.planner.categories import FEATURE_NAMES, region_features

    mask = np.zeros((60, 60), dtype=bool)
    mask[10:50, 20:40] = True
    closed = np.full((60, 60, 3), 235.0, dtype=np.float32)
    closed[10:50, 20:40] = 90.0  # the side in shade
    closed[10:20, 20:40] = 180.0  # the lid, lit from above
    cup = closed.copy()
    cup[12:18, 23:37] = 90.0  # the opening: the inner wall, in shade like the outside
    lit = [FEATURE_NAMES.index(n) for n in ("lit_share", "lit_height", "lit_top_band")]
    f_closed, f_cup = region_features(mask, closed)[lit], region_features(mask, cup)[lit]
    assert f_closed[2] > 0.75 and f_cup[2] < 0.5 and f_cup[0] < f_closed[0]
    assert f_closed[1] < 0.3  # the lit pixels lie high in the object
    dim = closed.copy()
    dim[mask] *= 0.5
    assert np.allclose(region_features(mask, dim)[lit], f_closed, atol=0.05)


@pytest.mark.parametrize("rgb, name", [((100, 51, 5), "orange"), ((95, 60, 25), "brown"), ((82, 82, 82), "grey")])
def test_shade_keeps_an_orange_orange_and_a_grey_grey(rgb, name):
    """An orange box in shade keeps its saturation (a brown one has little); a grey can in shade is not black."""
    from services.planner.colour_naming import COLOUR_NAMES, colour_scores

    pixels = np.tile(np.array(rgb, dtype=np.float32), (50, 1))
    assert COLOUR_NAMES[int(np.argmax(colour_scores(pixels)))] == name


def _empty_wrist_view() -> np.ndarray:
    """What the wrist camera sees with nothing in the hand: the table's white top, its shaded edge, the room."""
    view = np.zeros((480, 640, 3), dtype=np.uint8)  # the dark room beyond the table
    view[240:] = (235, 235, 230)
    view[200:240] = (120, 120, 125)
    return view


@pytest.mark.parametrize("colour, paint", [("orange", (230, 120, 20)), ("grey", (150, 150, 150)),
                                           ("purple", (120, 50, 160))])  # fmt: skip
def test_wrist_view_sees_a_held_object_by_hue_or_mid_tones(colour, paint):
    from services.planner.wrist_view import held_share

    empty = _empty_wrist_view()
    assert held_share(empty, frozenset({colour}))[1] is False
    held = empty.copy()
    held[100:400, 150:400] = paint  # the object fills part of the view
    share, is_held, _ = held_share(held, frozenset({colour}))
    assert is_held and share > 0.2
    assert held_share(held, frozenset({"green"}))[1] is False  # another colour is not the one held


def test_shape_split_separates_two_touching_objects_of_one_colour():
    from services.planner.scene_vision import _split_by_shape

    one = np.zeros((120, 200), dtype=np.uint8)
    cv2.circle(one, (60, 60), 30, 1, -1)
    flat = np.full((120, 200, 3), 128.0)
    assert len(_split_by_shape(one.astype(bool), 200, flat)) == 1
    two = one.copy()
    cv2.circle(two, (112, 60), 28, 1, -1)  # touches the first one: one region with a waist
    pieces = _split_by_shape(two.astype(bool), 200, flat)
    assert len(pieces) == 2
    centres = sorted(float(np.nonzero(p)[1].mean()) for p in pieces)
    assert abs(centres[0] - 60) < 6 and abs(centres[1] - 112) < 6


def test_a_shape_split_gives_every_pixel_of_the_region_to_one_piece():
    """The watershed's lines and the border pixels the outside floods belong to no piece: kept so, each split
    object lost a pixel or two all round (a third of a small region) — its box too small to match the object,
    its solidity that of an eroded outline."""
    from services.planner.scene_vision import _split_by_shape

    two = np.zeros((120, 200), dtype=np.uint8)
    cv2.circle(two, (60, 60), 30, 1, -1)
    cv2.circle(two, (112, 60), 28, 1, -1)
    region = two.astype(bool)
    pieces = _split_by_shape(region, 200, np.full((120, 200, 3), 128.0))
    assert len(pieces) == 2
    assert np.array_equal(pieces[0] | pieces[1], region) and not (pieces[0] & pieces[1]).any()
    boxes = sorted((int(xs.min()), int(xs.max())) for xs in (np.nonzero(p)[1] for p in pieces))
    assert boxes[0][0] == 30 and boxes[1][1] == 140  # the outer sides are the circles' own


def test_two_objects_of_one_colour_are_split_where_one_stands_in_front_of_the_other(embedder):
    """A blue jam jar in front of a blue paper cup: one region of one colour, its waist above the jar's rim. The
    watershed flooded on the outline's distance alone drew the line at the waist (pieces less convex than the
    pair, so no split: one detection with IoU 0.33 with the jar); over the image's colour edges it follows the rim."""
    from services.planner.language import np_iou

    scene = generate("unseen-objects", 8, 0)[7]
    with Emulator(scene) as emu:
        head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
    seen = EmbeddedBackend(DEFAULT_WORKSPACE, background=empty, embedder=embedder).vision.objects(head)
    for name in ("blue_jam_jar_02", "blue_paper_cup_02"):
        assert max(np_iou(o.box, truth[name]) for o in seen) >= 0.8, name


def test_compound_names_count_as_their_head_noun(embedder):
    """A juice box is a box: "all boxes" asks for the juice-box category as much as the box category."""
    from services.planner.categories import CategoryModel
    from services.planner.language import CATEGORY_MARGIN, Matcher

    fit = Matcher(embedder, dict(CategoryModel.load().words)).category_fit("boxes")
    assert fit["juice_box"] >= max(fit.values()) - CATEGORY_MARGIN
    assert fit["ball"] < max(fit.values()) - CATEGORY_MARGIN


def test_a_phrase_names_what_each_of_its_words_names(embedder):
    """"Edible objects, including food and drinks" asks for the drinks as well as the food, though "food" alone
    fits its best category (a fruit) better than "drinks" fits a bottle."""
    from services.planner.categories import CategoryModel
    from services.planner.language import Matcher, parse_request

    matcher = Matcher(embedder, dict(CategoryModel.load().words))
    edible = matcher.kinds(parse_request("Grasp all edible objects, including food and drinks").noun)
    assert {"bottle", "can", "juice_box", "fruit", "snack_bag", "yogurt"} <= edible
    assert "bottle" not in matcher.kinds("food") and {"ball", "toy"}.isdisjoint(edible)
    assert matcher.kinds("bottles") == {"bottle"}


def test_a_noun_names_the_share_of_a_category_its_seen_members_are(embedder):
    """"Food" names the tea box but not the tissue or medicine box: an object surely a box is a third likely to
    be food, too little for "all food", while a juice box or a fruit is food whatever its kind's other words."""
    from services.planner.categories import CategoryModel
    from services.planner.language import NOUN_SHARE, Matcher

    model = CategoryModel.load()
    matcher = Matcher(embedder, dict(model.words), dict(model.members))
    shares = matcher.shares("food")
    assert shares["box"] == pytest.approx(1 / 3)
    assert shares["fruit"] == shares["juice_box"] == 1.0 and shares["ball"] == shares["cup"] == 0.0
    box, juice_box = _seen(0.5), _seen(0.5)
    box.category_probs, juice_box.category_probs = {"box": 1.0}, {"juice_box": 0.9, "box": 0.1}
    assert matcher.noun_share("food", box) < NOUN_SHARE <= matcher.noun_share("food", juice_box)
    assert matcher.shares("boxes")["box"] == 1.0


def test_when_nothing_fits_all_food_the_object_likeliest_to_be_food_goes_first(embedder):
    """A sure box is as close to "food" in words as its tea-box member, but a third likely to be food; a round
    object a third likely a fruit is a little likelier: it goes first though neither fits."""
    from services.planner.categories import CategoryModel
    from services.planner.language import Matcher

    model = CategoryModel.load()
    matcher = Matcher(embedder, dict(model.words), dict(model.members))
    request = parse_request("Grasp all food")
    box, round_one = _seen(0.5), _seen(0.5)
    box.category_probs, round_one.category_probs = {"box": 1.0}, {"fruit": 0.35, "ball": 0.65}
    assert not matcher.fits(request, box) and not matcher.fits(request, round_one)
    assert matcher.best(request, [box, round_one]) is box  # by the words alone
    assert matcher.likeliest(request, [box, round_one]) is round_one
    nothing_likely = _seen(0.5), _seen(0.5)
    nothing_likely[0].category_probs, nothing_likely[1].category_probs = {"ball": 1.0}, {"cup": 1.0}
    assert matcher.likeliest(request, list(nothing_likely)) is matcher.best(request, list(nothing_likely))


def test_a_place_word_holds_over_its_whole_third():
    from services.planner.language import Matcher

    matcher = Matcher(embedder=None)  # no noun in the request: the embedder is not asked
    request = parse_request("grasp the red object on the left")
    near, far = _seen(fx=0.3), _seen(fx=0.05)
    assert matcher.score(request, near) == matcher.score(request, far)
    assert matcher.score(request, _seen(fx=0.7)) < matcher.score(request, near)
    middle = parse_request("grasp the red object in the middle")  # the middle third reaches 0.34 of the spread
    assert matcher.score(middle, _seen(fx=0.35)) == matcher.score(middle, _seen(fx=0.5)) > matcher.score(
        middle, _seen(fx=0.3))


def _seen(fx: float):
    from services.planner.colour_naming import COLOUR_NAMES
    from services.planner.scene_vision import SeenObject

    return SeenObject(box=np.zeros(4), mask=np.zeros((2, 2), bool), rgb=np.zeros(3), colour="red",
                      colour_distances=np.where(np.array(COLOUR_NAMES) == "red", 0.0, 50.0), shape="boxy",
                      size="medium", centre=(0.0, 0.0), fx=fx)


def test_proposals_take_the_surest_fits_first():
    from services.planner.language import CONFIDENCE_MARGIN, grasp_order, surest

    sure, unsure, also_sure = _seen(fx=0.2), _seen(fx=0.9), _seen(fx=0.5)
    sure.centre, unsure.centre, also_sure.centre = (100.0, 0.0), (500.0, 0.0), (300.0, 0.0)
    chosen = surest([sure, unsure, also_sure], [0.9, 0.9 - 2 * CONFIDENCE_MARGIN, 0.9 - CONFIDENCE_MARGIN / 2])
    assert chosen == [sure, also_sure]
    assert grasp_order(chosen)[0] is also_sure  # then the paper's order: the right one of the sure ones


def test_without_an_empty_table_picture_the_floor_and_the_hand_at_the_workspace_edge_are_not_objects():
    """The head camera sees the floor beyond the table's back edge and the robot's hand at the workspace's
    right edge; estimated from the image alone, both differ from the table, but neither is on it."""
    from services.planner.scene_vision import SceneVision
    from services.planner.workspace import region_pixels

    h, w = 480, 640
    image = np.full((h, w, 3), 235, np.uint8)
    x1, y1, x2, y2 = region_pixels(DEFAULT_WORKSPACE, w, h)
    ys, xs = np.mgrid[:h, :w]
    image[ys < 155 - 0.37 * xs] = 128  # the floor beyond the table's back edge, as the head camera sees it
    image[370:410, x2 - 30:] = (40, 160, 40)  # the hand, cut by its right edge
    image[220:270, 300:350] = (200, 30, 30)  # a red block on the table
    seen = SceneVision(DEFAULT_WORKSPACE).objects(image)
    assert [o.colour for o in seen] == ["red"]
    np.testing.assert_allclose(seen[0].box, [300, 220, 350, 270], atol=4)


def test_an_object_of_two_colours_is_named_by_either():
    """A striped can's colours vote together and the one a person names may lose ("the red striped can" read
    as blue); an object of two distinct colours is either colour, a plain one only its own."""
    from services.planner.language import has_colour
    from services.planner.scene_vision import SceneVision

    image = np.full((480, 640, 3), 235, np.uint8)
    for y in range(200, 280, 16):  # red and blue stripes, 8 px each
        image[y:y + 8, 280:340] = (200, 30, 30)
        image[y + 8:y + 16, 280:340] = (30, 60, 220)
    image[210:270, 420:470] = (30, 60, 220)  # a plain blue block
    empty = np.full_like(image, 235)
    seen = SceneVision(DEFAULT_WORKSPACE, background=empty).objects(image)
    assert len(seen) == 2, [o.phrase() for o in seen]
    plain, striped = seen  # right to left
    assert has_colour(striped, "red") and has_colour(striped, "blue")
    assert has_colour(plain, "blue") and not has_colour(plain, "red")


def test_a_pattern_word_picks_the_patterned_object_of_its_colour(embedder):
    """"The striped red can" beside a plain red one and a red block with a blue cap: the stripes' colour in
    several bands marks the patterned one; a cap, one piece of another colour, is no pattern. Without a pattern
    word the cue is not used."""
    from services.planner.language import Matcher
    from services.planner.scene_vision import SceneVision

    image = np.full((480, 640, 3), 235, np.uint8)
    image[200:280, 420:470] = (200, 30, 30)  # a plain red can, on the right
    image[200:280, 300:350] = (200, 30, 30)
    for y in range(206, 280, 18):  # white stripes round the middle one
        image[y:y + 7, 300:350] = (250, 250, 250)
    image[220:280, 180:230] = (200, 30, 30)  # a red block with a blue cap, on the left
    image[200:220, 180:230] = (30, 60, 220)
    seen = SceneVision(DEFAULT_WORKSPACE, background=np.full_like(image, 235)).objects(image)
    assert [o.patterned for o in seen] == [False, True, False], [o.phrase() for o in seen]
    matcher = Matcher(embedder)
    assert matcher.best(parse_request("grasp the striped red can"), seen) is seen[1]
    unmarked = dataclasses.replace(seen[1], patterned=False)
    plain = parse_request("grasp the red can")
    assert matcher.score(plain, unmarked) == matcher.score(plain, seen[1])


def test_the_same_image_gives_the_same_objects_every_time():
    """k-means++ draws its first centres at random: unseeded, one image's objects could come out split or named
    differently from one call to the next."""
    from services.planner.scene_vision import SceneVision

    scene = generate("unseen-lightings", 9, 0)[8]
    with Emulator(scene) as emu:
        head, empty = emu.render("head"), evaluation._empty_table(emu)
    vision = SceneVision(DEFAULT_WORKSPACE, background=crop_to_workspace(empty, DEFAULT_WORKSPACE))
    image = crop_to_workspace(head, DEFAULT_WORKSPACE)
    runs = [[(tuple(o.box), o.colour, float(o.centre[0])) for o in vision.objects(image)] for _ in range(4)]
    assert all(r == runs[0] for r in runs[1:])


def test_two_boxes_pressed_together_are_two_objects():
    """Under the disco light a milk carton and a juice box stand pressed together: their region has one core at
    half its depth and two deeper down; split there, each box is found (IoU 0.32 → 0.72 and 0.78)."""
    from services.planner.language import np_iou
    from services.planner.scene_vision import SceneVision

    scene = generate("unseen-lightings", 1, 0)[0]
    with Emulator(scene) as emu:
        head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
    vision = SceneVision(DEFAULT_WORKSPACE, background=crop_to_workspace(empty, DEFAULT_WORKSPACE))
    seen = vision.objects(crop_to_workspace(head, DEFAULT_WORKSPACE))
    for name in ("brown_milk_carton_01", "orange_juice_box_02"):
        assert max(np_iou(o.box, truth[name]) for o in seen) >= 0.5, name


@pytest.mark.parametrize("seed, index", [(0, 20), (1, 6)])  # lying; standing, its body apart from its edge
def test_a_white_object_on_the_white_table_is_found_by_its_outline(make_planner, seed, index):
    """A white capsule on the white table differs from the empty table only by a faint brightening and a thin
    shaded edge, which the opening removes: nothing was found there (the instruction took another object)."""
    from services.planner.language import np_iou

    scene = generate("unseen-objects", index + 1, seed)[index]
    with Emulator(scene) as emu:
        head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
    found = make_planner(empty).ground("Grasp the white capsule toy.", head)
    assert np_iou(found.box, truth["white_capsule_toy_01"]) >= 0.5


@pytest.mark.parametrize("split, seed, index, name, instruction", [
    ("unseen-lightings", 0, 4, "white_yogurt_04", "Grasp the white yogurt on the right."),  # under the lamp
    ("unseen-objects", 1, 18, "blue_can_01", "Grasp the blue can in the middle."),
    ("unseen-objects", 2, 15, "white_can_01", "Grasp the white can in the middle."),  # its shaded body reads grey
])
def test_a_faint_lid_is_part_of_the_object_it_tops(make_planner, split, seed, index, name, instruction):
    """A white lid differs from the empty table by a few Lab units only — lit like the table, here darker than
    it — so the object was found without its top (IoU 0.25 and 0.62) and the instruction grounded short of it
    or on another object. Its colour is still read from its body — the blue can stays blue under its white lid —
    but a body that reads white, grey or black may also take the lid's colour: the white can's body is grey."""
    from services.planner.language import np_iou

    scene = generate(split, index + 1, seed)[index]
    with Emulator(scene) as emu:
        head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
    found = make_planner(empty).ground(instruction, head)
    assert np_iou(found.box, truth[name]) >= 0.8


@pytest.mark.parametrize("seed, index", [(1, 18), (2, 13)])
def test_a_can_found_with_its_white_lid_is_still_read_as_a_can(seed, index):
    """With its lid the can is one more lidded cylinder, like a yogurt or a jar; the seen cans' bodies have the
    outline it keeps without the lid, which the category model's first view reads (p(can) 0.39 and 0.27 from
    the whole silhouette, "all drinks" 83 → 68 % of proposals on seed 0)."""
    from services.planner.categories import CategoryModel
    from services.planner.language import np_iou
    from services.planner.scene_vision import SceneVision

    scene = generate("unseen-objects", index + 1, seed)[index]
    with Emulator(scene) as emu:
        head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
    vision = SceneVision(DEFAULT_WORKSPACE, empty, CategoryModel.load())
    can = max(vision.objects(crop_to_workspace(head, DEFAULT_WORKSPACE)),
              key=lambda o: np_iou(o.box, truth["blue_can_01"]))
    assert np_iou(can.box, truth["blue_can_01"]) >= 0.9  # lid and body
    assert max(can.category_probs, key=can.category_probs.get) == "can" and can.category_probs["can"] >= 0.5


def test_a_box_whose_faces_the_disco_light_colours_differently_stays_one_object():
    """Coloured spots light a milk carton's top and front differently: two colour clusters, each a coherent
    piece, were taken for two objects (IoU 0.40 and 0.56 with the carton); the pieces are no more convex than the box."""
    from services.planner.language import np_iou
    from services.planner.scene_vision import SceneVision

    scene = generate("unseen-lightings", 25, 0)[24]
    with Emulator(scene) as emu:
        head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
    vision = SceneVision(DEFAULT_WORKSPACE, background=crop_to_workspace(empty, DEFAULT_WORKSPACE))
    seen = vision.objects(crop_to_workspace(head, DEFAULT_WORKSPACE))
    overlapping = [np_iou(o.box, truth["black_milk_carton_02"]) for o in seen]
    assert sorted(v for v in overlapping if v > 0) == [max(overlapping)] and max(overlapping) >= 0.9


def test_straight_edges_and_corners_tell_boxes_and_balls_apart():
    """Zero-shot, from silhouettes: unseen boxes were taken for toys and jars, unseen balls for fruit, until the
    outline's corners, its straight edges and two Hu moments entered the model (here 4 of 8 → 7 of 8)."""
    from services.planner.categories import CategoryModel
    from services.planner.language import np_iou
    from services.planner.scene_vision import SceneVision

    kinds, model = {"box": "box", "juice_box": "box", "ball": "ball"}, CategoryModel.load()
    scenes = generate("unseen-objects", 8, 0)
    right = total = 0
    for index in (1, 2, 3, 6, 7):
        with Emulator(scenes[index]) as emu:
            head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
        vision = SceneVision(DEFAULT_WORKSPACE, crop_to_workspace(empty, DEFAULT_WORKSPACE), model)
        seen = vision.objects(crop_to_workspace(head, DEFAULT_WORKSPACE))
        for obj in scenes[index].objects:
            if obj.category not in kinds or obj.name not in truth:
                continue
            match = max(seen, key=lambda o: np_iou(o.box, truth[obj.name]))
            if np_iou(match.box, truth[obj.name]) < 0.5:
                continue
            total += 1
            kind = kinds[obj.category]
            right += sum(p for c, p in match.category_probs.items() if kinds.get(c) == kind) >= 0.4
    assert total == 8 and right >= 6, f"{right} of {total} boxes and balls taken for what they are"


def test_colour_split_separates_three_touching_objects_of_three_colours():
    """A blue jar between a purple carton and a yellow box: 2-means puts the purple and the yellow, far apart, in
    one cluster; three clusters give each object its own piece."""
    from services.planner.scene_vision import _split_by_colour

    rgb = np.full((140, 260, 3), 235, dtype=np.uint8)
    cv2.rectangle(rgb, (20, 20), (80, 120), (170, 60, 150), -1)  # the purple carton, tall
    cv2.circle(rgb, (120, 90), 40, (40, 70, 200), -1)  # the blue jar, round
    cv2.rectangle(rgb, (160, 60), (230, 120), (230, 200, 30), -1)  # the yellow box, low
    part = (rgb != 235).any(axis=2)
    pieces = _split_by_colour(part, rgb, 400, gain=0.0)
    assert len(pieces) == 3
    centres = sorted(float(np.nonzero(p)[1].mean()) for p in pieces)
    assert abs(centres[0] - 50) < 8 and abs(centres[1] - 120) < 8 and abs(centres[2] - 195) < 8, centres


def test_solidity_is_one_for_any_filled_convex_shape_and_less_for_a_concave_one():
    """Measured against the hull polygon's area, a 4×4 square read 1.56 and a 40×40 one 1.05: small colour pieces
    looked more convex than their whole, large ones less, and the split decision leant on their size."""
    from services.planner.scene_vision import _solidity

    for side in (4, 12, 40):
        square = np.zeros((60, 60), bool)
        square[5:5 + side, 5:5 + side] = True
        assert _solidity(square) == pytest.approx(1.0, abs=0.02), side
    disc = cv2.circle(np.zeros((60, 60), np.uint8), (30, 30), 20, 1, -1).astype(bool)
    assert 0.95 <= _solidity(disc) <= 1.0
    ell = np.zeros((60, 60), bool)
    ell[5:45, 5:15] = ell[35:45, 5:45] = True  # an L: 700 of the hull's ~1,230 pixels
    assert 0.5 < _solidity(ell) < 0.65


@pytest.mark.parametrize("seed, index, name, instruction", [
    (1, 16, "yellow_paper_cup_01", "Grasp the yellow paper cup on the right."),  # in front of a black box
    (2, 14, "purple_soda_can_01", "Grasp the purple soda can on the right."),  # beside a black spice jar
])
def test_under_a_neutral_light_two_touching_objects_of_two_colours_are_two(make_planner, seed, index, name,
                                                                          instruction):
    """The colour split needs its pieces clearly more convex than the whole only under a smooth colour cast (a
    warm lamp's); under white light one object's faces differ in lightness, not colour, and the cup and the box
    it stands in front of were one "black box" (IoU 0.22 with the cup)."""
    from services.planner.language import np_iou

    scene = generate("unseen-objects", index + 1, seed)[index]
    with Emulator(scene) as emu:
        head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
    found = make_planner(empty).ground(instruction, head)
    assert np_iou(found.box, truth[name]) >= 0.5


def test_a_bottles_neck_of_another_colour_stays_with_its_body_a_marker_behind_a_box_does_not():
    """A bottle's neck carries its cap's colour: the colour split would make it an object of its own and leave
    the body a can. A narrow upright piece rising from the middle of another's top goes back to it; a marker
    lying behind a box, to one side, stays apart."""
    from services.planner.scene_vision import _split_by_colour

    rgb = np.full((140, 260, 3), 235, dtype=np.uint8)
    cv2.rectangle(rgb, (40, 60), (72, 110), (40, 150, 60), -1)  # a green bottle's body
    cv2.rectangle(rgb, (50, 30), (62, 62), (120, 120, 125), -1)  # its grey neck and cap
    cv2.rectangle(rgb, (170, 60), (240, 120), (240, 170, 30), -1)  # an orange box
    cv2.line(rgb, (150, 15), (190, 58), (210, 30, 30), 16)  # a red marker lying behind it, to the left
    bottle = (rgb[:, :130] != 235).any(axis=2)
    assert len(_split_by_colour(bottle, rgb[:, :130], 200, gain=0.0)) == 1
    pair = (rgb[:, 130:] != 235).any(axis=2)
    pieces = _split_by_colour(pair, rgb[:, 130:], 200, gain=0.0)
    assert len(pieces) == 2 and min(p.sum() for p in pieces) > 300


def test_a_faint_lid_touching_the_object_behind_goes_to_the_one_it_lies_on_a_gap_between_two_to_neither():
    from services.planner.scene_vision import _with_lids

    shape = (140, 200)
    can, plum, lid = np.zeros(shape, bool), np.zeros(shape, np.uint8), np.zeros(shape, bool)
    can[60:110, 40:71] = True
    plum = cv2.circle(plum, (55, 39), 10, 1, -1).astype(bool)  # behind the can: its foot touches the can's lid
    lid[50:60, 40:71] = True
    _, (grown_can, grown_plum) = _with_lids([can, plum], lid)
    assert grown_can.sum() == can.sum() + lid.sum() and (grown_plum == plum).all()

    left, right, gap = np.zeros(shape, bool), np.zeros(shape, bool), np.zeros(shape, bool)
    left[60:110, 120:151] = True
    right[60:110, 153:184] = True
    gap[60:80, 151:153] = True  # a faint strip between two boxes side by side, on top of neither alone
    assert all((g == p).all() for g, p in zip(_with_lids([left, right], gap)[1], [left, right]))


def test_a_white_bags_faint_body_joins_its_coloured_bands_a_faint_gap_between_two_blocks_does_not():
    """A white bag with orange ends on the white table: its shaded white differs from the table only faintly, so
    the two ends are seen apart — one object with the white between them, which is most of it. Two orange blocks
    with a faint strip between them stay two."""
    from services.planner.scene_vision import SceneVision

    image = np.full((480, 640, 3), 235, np.uint8)
    image[200:300, 200:260] = 222  # the bag's white, a little darker than the table
    image[200:222, 200:260] = image[278:300, 200:260] = (200, 110, 20)  # its orange ends
    image[200:300, 400:440] = image[200:300, 450:490] = (200, 110, 20)  # two blocks...
    image[200:300, 440:450] = 222  # ...and a faint strip between them
    seen = SceneVision(DEFAULT_WORKSPACE, background=np.full_like(image, 235)).objects(image)
    assert len(seen) == 3, [o.phrase() for o in seen]
    np.testing.assert_allclose(seen[2].box, [200, 200, 260, 300], atol=3)


def test_faint_faces_joining_parts_in_a_chain_make_one_object_with_all_of_them():
    """Three orange bands of one white bag, the white between each two: both white regions belong to the one
    object, whatever order the parts come in."""
    from services.planner.scene_vision import _with_lids

    shape = (120, 60)
    bands = [np.zeros(shape, bool) for _ in range(3)]
    bands[0][105:, :] = bands[1][:15, :] = bands[2][55:65, :] = True  # bottom, top, middle
    faint = np.zeros(shape, bool)
    faint[15:55, :] = faint[65:105, :] = True
    coloured, whole = _with_lids(bands, faint)
    assert len(coloured) == 1 and coloured[0].all() and whole[0].all()


def test_a_one_object_prompt_is_proposed_by_its_own_noun_and_grounds_back_to_it(make_planner):
    scene = generate("unseen-objects", 3, 0)[2]  # the red paper cup: its outline reads as a box
    with Emulator(scene) as emu:
        head = emu.render("head")
        empty = evaluation._empty_table(emu)
        truth = evaluation._truth_boxes(emu)
    planner = make_planner(empty)
    instruction = planner.propose("grasp the red cup", head, head).instruction
    assert instruction.startswith("Grasp the red cup "), instruction
    assert evaluation._matched(planner.ground(instruction, head).box, truth)[0] == "red_paper_cup_02"
    # "All" prompts name each object as the planner sees it: their noun is the kind, not this object.
    assert " cups " not in planner.propose("grasp all cups", head, head).instruction


def test_a_one_object_prompt_keeps_its_own_colour_where_the_planner_names_the_object_otherwise(make_planner):
    """A yellow-and-blue checkered bottle averages to brown; the instruction keeps the prompt's "yellow", so that
    grounding it again after a failed grasp moved the bottle does not look for a brown object."""
    scene = generate("unseen-objects", 20, 0)[19]
    with Emulator(scene) as emu:
        head = emu.render("head")
        empty = evaluation._empty_table(emu)
        truth = evaluation._truth_boxes(emu)
    planner = make_planner(empty)
    assert planner.ground("Grasp the brown tall object.", head).label == "brown tall bottle-like object"
    instruction = planner.propose("grasp the yellow bottle", head, head).instruction
    assert instruction.startswith("Grasp the yellow bottle "), instruction
    assert evaluation._matched(planner.ground(instruction, head).box, truth)[0] == "yellow_water_bottle_01"


def test_a_workcell_pictured_cleared_gives_the_planner_its_empty_table(make_planner):
    """The stack sets up an emulated workcell as a person sets up a real one: the table cleared, pictured and
    handed to the planner (`set_background`), the objects placed after. The cleared scene's picture is the
    evaluation's empty table pixel for pixel, and with it the faint white lid is found (IoU 0.24 → 0.86)."""
    from dexgrasp_client.planner import Background
    from services.planner.language import np_iou

    scene = generate("unseen-lightings", 5, 0)[4]  # a white yogurt under the lamp
    with Emulator(scene.cleared()) as emu:
        set_up = emu.render("head")
    with Emulator(scene) as emu:
        head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
    np.testing.assert_array_equal(set_up, empty)
    planner, instruction = make_planner(None), "Grasp the white yogurt on the right."
    alone = planner.ground(instruction, head).box
    assert planner.set_background(set_up) == Background(True, True, "embedded", 640, 480)
    assert np_iou(planner.ground(instruction, head).box, truth["white_yogurt_04"]) >= 0.8
    assert np_iou(alone, truth["white_yogurt_04"]) < 0.5
    assert planner.set_background(None).held is False
    np.testing.assert_array_equal(planner.ground(instruction, head).box, alone)


def test_all_red_objects_is_done_when_only_an_orange_one_is_left(make_planner):
    """A colour near red counts for a proposal (a near miss in naming may be the object asked for), not for what
    is left: with the proposals' margin the yellow lemon, read orange, kept "all red objects" going after the
    red cup was taken, and the next grasp took it."""
    from services.planner.language import COLOUR_MARGIN, has_colour

    scene = generate("unseen-objects", 19, 0)[18]
    with Emulator(scene) as emu:
        planner, initial = make_planner(evaluation._empty_table(emu)), emu.render("head")
        emu.set_object_pose("red_paper_cup_03", evaluation.OFF_TABLE)
        current = emu.render("head")
    assert planner.check_completion("Grasp all red objects", initial, initial).done is False
    assert planner.check_completion("Grasp all red objects", initial, current).done is True
    orange = [o for o in planner.backend.vision.objects(crop_to_workspace(current, DEFAULT_WORKSPACE))
              if o.colour == "orange"]
    assert orange and has_colour(orange[0], "red", COLOUR_MARGIN)  # the margin a proposal still allows


def test_a_coloured_lights_cast_is_divided_out_a_coloured_cloths_is_not():
    """The disco's spots tint the empty table smoothly, a towel changes colour at its edges: only the smooth
    cast is the light's. Divided out place by place, the green apple under the spots is found (IoU 0 before:
    its colour read as another's)."""
    from services.planner.language import np_iou
    from services.planner.scene_vision import _light_cast
    from services.planner.workspace import region_mask

    def tint_of(split, seed, index):
        with Emulator(generate(split, index + 1, seed)[index]) as emu:
            empty = cv2.resize(evaluation._empty_table(emu), (320, 240), interpolation=cv2.INTER_AREA)
        region = region_mask(DEFAULT_WORKSPACE, 320, 240)
        return _light_cast(empty.astype(np.float32), region)

    assert tint_of("unseen-lightings", 2, 12) is not None  # disco
    assert tint_of("unseen-backgrounds", 2, 1) is None  # the pink towel, under white light
    assert tint_of("unseen-objects", 0, 0) is None  # the white table: nothing to correct
    scene = generate("unseen-lightings", 13, 2)[12]
    with Emulator(scene) as emu:
        head, empty, truth = emu.render("head"), evaluation._empty_table(emu), evaluation._truth_boxes(emu)
    planner = Planner(EmbeddedBackend(DEFAULT_WORKSPACE, background=empty), DEFAULT_WORKSPACE)
    assert np_iou(planner.ground("Grasp the green apple on the right.", head).box, truth["green_apple_02"]) >= 0.5
