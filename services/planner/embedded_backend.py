"""The `embedded` backend (the offline default): classical vision on the head image plus sentence embeddings.

It sees the objects on the table (`scene_vision`), reads prompts (`language`), orders grasps by the paper's
rules, and judges grasps and completion from the images: a grasp succeeded when the wrist camera, which
rides on the hand, is filled by the target's colour; a prompt is done when no object it asks for is left on
the table. Its raw text is a short account of what it saw, for the event log.
"""

from __future__ import annotations

import cv2
import numpy as np

from dexgrasp_client.errors import FailedPrecondition

from .answers import BoxAnswer, Judgement
from .backend import Answer
from .categories import MODEL_PATH, CategoryModel
from .embedding import Embedder
from .language import Matcher, Request, grasp_order, np_iou, parse_request
from .scene_vision import COLOUR_NAMES, SHAPE_WORD, SeenObject, SceneVision, NAMED_LAB

WRIST_SIZE = (80, 60)  # the wrist view is judged at this size: colour fractions need no detail
HELD_FRACTION = 0.12  # share of the wrist view the target must fill to count as held
HELD_COLOUR_MARGIN = 14.0  # Lab distance: a wrist pixel is the target's colour when within this of its nearest
CHROMATIC = frozenset(c for c in COLOUR_NAMES if c not in ("white", "grey", "black"))
SAME_PLACE_IOU = 0.4  # an object in the current image at the initial target's place is the same object


class EmbeddedBackend:
    name = "embedded"

    def __init__(self, workspace: tuple[float, float, float, float], *, background: np.ndarray | None = None,
                 embedder: Embedder | None = None) -> None:
        categories = CategoryModel.load() if MODEL_PATH.is_file() else None
        self.vision = SceneVision(workspace, background, categories)
        self.embedder = embedder or Embedder()
        self.matcher = Matcher(self.embedder, dict(categories.words) if categories else {})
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

    @staticmethod
    def _instruction(obj: SeenObject) -> str:
        where = {"right": "on the right", "left": "on the left", "center": "in the middle"}[obj.horizontal]
        depth = {"front": " front", "back": " back", "middle": ""}[obj.depth]
        return f"Grasp the {obj.colour} {SHAPE_WORD[obj.shape]} {where}{depth and ' at the' + depth} of the table."

    # --------------------------------------------------------------------------------------------- sub-tasks
    def propose(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Answer:
        objects = self._seen(current_head)
        if not objects:
            raise FailedPrecondition(f"no object on the table to grasp for {prompt!r}")
        request = parse_request(prompt)
        candidates = self._relevant(request, objects)
        note = ""
        if not candidates:  # nothing fits the words: the closest object is still the best next grasp
            candidates = [self.matcher.best(request, objects)]
            note = " (no object fits exactly; taking the closest)"
        target = grasp_order(candidates)[0]
        instruction = self._instruction(target)
        raw = (f"request: {request.describe()}; seen: {self._inventory(objects)}; "
               f"fitting: {len(candidates)}{note}; chosen: {target.phrase()}")
        return Answer(instruction, raw)

    def ground(self, instruction: str, head: np.ndarray) -> Answer:
        objects = self._seen(head)
        if not objects:
            raise FailedPrecondition(f"no object on the table matches {instruction!r}: the table looks empty")
        request = parse_request(instruction)
        target = self.matcher.best(request, objects)
        label = f"{target.colour} {SHAPE_WORD[target.shape]}"
        raw = f"request: {request.describe()}; seen: {self._inventory(objects)}; chosen: {target.phrase()}"
        return Answer(BoxAnswer(target.box.copy(), label, f"The {target.phrase()} of the table."), raw)

    def verify(self, instruction: str, head: np.ndarray, wrist: np.ndarray) -> Answer:
        request = parse_request(instruction)
        small = cv2.resize(wrist, WRIST_SIZE, interpolation=cv2.INTER_AREA)
        lab = cv2.cvtColor(small, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float32)
        d = lab[:, None, :] - NAMED_LAB[None]
        d[..., 0] *= 0.5
        dist = np.sqrt((d ** 2).sum(-1))
        nearest = dist.min(axis=1)
        # Without a colour word the table's white and the room's black would count as "object": use the
        # chromatic colours only.
        colours = request.colours or CHROMATIC
        idx = [COLOUR_NAMES.index(c) for c in colours]
        share = float((dist[:, idx].min(axis=1) <= nearest + HELD_COLOUR_MARGIN).mean())
        held = share >= HELD_FRACTION
        what = "/".join(sorted(request.colours)) or "any colour"
        reasoning = (f"{share:.0%} of the wrist view is {what}: the object is "
                     f"{'held in the hand' if held else 'not in the hand'}.")
        return Answer(Judgement(held, reasoning), f"{reasoning} {held}")

    def check_completion(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Answer:
        request = parse_request(prompt)
        current = self._seen(current_head)
        if request.every:
            left = [o for o in current if self.matcher.fits(request, o)]
        else:
            initial = self._seen(initial_head)
            if not initial:
                left = []
            else:
                target = self.matcher.best(request, initial)
                left = [o for o in current if np_iou(o.box, target.box) >= SAME_PLACE_IOU
                        and o.colour_distances[COLOUR_NAMES.index(target.colour)] <= o.colour_distances.min() + 18]
        done = not left
        if done:
            reasoning = f"No {request.describe()} remains on the table"
        else:
            reasoning = f"Still on the table: {'; '.join(o.phrase() for o in left)}"
        return Answer(Judgement(done, reasoning), f"{reasoning}: {done}.")

    def close(self) -> None:
        pass
