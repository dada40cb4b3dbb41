"""The classical tracker on synthetic frames whose truth is known: an object at rest covered by a look-alike
occluder, a lifted object, a pushed object, a fully hidden one that reappears; and its colour model.

The frames are a textured table with a shaded disc on it and, where a case needs one, an "arm": a red bar in
the disc's colour bins (the colour model cannot tell them apart) though not its exact pixels.
"""

import numpy as np
import pytest

from services.perception.classical_tracker import ClassicalTracker
from services.perception.colour_model import ColourModel, colour_bins
from services.perception.masks import iou

H, W = 120, 160
RED = np.array([200, 40, 40])
ARM = np.array([170, 60, 60])


def _table(seed=0):
    rng = np.random.default_rng(seed)
    noise = rng.normal(0, 6, (H, W, 3))
    return np.clip(np.array([215, 210, 200]) + noise, 0, 255)


TABLE = _table()


def _disc(centre, radius=14):
    yy, xx = np.mgrid[:H, :W]
    return (xx - centre[0]) ** 2 + (yy - centre[1]) ** 2 <= radius ** 2


def _frame(centre=None, arm=None):
    """RGB uint8 frame, and the object's visible mask (the arm is in front of it)."""
    image = TABLE.copy()
    visible = np.zeros((H, W), dtype=bool)
    if centre is not None:
        disc = _disc(centre)
        yy, _ = np.mgrid[:H, :W]
        shade = 1.0 - 0.3 * (yy - centre[1] + 14) / 28  # lit from above, like the emulator's objects
        image[disc] = (RED[None, :] * shade[disc][:, None])
        visible = disc
    if arm is not None:
        image[arm] = ARM
        visible = visible & ~arm
    return image.astype(np.uint8), visible


def _bar(x1, x2, y1=30, y2=90):
    """The arm: a bar over the disc, a fifth of the view at most (a larger change reads as a change of light)."""
    bar = np.zeros((H, W), dtype=bool)
    bar[y1:y2, x1:x2] = True
    return bar


def _start(centre=(80, 60)):
    image, truth = _frame(centre)
    return ClassicalTracker().start(image, truth)


def _dim(image, light):
    return np.round(image * light).astype(np.uint8)


@pytest.mark.parametrize("light", [1.0, 0.2])
def test_an_object_at_rest_is_what_still_shows_of_it_under_a_look_alike_arm(light):
    # At a fifth of the light (the emulator's "dark") the arm differs from the disc by less than the rest
    # test's level in raw pixel values: only the track's exposure gain keeps them apart.
    image, truth = _frame((80, 60))
    track = ClassicalTracker().start(_dim(image, light), truth)
    for x in range(40, 82, 6):  # the arm slides in from the left over half the disc and stops
        image, truth = _frame((80, 60), arm=_bar(x - 40, x))
        mask, confidence = track.step(_dim(image, light))
        assert iou(mask, truth) > 0.9, f"arm edge at {x}"
        assert not (mask & _bar(x - 40, x)).any()  # none of the arm, though it has the object's colour
        assert 0.0 <= confidence <= 1.0


def test_a_lifted_object_is_followed():
    track = _start()
    centre = np.array([80.0, 60.0])
    for _ in range(12):
        centre += [0.0, -3.0]  # lifted: up in the image, 3 px per frame
        image, truth = _frame(centre)
        mask, _ = track.step(image)
        assert iou(mask, truth) > 0.8, f"centre {centre}"


def test_a_pushed_object_is_found_again_at_once():
    track = _start()
    for _ in range(3):
        track.step(_frame((80, 60))[0])
    image, truth = _frame((108, 66))  # pushed 29 px at once
    mask, _ = track.step(image)
    for _ in range(4):
        mask, _ = track.step(image)
    assert iou(mask, truth) > 0.8


def test_a_fully_hidden_object_gives_an_empty_mask_and_comes_back():
    track = _start()
    image, truth = _frame((80, 60), arm=_bar(50, 110))
    mask, confidence = track.step(image)
    assert not truth.any() and not mask.any() and confidence == 0.0
    image, truth = _frame((80, 60))
    mask, _ = track.step(image)
    assert iou(mask, truth) > 0.9


def test_told_where_the_robot_is_the_object_in_its_shadow_is_still_the_object():
    track = _start()
    for x in range(40, 80, 6):  # the arm slides in from the left, its shadow 8 px ahead of it
        arm, shadow = _bar(x - 40, x), _bar(x, x + 8)
        image, truth = _frame((80, 60), arm=arm)
        image[shadow] = (image[shadow] * 0.6).astype(np.uint8)
        mask, _ = track.step(image, arm)
    assert iou(mask, truth) > 0.9
    assert (mask & shadow & truth).sum() > 0.9 * (shadow & truth).sum()


def test_the_colour_model_is_undecided_on_colours_it_never_saw_and_can_judge_against_arrivals():
    image, truth = _frame((80, 60))
    bins = colour_bins(image)
    model = ColourModel(bins, truth, ~truth)
    blue = colour_bins(np.array([[[20, 40, 230]]], dtype=np.uint8))
    assert model.posterior(blue)[0, 0] == pytest.approx(0.5)
    assert model.posterior(bins)[truth].mean() > 0.9 and model.posterior(bins)[~truth].mean() < 0.1
    # Judged against the arrivals only (none yet), the table's colours are undecided rather than "table".
    assert model.posterior(bins, against_arrivals=True)[~truth].mean() == pytest.approx(0.5, abs=0.05)
    model.update(bins, None, ~truth, foreground_rate=0.0, background_rate=0.25, arrived=~truth)
    assert model.posterior(bins, against_arrivals=True)[~truth].mean() < 0.1


def test_told_where_the_robot_is_a_lost_object_is_not_found_on_the_arm():
    """The disc is carried out of sight; an arm in exactly its colours stays near where it was. Re-detection by
    colour takes the arm for the object unless the tracker is told which pixels are the robot's."""
    found = {}
    for told in (False, True):
        track = _start()
        image, _ = _frame((80, 60))
        for _ in range(2):
            track.step(image)
        gone = TABLE.astype(np.uint8)
        for _ in range(2):  # carried out of sight at once: nothing of it is left to follow
            assert not track.step(gone)[0].any()
        arm = _disc((98, 64), radius=13)
        image = TABLE.copy()
        image[arm] = RED  # then the arm, in the disc's colours, beside its old place
        for _ in range(4):
            mask, _ = track.step(image.astype(np.uint8), robot=arm if told else None)
        found[told] = mask
    assert (found[False] & _disc((98, 64), radius=13)).any(), "without the robot mask the arm is taken (the case)"
    assert not found[True].any()


def test_told_where_the_robot_is_a_lost_object_is_found_again_while_it_is_carried():
    """Hidden by the arm, then lifted with it into view: while it moves, only a tracker that knows which
    moving pixels are the arm's can take the moving region of the object's colours for the object."""
    found = {}
    for told in (False, True):
        track = _start()
        cover = _bar(50, 110, 20, 100)
        image, _ = _frame((80, 60), arm=cover)
        for _ in range(2):  # the hand closed over it: hidden
            assert not track.step(image, robot=cover if told else None)[0].any()
        ious = []
        for k in range(1, 4):  # lifted out of the hand's cover fast (25 px a frame), the hand below it
            hand = _bar(50, 110, 100 - 25 * k + 14, 115)
            image, truth = _frame((80, 100 - 25 * k), arm=hand)
            mask, _ = track.step(image, robot=hand if told else None)
            ious.append(iou(mask, truth))
        found[told] = ious
    assert min(found[True]) > 0.8, found
    assert np.mean(found[False]) < 0.5, "without the robot mask the carried object is lost (the case)"


def test_a_black_object_pushed_over_a_black_cover_is_found_where_it_went():
    # Dark on dark, a few levels apart: an absolute change level sees no change where the object went, the
    # level relative to brightness does. A white strip keeps the exposure gain at 1, as the table around a cover.
    rng = np.random.default_rng(1)
    cover = np.clip(np.array([16.0, 16.0, 19.0]) + rng.normal(0, 0.7, (H, W, 3)), 0, 255)
    cover[:, :20] = 230

    def frame(centre):
        image = cover.copy()
        disc = _disc(centre)
        yy, _ = np.mgrid[:H, :W]
        shade = 1.0 - 0.3 * (yy - centre[1] + 14) / 28
        image[disc] = np.array([8.0, 11.0, 26.0])[None, :] * shade[disc][:, None]
        return image.astype(np.uint8), disc

    image, truth = frame((80, 60))
    track = ClassicalTracker().start(image, truth)
    track.step(image)
    image, truth = frame((91, 63))  # pushed by 11 px: most of it still overlaps where it was
    for _ in range(5):
        mask, _ = track.step(image)
    assert iou(mask, truth) > 0.8
