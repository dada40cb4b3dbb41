"""One task, start to end: the paper's loop (§4.1, DESIGN.md §2) over the four services' APIs.

    check completion ─ done ─► succeeded (failed if attempts were made and none was verified)
      │ not done
    propose instruction ─► ground box ─► segment + start tracking
      ─► controller chunks, first k actions each, the tracker stepped on every control step
      ─► once the hand has closed and had time to lift: verify (by the hand's joints once they have stopped,
         by the planner's wrist view before) ─► yes: place ─► the target still on the table: another object
         was carried, a failed attempt
         │ no: control goes on (verified again after each closing) until the attempt's step limit,
         then reset and ground again

Every decision is reported as an event. The loop knows the robot only through its `describe()`: which joints
are the hand (for "has the hand closed"), their limits, and the controller's expected image sizes.

Which calls are retried: planner, perception and controller calls have no effect on the world, so an
UNAVAILABLE answer is retried with backoff; robot motions are never retried (a repeated chunk would move the
arm twice) and fail the task, with the lease released so a person or another client can take over.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, TypeVar

import cv2
import numpy as np

from dexgrasp_client.controller import ControllerAPI
from dexgrasp_client.errors import Cancelled, FailedPrecondition, InvalidArgument, Unavailable
from dexgrasp_client.orchestrator import Task, TaskStatus
from dexgrasp_client.perception import PerceptionAPI
from dexgrasp_client.planner import PlannerAPI
from dexgrasp_client.robot import RobotAPI
from dexgrasp_client.types import Observation

T = TypeVar("T")
# Of a hand joint's range per control step, on average: below it the fingers have stopped (the emulated hand's
# fingers close at up to 0.13 when nothing is in their way).
HAND_STALLED = 0.01


def hand_shortfall(commanded: np.ndarray, measured: np.ndarray, span: np.ndarray) -> float:
    """How far the measured hand joints are short of the commanded ones, on average, as a share of their `span`s
    (the same three over the hand's joints only)."""
    return float(np.mean((np.asarray(commanded) - np.asarray(measured)) / span))


@dataclass(frozen=True)
class LoopSettings:
    max_steps_per_attempt: int = 200  # control steps (10 s at 20 Hz; the demonstrations grasp in ~4 s)
    # The hand counts as closed when its commanded joints are this far from open to closed on average (the
    # demonstrations command ≤ 0.35 before the grasp and ≥ 0.9 once closed).
    grasp_closure: float = 0.8
    # Control steps from closing to the verification: the demonstrations lift for ~19 steps after closing.
    lift_steps: int = 20
    # The hand's own joints decide the verification once they have stopped moving: held when they stopped on
    # average at least this far (of their range) short of the commanded ones — something in the hand stopped the
    # fingers — and not held otherwise. The wrist view (the planner) decides while they still move, and always
    # at 0 — for a hand whose measured joints only echo their commands. Expert grasps lifted, then the same hand
    # closed again on nothing in the air (`python benchmarks/verification_sources.py`): 0.087-0.40 against
    # 0-0.021 short over the single-unseen, train, unseen-cover and unseen-light scenes of seed 0; the shipped
    # controller's hand closed on nothing stops 0.02-0.03 short. The wrist view alone is right in 53 % of those
    # cases under the unseen lights (a held object in shadow shows no hue; an object fallen below the camera
    # reads as held), 82 % on the covers, 93-100 % on the white table (docs/planner.md).
    held_shortfall: float = 0.05
    robot_masks: bool = True  # tell the tracker where the robot's own arm and hand are seen
    execute_steps: int = 0  # actions executed per chunk; 0: the controller's own receding horizon
    retries: int = 3  # tries after the first for calls without effect on the world, on UNAVAILABLE
    retry_backoff_s: float = 0.5
    seed: int = 0  # controller noise seeds derive from it and the task's place in the run order


@dataclass
class Services:
    planner: PlannerAPI
    perception: PerceptionAPI
    controller: ControllerAPI
    robot: RobotAPI


Emit = Callable[..., None]  # emit(kind, message, *, box=None, mask=None, **payload)


def _fit_image(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    return image if image.shape[1::-1] == tuple(size) else cv2.resize(image, size, interpolation=cv2.INTER_AREA)


def _fit_mask(mask: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    if mask.shape[::-1] == tuple(size):
        return mask
    return cv2.resize(mask.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST) > 0


class GraspLoop:
    """Runs tasks on one robot; `run(task)` returns the task's final status and error text."""

    def __init__(self, services: Services, settings: LoopSettings, emit: Emit, cancelled: Callable[[], bool],
                 save: Callable[[], None], run_index: int = 0) -> None:
        self.s = services
        self.run_index = run_index  # the how-manieth task this orchestrator runs: seeds its controller noise
        self.settings = settings
        self._emit = emit
        self._cancelled = cancelled
        self._save = save
        self._chunks = 0

    # ------------------------------------------------------------------------------------------ plumbing
    def _check_cancelled(self) -> None:
        if self._cancelled():
            raise Cancelled("cancelled by request")

    def _retried(self, what: str, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """`fn(*args)` for a call without effect on the world, retried on Unavailable with backoff."""
        for attempt in range(self.settings.retries + 1):
            self._check_cancelled()
            try:
                return fn(*args, **kwargs)
            except Unavailable as exc:
                if attempt == self.settings.retries:
                    raise Unavailable(f"{what} failed {attempt + 1} times: {exc}") from None
                delay = self.settings.retry_backoff_s * 2 ** attempt
                self._emit("retry", f"{what} unavailable, retrying in {delay:.1f} s: {exc}", call=what,
                           attempt=attempt + 1)
                time.sleep(delay)
        raise AssertionError("unreachable")

    def _observe(self) -> Observation:
        return self._retried("robot.observe", self.s.robot.observe, include_images=True,
                             include_robot_mask=self.settings.robot_masks)

    # -------------------------------------------------------------------------------------------- a task
    def run(self, task: Task) -> tuple[TaskStatus, str]:
        robot = self.s.robot.describe()
        ctrl = self._retried("controller.describe", self.s.controller.describe)
        if ctrl.joint_names and ctrl.joint_names != robot.joint_names:
            raise FailedPrecondition(f"controller {ctrl.model_id!r} acts on joints {ctrl.joint_names}, the robot "
                                     f"{robot.name!r} has {robot.joint_names}")
        self._hand = np.array([j.group == "hand" for j in robot.joints])
        self._lower = np.array([j.lower for j in robot.joints])[self._hand]
        self._range = np.array([j.upper - j.lower for j in robot.joints])[self._hand]
        self._ctrl = ctrl
        self._k = self.settings.execute_steps or ctrl.execute_steps
        self._chunks = 0
        lease = self.s.robot.acquire_control(f"orchestrator:{task.task_id}")
        try:
            initial = self._observe().head
            for grasp in range(1, task.max_grasps + 2):  # the last round only checks completion
                current = self._observe().head
                completion = self._retried("planner.check_completion", self.s.planner.check_completion,
                                           task.prompt, initial, current)
                self._emit("completion", "the prompt is done" if completion.done else "the prompt is not done yet",
                           done=completion.done, reasoning=completion.reasoning, raw_text=completion.trace.raw_text)
                if completion.done:
                    if grasp > 1 and task.grasps_succeeded == 0:
                        # Attempts were made and none held: what the planner no longer sees was pushed or
                        # knocked away, not grasped.
                        return TaskStatus.FAILED, ("the planner sees nothing left to grasp, but no grasp was "
                                                   "verified: the objects were pushed out of reach or out of view")
                    return TaskStatus.SUCCEEDED, ""
                if grasp > task.max_grasps:
                    break
                proposal = self._retried("planner.propose", self.s.planner.propose, task.prompt, initial, current)
                self._emit("proposal", proposal.instruction, instruction=proposal.instruction, grasp=grasp,
                           raw_text=proposal.trace.raw_text)
                if self._grasp(task, lease.lease_id, proposal.instruction):
                    task.grasps_succeeded += 1
                    self._save()
            return TaskStatus.FAILED, f"the prompt was not completed within {task.max_grasps} grasps"
        finally:
            try:
                self.s.robot.release_control(lease.lease_id)
            except Exception:  # the lease times out on its own; the task's own outcome matters more
                pass

    def _grasp(self, task: Task, lease_id: str, instruction: str) -> bool:
        """Up to `max_attempts_per_grasp` attempts at one instruction; True once one is verified and placed."""
        for attempt in range(1, task.max_attempts_per_grasp + 1):
            task.attempts += 1
            self._save()
            obs = self._observe()
            try:
                grounding = self._retried("planner.ground", self.s.planner.ground, instruction, obs.head)
            except FailedPrecondition as exc:
                # The planner no longer sees what the instruction names (taken, knocked out of view, hidden):
                # another attempt at it would grasp whatever resembles it; the next proposal sees the table anew.
                self._emit("grounding", f"{instruction} → not found: {exc}", error=str(exc))
                return False
            self._emit("grounding", f"{instruction} → {grounding.label or 'object'} at "
                       f"{np.round(grounding.box).astype(int).tolist()}", box=grounding.box, label=grounding.label,
                       description=grounding.description, raw_text=grounding.trace.raw_text)
            try:
                track = self._retried("perception.start", self.s.perception.start, obs.head, box=grounding.box)
            except InvalidArgument as exc:  # the box holds no object: a failed attempt, the arm never moved
                self._emit("segmentation", f"no target mask: {exc}", box=grounding.box, error=str(exc))
                self._emit("attempt", f"attempt {attempt}: failed (nothing to grasp in the box)", attempt=attempt,
                           grasped=False, reason=f"segmentation: {exc}", steps=0)
                continue
            self._emit("segmentation", f"target mask of {int(track.mask.sum())} pixels", mask=track.mask,
                       box=grounding.box, confidence=track.confidence, session_id=track.session_id)
            try:
                grasped, reason, steps = self._attempt(lease_id, instruction, obs, track.session_id, track.mask)
            finally:
                try:
                    self.s.perception.stop(track.session_id)
                except Exception:  # sessions expire on their own when idle
                    pass
            other = False
            if grasped:
                self.s.robot.place(lease_id)
                self._emit("place", "placed the object in the drop zone")
                # A hand closed beside the target can lift its neighbour, and the fingers' stop reads as held
                # all the same; with the arm home again the head camera shows whether the target is still there.
                left = self._retried("planner.check_completion", self.s.planner.check_completion, instruction,
                                     obs.head, self._observe().head)
                if not left.done:
                    grasped, other = False, True
                    reason = f"another object was carried: the target is still on the table ({left.reasoning})"
            self._emit("attempt", f"attempt {attempt}: {'grasped' if grasped else 'failed'} ({reason})",
                       attempt=attempt, grasped=grasped, reason=reason, steps=steps, carried_other=other)
            if grasped:
                return True
            self.s.robot.reset(lease_id=lease_id)
            self._emit("reset", "robot reset to its initial pose")
        return False

    def _chunk_seed(self) -> int:
        # Hashed from (seed, which task of this process, chunk), so a rerun of the same tasks is reproducible:
        # consecutive small seeds gave every task the same first chunks' noise, and with it the same
        # first-attempt miss (single-unseen 20 % @1 with them). Never 0, which asks for fresh noise.
        parts = [self.settings.seed, self.run_index, self._chunks]
        return 1 + int(np.random.SeedSequence(parts).generate_state(1)[0] % (2 ** 31 - 2))

    def _closure(self, action: np.ndarray) -> float:
        return float(np.mean((action[self._hand] - self._lower) / self._range))

    def _shortfall(self, action: np.ndarray, before: np.ndarray, after: np.ndarray) -> float | None:
        """How far the hand's measured joints stopped short of the commanded ones, on average, as a share of their
        ranges; None while they still move (a closing hand lags its commands at first)."""
        hand = np.asarray(after)[self._hand]
        if np.mean(np.abs(hand - np.asarray(before)[self._hand]) / self._range) > HAND_STALLED:
            return None
        return hand_shortfall(action[self._hand], hand, self._range)

    def _attempt(self, lease_id: str, instruction: str, obs: Observation, session: str,
                 mask: np.ndarray) -> tuple[bool, str, int]:
        """Closed-loop control until verification or the step limit: (grasped, reason, control steps)."""
        sizes, queue, closed_for, verdicts = self._ctrl.image_sizes, [], 0, []
        for step in range(1, self.settings.max_steps_per_attempt + 1):
            self._check_cancelled()
            if not queue:
                frame = Observation(state=obs.state, capture_time=obs.capture_time,
                                    head=_fit_image(obs.head, sizes["head"]),
                                    wrist=_fit_image(obs.wrist, sizes["wrist"]), observation_id=obs.observation_id)
                self._chunks += 1
                chunk = self._retried("controller.predict", self.s.controller.predict, frame,
                                      _fit_mask(mask, self._ctrl.mask_size),
                                      seed=self._chunk_seed())
                queue = list(chunk.actions[: self._k])
            action = np.asarray(queue.pop(0), dtype=np.float64)
            self.s.robot.execute_chunk(lease_id, action[None])
            closed_for = closed_for + 1 if self._closure(action) >= self.settings.grasp_closure else 0
            before, obs = obs.state, self._observe()
            if closed_for and closed_for % self.settings.lift_steps == 0:
                verdict = self._retried("planner.verify", self.s.planner.verify, instruction, obs.head, obs.wrist)
                held, reasoning = verdict.success, verdict.reasoning or ("held" if verdict.success else "not held")
                short = self._shortfall(action, before, obs.state) if self.settings.held_shortfall > 0 else None
                if short is not None:
                    held = short >= self.settings.held_shortfall
                    reasoning = (f"the fingers stopped {short:.2f} of their range short of their targets: "
                                 f"{'something is' if held else 'nothing is'} in the hand (the wrist view: "
                                 f"{reasoning})")
                verdicts.append(reasoning)
                self._emit("verification", "grasp verified" if held else "grasp not verified", grasped=held,
                           reasoning=reasoning, raw_text=verdict.trace.raw_text, step=step,
                           planner_verdict=verdict.success)
                if held:
                    return True, verdicts[-1], step
                # Not held: the controller may reopen and try again within the attempt, as in the evaluation
                # (an attempt is its step limit); verified again after each closing, or lift_steps later.
            mask = self._retried("perception.step", self.s.perception.step, session, obs.head,
                                 obs.head_robot_mask).mask
        limit = self.settings.max_steps_per_attempt
        why = verdicts[-1] if verdicts else f"the hand did not close within {limit} control steps"
        return False, why, limit
