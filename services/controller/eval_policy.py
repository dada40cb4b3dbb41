"""The diffusion controller as a grasp-evaluation policy (`sim_robot.evaluation`), in-process or remote.

Evaluation glue: it joins the emulator to the controller through `ControllerAPI` only, so the same episodes
run against the local core or a served controller (`grpc://...`) — the controller alone, like the paper's
controller row: the target mask is the emulator's ground truth, not a tracker's.

Receding horizon in lockstep: the evaluator steps the simulation once per `act`, so no time passes while the
controller thinks and no action is late; a chunk's first `execute_steps` actions are executed, then the next
observation is sent. Frames are rendered here, once per chunk, rather than declared in `observes` (which
renders them at every control step, k times more often than the controller reads them).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dexgrasp_client.controller import ControllerAPI
from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.types import Observation
from sim_robot.evaluation import Policy, PolicyObservation, register_policy
from sim_robot.recorder import derive_seed

POLICY_NAME = "controller"
LOCAL = "local"


class ControllerPolicy(Policy):
    """One episode's policy over a shared controller; chunk seeds derive from the episode seed (reproducible)."""

    observes = frozenset()

    def __init__(self, controller: ControllerAPI, *, seed: int = 0, execute_steps: int = 0) -> None:
        self._controller = controller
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

    def act(self, observation: PolicyObservation) -> np.ndarray:
        if not self._queue:
            em = self._emulator
            frame = Observation(state=np.asarray(observation.state, dtype=np.float64), capture_time=observation.time,
                                head=em.render("head"), wrist=em.render("wrist"))
            mask = em.object_mask(self._target, "head")
            # derive_seed is 31-bit; +1 keeps it off 0, which asks for fresh noise.
            seed = derive_seed(self._seed, self._attempt, self._chunks) + 1
            chunk = self._controller.predict(frame, mask, seed=seed)
            self._chunks += 1
            self._queue = list(chunk.actions[: self.execute_steps])
        return self._queue.pop(0)


_CONTROLLERS: dict[tuple, ControllerAPI] = {}  # one controller per process and configuration, shared by episodes


@dataclass(frozen=True)
class ControllerPolicyFactory:
    """`seed -> ControllerPolicy`, picklable for spawned evaluation workers (each builds its own controller).

    `controller` is "local" (the checkpoint loaded in-process) or a served controller's grpc://HOST:PORT.
    """

    controller: str = LOCAL
    checkpoint: str = ""  # local only; empty: the service's default (the shipped checkpoint)
    execute_steps: int = 0
    token: str = ""
    torch_threads: int = 0

    def __post_init__(self) -> None:
        if self.controller != LOCAL and not self.controller.startswith(("grpc://", "grpcs://")):
            raise InvalidArgument(f"controller {self.controller!r}: expected {LOCAL!r} or grpc://HOST:PORT")
        if self.checkpoint and self.controller != LOCAL:
            raise InvalidArgument("checkpoint applies to a local controller; a served one has its own")

    def api(self) -> ControllerAPI:
        key = (self.controller, self.checkpoint, self.token, self.torch_threads)
        if key not in _CONTROLLERS:
            from . import service

            if self.controller == LOCAL:
                # Lockstep episodes call one at a time: waiting for batch companions would only add latency.
                overrides = dict(max_batch=1, max_wait_ms=0.0, torch_threads=self.torch_threads)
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

    def __call__(self, seed: int) -> ControllerPolicy:
        return ControllerPolicy(self.api(), seed=seed, execute_steps=self.execute_steps)


register_policy(POLICY_NAME, ControllerPolicyFactory())
