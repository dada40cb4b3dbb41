"""The `embedded` backend (the offline default): classical vision on the head image plus sentence embeddings.

It sees the objects on the table (`scene_vision`), reads prompts (`language`), orders grasps by the paper's
rules, and judges grasps and completion from the images: a grasp succeeded when the wrist camera, which
rides on the hand, sees the target's hue or an object's mid-tones (`wrist_view`); a prompt is done when no
object it asks for is left on the table. Its raw text is a short account of what it saw, for the event log.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from dexgrasp_client.errors import FailedPrecondition

from .answers import BoxAnswer, Judgement
from .backend import Answer
from .categories import MODEL_PATH, CategoryModel
from .embedding import Embedder
from .language import COLOUR_MARGIN, LEFT_NOUN_SHARE, Matcher, Request, grasp_order, has_colour, parse_request, surest
from .scene_vision import COLOUR_NAMES, SHAPE_WORD, SeenObject, SceneVision
from .wrist_view import held_share

# Lab-like distance beyond an object's own colour at which a named colour is foreign to it: `ground` refuses then.
# At 72 no grounding of the 30-scene sets was lost (white table, backgrounds, lightings); at 54 the dark light and
# the covers lost 1-3 points to colour-naming misses.
FOREIGN_COLOUR_MARGIN = 72.0
# An object counts as left for an "all <colour> objects" prompt when that colour is its name or within this of it
# (Lab-like units): at COLOUR_MARGIN (18) the orange and brown objects left after the red ones were taken kept
# "all red objects" going — the next grasp takes what was not asked for. Over the colour prompts of seeds 0, 1, 2
# and 7 (350 checks) the errors went 19 → 11 (false "done" 3 → 7); 9 gave 16 (chosen on seed 7, 18 / 9 / 4 /
# 0 there: 5 / 5 / 4 / 5 errors).
LEFT_COLOUR_MARGIN = 4.0
PUSH_REACH = 2.5  # a failed grasp moves the target at most this many of its sizes (centre to centre)


def _unlike(a: SeenObject, b: SeenObject, reach: float) -> float:
    """How unlike object a at the start is object b now: the distance between their centres in reaches, plus how
    far apart their boxes' widths and heights are (log ratios)."""
    wa, wb = a.box[2:] - a.box[:2], b.box[2:] - b.box[:2]
    shift = np.linalg.norm((a.box[:2] + a.box[2:]) / 2 - (b.box[:2] + b.box[2:]) / 2) / reach
    return float(shift + np.abs(np.log(np.maximum(wa, 1.0) / np.maximum(wb, 1.0))).sum())


class EmbeddedBackend:
    name = "embedded"

    def __init__(self, workspace: tuple[float, float, float, float], *, background: np.ndarray | None = None,
                 embedder: Embedder | None = None) -> None:
        categories = CategoryModel.load() if MODEL_PATH.is_file() else None
        self.vision = SceneVision(workspace, background, categories)  # replaced whole by set_background
        self.embedder = embedder or Embedder()
        self.matcher = (Matcher(self.embedder, dict(categories.words), dict(categories.members)) if categories
                        else Matcher(self.embedder))
        self.model = f"scene-vision+{self.embedder.name}"

    # ---------------------------------------------------------------------------------------------- helpers
    def _seen(self, image: np.ndarray) -> list[SeenObject]:
        return self.vision.objects(image)

    @staticmethod
    def _inventory(objects: list[SeenObject]) -> str:
        return "; ".join(f"{o.phrase()} at {o.box.astype(int).tolist()}" for o in objects) or "nothing"

    def _relevant(self, request: Request, objects: list[SeenObject]) -> list[SeenObject]:
        if request.every:
            return [o for o in objects if self.matcher.fits(request, o)]
        return [self.matcher.best(request, objects)] if objects else []

    def _instruction(self, obj: SeenObject, objects: list[SeenObject], request: Request | None = None) -> str:
        """The plainest instruction that grounds back to the object among those seen: colour, shape and side,
        then with its depth, then with its size too (two red cans on the right need "front"/"back"). For a
        one-object `request` the same phrases name the object by the prompt's own words first: "grasp the red
        cup" proposes "the red cup in the middle", not "the red box" its outline reads as, and "grasp the yellow
        bottle" keeps "yellow" for a yellow-and-blue checkered bottle whose colours average to brown — the
        instruction is grounded again after a failed grasp has moved the object, and a brown bottle is then
        another object's name."""
        where = {"right": "on the right", "left": "on the left", "center": "in the middle"}[obj.horizontal]
        depth = {"front": " at the front", "back": " at the back", "middle": ""}[obj.depth]
        own = request is not None and not request.every
        colours = ([" and ".join(sorted(request.colours))] if own and request.colours else []) + [obj.colour]
        nouns = ([request.noun] if own and request.noun else []) + [SHAPE_WORD[obj.shape]]
        options = [f"Grasp the {size}{colour} {word} {where}{d} of the table."
                   for colour in dict.fromkeys(colours) for word in nouns
                   for size, d in (("", ""), ("", depth), (f"{obj.size} ", depth))]
        for text in options:
            if self.matcher.best(parse_request(text), objects) is obj:
                return text
        return options[-1]

    def _target_left(self, request: Request, initial: list[SeenObject], current: list[SeenObject]) -> list[SeenObject]:
        """What is left of a one-object prompt's target: the objects of its colour near its place at the start,
        each paired with one there now (nearest in place and size, one to one); the target is left when it keeps
        a partner. A failed grasp pushes or tips the target a few centimetres (its shape class may change, its
        colour does not) and it keeps its partner; a grasp takes it away — to the drop zone, which may be in
        view — and leaves it none. Counting alone would take a neighbour of its colour carried off instead (the
        orange bottle lifted from beside an orange mandarin) for the target."""
        if not initial:
            return []
        target = self.matcher.best(request, initial)
        centre = (target.box[:2] + target.box[2:]) / 2
        reach = PUSH_REACH * float(np.max(target.box[2:] - target.box[:2]))

        def near(objects: list[SeenObject]) -> list[SeenObject]:
            return [o for o in objects if has_colour(o, target.colour)
                    and np.linalg.norm((o.box[:2] + o.box[2:]) / 2 - centre) <= reach]

        before, now = near(initial), near(current)
        if not now:
            return []
        cost = np.array([[_unlike(a, b, reach) for b in now] for a in before])
        rows, cols = linear_sum_assignment(cost)
        paired = dict(zip(rows.tolist(), cols.tolist()))
        i = next(k for k, o in enumerate(before) if o is target)
        return [now[paired[i]]] if i in paired else []

    def _require_colour(self, request: Request, objects: list[SeenObject], text: str) -> None:
        """Grasping an object of another colour than the one asked for is worse than saying so: the object may
        be hidden behind another, or not there at all. (`ground` refuses only a colour foreign to its best
        match, FOREIGN_COLOUR_MARGIN: an instruction's place words often find the object whose colour was named
        otherwise — refusing at this margin there cost 82.9 → 80.7 % grounding.)"""
        if request.colours and not any(has_colour(o, c) for o in objects for c in request.colours):
            raise FailedPrecondition(f"nothing {'/'.join(sorted(request.colours))} is seen on the table for "
                                     f"{text!r}; seen: {self._inventory(objects)}")

    # --------------------------------------------------------------------------------------------- sub-tasks
    def propose(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Answer:
        objects = self._seen(current_head)
        if not objects:
            raise FailedPrecondition(f"no object on the table to grasp for {prompt!r}")
        request = parse_request(prompt)
        self._require_colour(request, objects, prompt)
        candidates = self._relevant(request, objects)
        note = ""
        if not candidates:  # nothing fits the words: the likeliest object is still the best next grasp
            candidates = [self.matcher.likeliest(request, objects)]
            note = " (no object fits exactly; taking the likeliest)"
        if request.every:
            candidates = surest(candidates, [self.matcher.confidence(request, o) for o in candidates])
        target = grasp_order(candidates)[0]
        instruction = self._instruction(target, objects, request)
        raw = (f"request: {request.describe()}; seen: {self._inventory(objects)}; "
               f"fitting: {len(candidates)}{note}; chosen: {target.phrase()}")
        return Answer(instruction, raw)

    def ground(self, instruction: str, head: np.ndarray) -> Answer:
        objects = self._seen(head)
        if not objects:
            raise FailedPrecondition(f"no object on the table matches {instruction!r}: the table looks empty")
        request = parse_request(instruction)
        target = self.matcher.best(request, objects)
        if request.colours:
            d = target.colour_distances
            if min(d[COLOUR_NAMES.index(c)] for c in request.colours) > d.min() + FOREIGN_COLOUR_MARGIN:
                # Nothing of the named colour, not even a near miss in colour naming: the object was taken,
                # tipped out of view or hidden, and the best match is another object (a purple ball asked for,
                # the red bottle beside it found) — grasping it would carry the wrong object away.
                raise FailedPrecondition(f"nothing {'/'.join(sorted(request.colours))} is seen for {instruction!r}; "
                                         f"the closest is the {target.phrase()}; seen: {self._inventory(objects)}")
        label = f"{target.colour} {SHAPE_WORD[target.shape]}"
        raw = f"request: {request.describe()}; seen: {self._inventory(objects)}; chosen: {target.phrase()}"
        return Answer(BoxAnswer(target.box.copy(), label, f"The {target.phrase()} of the table."), raw)

    def verify(self, instruction: str, head: np.ndarray, wrist: np.ndarray) -> Answer:
        request = parse_request(instruction)
        share, held, counted = held_share(wrist, request.colours)
        reasoning = (f"{share:.0%} of the wrist view is {counted}: the object is "
                     f"{'held in the hand' if held else 'not in the hand'}.")
        return Answer(Judgement(held, reasoning), f"{reasoning} {held}")

    def check_completion(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Answer:
        request = parse_request(prompt)
        current = self._seen(current_head)
        if request.every:
            left = [o for o in current if self.matcher.fits(request, o, LEFT_NOUN_SHARE, LEFT_COLOUR_MARGIN)]
        else:
            left = self._target_left(request, self._seen(initial_head), current)
        done = not left
        if done:
            reasoning = (f"No {request.what()} left on the table" if request.every
                         else f"The {request.what()} is no longer on the table")
        else:
            reasoning = f"Still on the table: {'; '.join(o.phrase() for o in left)}"
        return Answer(Judgement(done, reasoning), f"{reasoning}: {done}.")

    def set_background(self, head: np.ndarray | None) -> bool:
        # A new SceneVision, not a changed one: a sub-task running on another thread keeps the one it began with.
        self.vision = self.vision.with_background(head)
        return True

    def close(self) -> None:
        pass
