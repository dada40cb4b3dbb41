"""The diffusion controller as a grasp-evaluation policy (`sim_robot.evaluation`), in-process or remote.

Evaluation glue: it joins the emulator to the controller through `ControllerAPI` only, so the same episodes
run against the local core or a served controller (`grpc://...`). Target masks:
- `ground-truth` (default): the emulator's segmentation — the controller alone, like the paper's controller row;
- `perception`: the perception service's tracker, started from the target's ground-truth box (standing in for
  the planner's grounding) and stepped on every control step's head frame, as Cutie runs in the paper. Each
  episode's result reports the tracked mask's IoU against the ground truth (`policy.mask_iou`), so the gap
  between the two modes is attributable.

Receding horizon in lockstep: the evaluator steps the simulation once per `act`, so no time passes while the
controller thinks and no action is late; a chunk's first `execute_steps` actions are executed, then the next
observation is sent. Frames are rendered here, once per chunk (every step for the tracker), rather than
declared in `observes` (which renders them at every control step whether they are read or not).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dexgrasp_client.controller import ControllerAPI
from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.perception import PerceptionAPI
from dexgrasp_client.types import Observation
from services.perception.masks import iou, mask_box
from sim_robot.evaluation import Policy, PolicyObservation, register_policy
from sim_robot.recorder import derive_seed

POLICY_NAME = "controller"
LOCAL = "local"
# "perception+robot": tracked, the tracker told where the robot's own arm and hand are seen in each frame
MASK_SOURCES = ("ground-truth", "perception", "perception+robot")


class ControllerPolicy(Policy):
    """One episode's policy over a shared controller; chunk seeds derive from the episode seed (reproducible)."""

    observes = frozenset()

    def __init__(self, controller: ControllerAPI, *, seed: int = 0, execute_steps: int = 0,
                 perception: PerceptionAPI | None = None, robot_masks: bool = False) -> None:
        self._controller = controller
        self._perception = perception  # None: ground-truth masks
        self._robot_masks = robot_masks
        self._session: str | None = None
        self._mask: np.ndarray | None = None
        self._ious: list[float] = []
        self.description = controller.describe()
        k = execute_steps or self.description.execute_steps
        if not 1 <= k <= self.description.horizon:
            raise InvalidArgument(f"execute_steps {k} outside 1..{self.description.horizon} (the chunk horizon)")
        self.execute_steps = k
        self._seed = seed
        self._attempt = -1
        self._chunks = 0
        self._queue: list[np.ndarray] = []
        self._emulator = None
        self._target = ""

    def reset(self, emulator, target: str) -> None:
        sizes = {camera: tuple(size) for camera, size in emulator.camera_sizes.items()}
        expected = self.description.image_sizes
        wrong = {c: sizes.get(c) for c in expected if sizes.get(c) != expected[c]}
        if wrong:
            raise InvalidArgument(f"the emulator renders {wrong} but controller {self.description.model_id!r} "
                                  f"expects {expected}: evaluate at its resolution (--resolution WxH)")
        self._emulator, self._target = emulator, target
        self._attempt += 1
        self._chunks = 0
        self._queue = []
        self._stop_tracking()

    def _stop_tracking(self) -> None:
        if self._session is not None:
            self._perception.stop(self._session)
        self._session, self._mask = None, None

    def _tracked_mask(self, head: np.ndarray) -> np.ndarray:
        """The tracker's mask of this frame; scored against the ground truth."""
        truth = self._emulator.object_mask(self._target, "head")
        if self._session is None:
            box = mask_box(truth)
            if box is None:  # the target is out of view: nothing to start from yet
                return truth
            started = self._perception.start(head, box=box)
            self._session, self._mask = started.session_id, started.mask
        else:
            robot = self._emulator.robot_mask("head") if self._robot_masks else None
            self._mask = self._perception.step(self._session, head, robot).mask
        self._ious.append(iou(self._mask, truth))
        return self._mask

    def act(self, observation: PolicyObservation) -> np.ndarray:
        em = self._emulator
        head = em.render("head") if (self._perception is not None or not self._queue) else None
        mask = self._tracked_mask(head) if self._perception is not None else None
        if not self._queue:
            frame = Observation(state=np.asarray(observation.state, dtype=np.float64), capture_time=observation.time,
                                head=head, wrist=em.render("wrist"))
            if mask is None:
                mask = em.object_mask(self._target, "head")
            # derive_seed is 31-bit; +1 keeps it off 0, which asks for fresh noise.
            seed = derive_seed(self._seed, self._attempt, self._chunks) + 1
            chunk = self._controller.predict(frame, mask, seed=seed)
            self._chunks += 1
            self._queue = list(chunk.actions[: self.execute_steps])
        return self._queue.pop(0)

    def close(self) -> None:
        self._stop_tracking()

    def report(self) -> dict:
        if self._perception is None:
            return {}
        return {"mask_iou": round(float(np.mean(self._ious)), 4) if self._ious else None}


_CONTROLLERS: dict[tuple, ControllerAPI] = {}  # one controller per process and configuration, shared by episodes
_PERCEPTION: dict[tuple, PerceptionAPI] = {}


@dataclass(frozen=True)
class ControllerPolicyFactory:
    """`seed -> ControllerPolicy`, picklable for spawned evaluation workers (each builds its own controller).

    `controller` is "local" (the checkpoint loaded in-process) or a served controller's grpc://HOST:PORT;
    `masks` "ground-truth", "perception" or "perception+robot" (the tracker also told where the robot is seen),
    whose tracker is `perception`: "local" (the perception service's core with its default backends,
    in-process) or grpc://HOST:PORT.
    """

    controller: str = LOCAL
    checkpoint: str = ""  # local only; empty: the service's default (the shipped checkpoint)
    execute_steps: int = 0
    noise_scale: float | None = None  # local only; None: the checkpoint's
    inference_steps: int | None = None  # local only; None: the checkpoint's
    token: str = ""
    torch_threads: int = 0
    masks: str = "ground-truth"
    perception: str = LOCAL

    def __post_init__(self) -> None:
        for what, target in (("controller", self.controller), ("perception", self.perception)):
            if target != LOCAL and not target.startswith(("grpc://", "grpcs://")):
                raise InvalidArgument(f"{what} {target!r}: expected {LOCAL!r} or grpc://HOST:PORT")
        if self.masks not in MASK_SOURCES:
            raise InvalidArgument(f"masks {self.masks!r}: use one of {list(MASK_SOURCES)}")
        local_only = self.checkpoint or self.noise_scale is not None or self.inference_steps is not None
        if local_only and self.controller != LOCAL:
            raise InvalidArgument("checkpoint, noise_scale and inference_steps apply to a local controller; a "
                                  "served one has its own")

    def api(self) -> ControllerAPI:
        key = (self.controller, self.checkpoint, self.noise_scale, self.inference_steps, self.token,
               self.torch_threads)
        if key not in _CONTROLLERS:
            from . import service

            if self.controller == LOCAL:
                # Lockstep episodes call one at a time: waiting for batch companions would only add latency.
                overrides = dict(max_batch=1, max_wait_ms=0.0, torch_threads=self.torch_threads,
                                 noise_scale=self.noise_scale, inference_steps=self.inference_steps)
                if self.checkpoint:
                    overrides["checkpoint"] = Path(self.checkpoint)
                _CONTROLLERS[key] = service.build_core(service.Settings(**overrides))
            else:
                _CONTROLLERS[key] = service.client(self.controller, token=self.token or None)
        return _CONTROLLERS[key]

    def resolution(self) -> tuple[int, int]:
        """The camera size to evaluate at: the controller's (head and wrist must agree, as the emulator renders
        both at one evaluation resolution)."""
        sizes = self.api().describe().image_sizes
        if sizes["head"] != sizes["wrist"]:
            raise InvalidArgument(f"controller expects head {sizes['head']} and wrist {sizes['wrist']}; the "
                                  "evaluation renders both cameras at one resolution")
        return sizes["head"]

    def perception_api(self) -> PerceptionAPI | None:
        if self.masks == "ground-truth":
            return None
        key = (self.perception, self.token)
        if key not in _PERCEPTION:
            from services.registry import resolve

            _PERCEPTION[key] = resolve("perception", self.perception, token=self.token or None)
        return _PERCEPTION[key]

    def __call__(self, seed: int) -> ControllerPolicy:
        return ControllerPolicy(self.api(), seed=seed, execute_steps=self.execute_steps,
                                perception=self.perception_api(), robot_masks=self.masks == "perception+robot")


register_policy(POLICY_NAME, ControllerPolicyFactory())
