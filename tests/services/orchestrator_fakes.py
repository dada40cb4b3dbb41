"""Scripted planner, perception and controller for the orchestrator's tests, beside the real emulated robot.

Each fake keeps what it was called with, so a test can check what the loop sent (image sizes, robot masks)
as well as what it decided.
"""

from __future__ import annotations

import time

import numpy as np

from dexgrasp_client.controller import ControllerDescription, ImageInput
from dexgrasp_client.errors import FailedPrecondition, InvalidArgument, Unavailable
from dexgrasp_client.perception import TrackingResult
from dexgrasp_client.planner import Background, Completion, Grounding, Proposal, Trace, Verification
from dexgrasp_client.types import ActionChunk

TRACE = Trace("scripted", "test", 0.0, "", "test")
BOX = np.array([10.0, 8.0, 30.0, 24.0])
INSTRUCTION = "Grasp the red cube."  # what the scripted planner proposes


class ScriptedPlanner:
    """Done after `needed` verified grasps, or from the `vanish_at`-th completion check on (the objects were
    knocked out of view); `verdicts` are the verification answers in turn; the first `ground_failures`
    groundings answer Unavailable; the groundings numbered in `not_found` (from 1) find nothing the instruction
    names (FailedPrecondition)."""

    def __init__(self, verdicts=(True,), needed: int = 1, ground_failures: int = 0, vanish_at: int = 0,
                 not_found: tuple[int, ...] = (), others: tuple[bool, ...] = ()) -> None:
        self.verdicts = list(verdicts)
        self.others = list(others)  # after each verified grasp in turn: whether another object was carried
        self.needed = needed
        self.verified = 0
        self.ground_failures = ground_failures
        self.vanish_at = vanish_at
        self.not_found = not_found
        self.calls: list[str] = []
        self.backgrounds: list[np.ndarray] = []

    def check_completion(self, prompt, initial_head, current_head) -> Completion:
        if prompt == INSTRUCTION:  # after a place: did the instruction's target leave the table?
            self.calls.append("check_target")
            other = self.others.pop(0) if self.others else False
            self.verified -= other
            return Completion(not other, "the red cube is still on the table" if other else "the red cube is gone",
                              TRACE)
        self.calls.append("check_completion")
        gone = 0 < self.vanish_at <= self.calls.count("check_completion")
        return Completion(gone or self.verified >= self.needed, f"{self.verified} of {self.needed} grasped", TRACE)

    def propose(self, prompt, initial_head, current_head) -> Proposal:
        self.calls.append("propose")
        return Proposal(INSTRUCTION, TRACE)

    def ground(self, instruction, head) -> Grounding:
        self.calls.append("ground")
        if self.ground_failures > 0:
            self.ground_failures -= 1
            raise Unavailable("planner backend is restarting")
        if self.calls.count("ground") in self.not_found:
            raise FailedPrecondition(f"nothing red is seen for {instruction!r}; seen: a blue ball")
        return Grounding(BOX.copy(), "cube", "a red cube", TRACE)

    def verify(self, instruction, head, wrist) -> Verification:
        self.calls.append("verify")
        ok = self.verdicts.pop(0) if self.verdicts else False
        self.verified += ok
        return Verification(ok, "held" if ok else "nothing in the hand", TRACE)

    def set_background(self, head) -> Background:
        self.backgrounds.append(head)
        return Background(True, True, "scripted", head.shape[1], head.shape[0])

    def close(self) -> None:
        pass


class BoxPerception:
    """Tracks a fixed box; records the robot masks it was given; the first `empty_boxes` starts find nothing."""

    def __init__(self, empty_boxes: int = 0) -> None:
        self.empty_boxes = empty_boxes
        self.robot_masks: list[np.ndarray | None] = []
        self.stopped: list[str] = []
        self._sessions = 0

    def _mask(self, image: np.ndarray) -> np.ndarray:
        mask = np.zeros(image.shape[:2], bool)
        x1, y1, x2, y2 = BOX.astype(int)
        mask[y1:y2, x1:x2] = True
        return mask

    def start(self, image, *, mask=None, box=None) -> TrackingResult:
        if self.empty_boxes > 0:
            self.empty_boxes -= 1
            raise InvalidArgument("box [1.0, 2.0, 3.0, 4.0]: the scripted segmenter found no object in it")
        self._sessions += 1
        return TrackingResult(f"s{self._sessions}", self._mask(image), 1.0, 0)

    def step(self, session_id, image, robot_mask=None) -> TrackingResult:
        self.robot_masks.append(robot_mask)
        return TrackingResult(session_id, self._mask(image), 1.0, len(self.robot_masks))

    def stop(self, session_id) -> None:
        self.stopped.append(session_id)

    def close(self) -> None:
        pass


class ClosingController:
    """Holds the arm and closes the hand over `close_after` chunks (never, when 0); records input sizes."""

    def __init__(self, joints, size=(32, 24), horizon: int = 8, execute_steps: int = 4, close_after: int = 3,
                 delay_s: float = 0.0) -> None:
        self.joints = joints
        self.size = size
        self.horizon = horizon
        self.execute_steps = execute_steps
        self.close_after = close_after
        self.delay_s = delay_s
        self.seen: list[tuple] = []
        self.chunks = 0

    def describe(self) -> ControllerDescription:
        w, h = self.size
        return ControllerDescription("scripted-closing", "test", self.horizon, 13, 13, 20.0, self.execute_steps, 1,
                                     [ImageInput("head", w, h), ImageInput("wrist", w, h)], w, h,
                                     [j.name for j in self.joints])

    def predict(self, observation, mask, seed=None) -> ActionChunk:
        time.sleep(self.delay_s)
        self.chunks += 1
        self.seen.append((observation.head.shape, observation.wrist.shape, mask.shape, seed))
        hand = np.array([j.group == "hand" for j in self.joints])
        upper = np.array([j.upper for j in self.joints])
        closing = min(1.0, self.chunks / self.close_after) if self.close_after else 0.0
        action = np.asarray(observation.state, dtype=np.float32).copy()
        action[hand] = upper[hand] * closing
        return ActionChunk(np.tile(action, (self.horizon, 1)), 0.05, observation.observation_id,
                           observation.capture_time)

    def close(self) -> None:
        pass
