"""The planner's core: the paper's four sub-tasks over a backend, with validated inputs and a trace per answer.

Plain Python, numpy in and out, no transport: the gRPC and HTTP adapters and `PlannerClient` share this API.
"""

from __future__ import annotations

import time

import numpy as np

from dexgrasp_client import codec
from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.planner import (MAX_PROMPT_CHARS, Background, Completion, Grounding, Proposal, Trace,
                                     Verification)

from .backend import Answer, PlannerBackend
from .prompts import PROMPT_VERSION
from .workspace import crop_to_workspace


def check_text(text: str, what: str) -> str:
    if not isinstance(text, str):
        raise InvalidArgument(f"{what}: expected a string, got {type(text).__name__}")
    text = text.strip()
    if not text:
        raise InvalidArgument(f"{what}: empty")
    if len(text) > MAX_PROMPT_CHARS:
        raise InvalidArgument(f"{what}: {len(text)} characters, over the limit of {MAX_PROMPT_CHARS}")
    return text


def _check_image(image, what: str) -> np.ndarray:
    if image is None:
        raise InvalidArgument(f"{what}: missing")
    return codec.check_rgb(image, what)


class Planner:
    """`PlannerAPI` in-process: the workspace crop on proposal, grounding and completion images, not on
    verification (the hand may hold the object outside the table region)."""

    def __init__(self, backend: PlannerBackend, workspace: tuple[float, float, float, float]) -> None:
        self.backend = backend
        self.workspace = workspace

    def _trace(self, answer: Answer, start: float) -> Trace:
        return Trace(self.backend.name, self.backend.model, (time.perf_counter() - start) * 1e3, answer.raw_text,
                     PROMPT_VERSION)

    def _crop(self, image: np.ndarray) -> np.ndarray:
        return crop_to_workspace(image, self.workspace)

    def propose(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Proposal:
        prompt = check_text(prompt, "prompt")
        initial = self._crop(_check_image(initial_head, "initial_head"))
        current = self._crop(_check_image(current_head, "current_head"))
        start = time.perf_counter()
        answer = self.backend.propose(prompt, initial, current)
        return Proposal(str(answer.value), self._trace(answer, start))

    def ground(self, instruction: str, head: np.ndarray) -> Grounding:
        instruction = check_text(instruction, "instruction")
        image = self._crop(_check_image(head, "head"))
        start = time.perf_counter()
        answer = self.backend.ground(instruction, image)
        box = answer.value
        return Grounding(np.asarray(box.box, dtype=np.float64), box.label, box.description, self._trace(answer, start))

    def verify(self, instruction: str, head: np.ndarray, wrist: np.ndarray) -> Verification:
        instruction = check_text(instruction, "instruction")
        head = _check_image(head, "head")
        wrist = _check_image(wrist, "wrist")
        start = time.perf_counter()
        answer = self.backend.verify(instruction, head, wrist)
        return Verification(bool(answer.value.value), answer.value.reasoning, self._trace(answer, start))

    def check_completion(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Completion:
        prompt = check_text(prompt, "prompt")
        initial = self._crop(_check_image(initial_head, "initial_head"))
        current = self._crop(_check_image(current_head, "current_head"))
        start = time.perf_counter()
        answer = self.backend.check_completion(prompt, initial, current)
        return Completion(bool(answer.value.value), answer.value.reasoning, self._trace(answer, start))

    def set_background(self, head: np.ndarray | None) -> Background:
        """The head camera's view of the empty table (robot at home), uncropped: the backend's own table region
        decides what it compares. None forgets it."""
        image = None if head is None else _check_image(head, "head")
        used = self.backend.set_background(image)
        h, w = image.shape[:2] if image is not None else (0, 0)
        return Background(image is not None, used, self.backend.name, w, h)

    def close(self) -> None:
        self.backend.close()
