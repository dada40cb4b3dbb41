"""What a planner backend implements: the four sub-tasks on prepared images, each answer with its raw text.

The core (`core.Planner`) validates inputs, applies the workspace crop, times the call and builds the trace;
a backend only answers. Backends raise `PlannerAnswerError` (UNAVAILABLE, raw answer attached) when their
model is down or answers something unusable, and `InvalidArgument` for input they cannot use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .answers import BoxAnswer, Judgement


@dataclass(frozen=True)
class Answer:
    """A backend's reply: the parsed value and the text the model produced (for the event log)."""

    value: object
    raw_text: str


class PlannerBackend(Protocol):
    name: str  # "openai", "embedded", "oracle"
    model: str  # the model id as the backend knows it

    def propose(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Answer: ...  # value: str
    def ground(self, instruction: str, head: np.ndarray) -> Answer: ...  # value: BoxAnswer
    def verify(self, instruction: str, head: np.ndarray, wrist: np.ndarray) -> Answer: ...  # value: Judgement
    def check_completion(self, prompt: str, initial_head: np.ndarray,
                         current_head: np.ndarray) -> Answer: ...  # value: Judgement
    # The empty table's picture (None: none); returns whether the backend compares scenes with it.
    def set_background(self, head: np.ndarray | None) -> bool: ...
    def close(self) -> None: ...


__all__ = ["Answer", "BoxAnswer", "Judgement", "PlannerBackend"]
