"""The `oracle` backend: the emulator's ground truth, for evaluating the controller alone. Never a default.

It reads a ground-truth provider (e.g. `RobotClient.ground_truth`, configured by target) at call time, so the
planner never imports the emulator. Objects are matched to words by their names ("red_soda_bottle_01") and
categories; boxes are the emulator's own head-camera boxes.
"""

from __future__ import annotations

import re
from typing import Callable

import numpy as np

from dexgrasp_client.errors import FailedPrecondition
from dexgrasp_client.robot import GroundTruth, ObjectTruth

from .answers import BoxAnswer, Judgement
from .backend import Answer
from .language import parse_request

GroundTruthProvider = Callable[[], GroundTruth]


def _tokens(obj: ObjectTruth) -> set[str]:
    return set(re.findall(r"[a-z]+", obj.name.lower())) | set(obj.category.split("_"))


def _stem(word: str) -> str:
    return word[:-1] if word.endswith("s") and len(word) > 3 else word


class OracleBackend:
    name = "oracle"
    model = "emulator-ground-truth"

    def __init__(self, provider: GroundTruthProvider, on_close: Callable[[], None] = lambda: None) -> None:
        self.provider = provider
        self._on_close = on_close

    def _fits(self, text: str, obj: ObjectTruth) -> float:
        request = parse_request(text)
        tokens = {_stem(t) for t in _tokens(obj)}
        words = {_stem(w) for w in request.noun.split()} | set(request.colours)
        if request.everything:
            return 1.0
        return len(words & tokens) / max(len(words), 1)

    def _on_table(self) -> tuple[GroundTruth, list[ObjectTruth]]:
        truth = self.provider()
        return truth, [o for o in truth.objects if o.on_table and o.head_box is not None]

    def _named(self, text: str, objects: list[ObjectTruth]) -> ObjectTruth:
        if not objects:
            raise FailedPrecondition(f"oracle: no object on the table for {text!r}")
        return max(objects, key=lambda o: self._fits(text, o))

    def propose(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Answer:
        truth, objects = self._on_table()
        target = next((o for o in objects if o.name == truth.target), None) or self._named(prompt, objects)
        text = f"Grasp the {target.name.rsplit('_', 1)[0].replace('_', ' ')}."
        return Answer(text, f"oracle: {target.name}")

    def ground(self, instruction: str, head: np.ndarray) -> Answer:
        _, objects = self._on_table()
        target = self._named(instruction, objects)
        return Answer(BoxAnswer(np.asarray(target.head_box, dtype=np.float64), target.category, target.name),
                      f"oracle: {target.name} at {np.asarray(target.head_box).round(1).tolist()}")

    def verify(self, instruction: str, head: np.ndarray, wrist: np.ndarray) -> Answer:
        truth = self.provider()
        held = [o for o in truth.objects if o.in_hand]
        ok = bool(held) and any(self._fits(instruction, o) > 0 for o in held)
        reasoning = f"in hand: {[o.name for o in held]}"
        return Answer(Judgement(ok, reasoning), f"oracle: {reasoning}: {ok}")

    def check_completion(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Answer:
        request = parse_request(prompt)
        _, objects = self._on_table()
        if request.every:
            left = [o.name for o in objects if self._fits(prompt, o) >= 0.5]
        else:
            best = max(objects, key=lambda o: self._fits(prompt, o), default=None)
            left = [best.name] if best is not None and self._fits(prompt, best) >= 0.5 else []
        done = not left
        return Answer(Judgement(done, f"left: {left}"), f"oracle: left {left}: {done}")

    def set_background(self, head: np.ndarray | None) -> bool:
        return False  # the emulator's ground truth needs no picture

    def close(self) -> None:
        self._on_close()
