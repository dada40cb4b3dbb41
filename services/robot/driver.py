"""The robot driver's core: safety and pacing over a backend, with a plain Python API.

Safety the way a real driver needs it:
- every target is clamped to the joint limits and to the maximum joint speed (relative to the previous
  target), and the reply says which joints were clamped;
- NaN/Inf or wrongly shaped actions are refused before anything moves;
- one controlling client at a time (a lease); a second one is told who holds it;
- an e-stop latches until an explicit reset that clears it;
- in real time, a watchdog holds the measured position when commands stop arriving.

Two clocks: `realtime` steps the backend at the control rate on a background thread (the world keeps going,
as on hardware); `lockstep` steps only when asked, as fast as the CPU allows (evaluation, data collection).
"""

from __future__ import annotations

import collections
import logging
import threading
import time
import uuid
from dataclasses import dataclass, replace
from typing import Iterator

import numpy as np

from dexgrasp_client.errors import FailedPrecondition, InvalidArgument
from dexgrasp_client.robot import (ControlLease, ExecuteResult, GroundTruth, LoadSceneResult, Move,
                                   RobotDescription)
from dexgrasp_client.types import Observation

from .backend import RobotBackend

log = logging.getLogger("dexgrasp.robot")

CLOCKS = ("realtime", "lockstep")
MAX_CHUNK_STEPS = 10_000


@dataclass
class _Lease:
    lease_id: str
    client_name: str
    watchdog_s: float
    last_activity: float


class RobotDriver:
    def __init__(self, backend: RobotBackend, *, clock: str = "realtime", watchdog_s: float = 0.5,
                 lease_timeout_s: float = 30.0) -> None:
        if clock not in CLOCKS:
            raise InvalidArgument(f"clock {clock!r}: expected one of {CLOCKS}")
        self._backend = backend
        self._clock = clock
        self._default_watchdog_s = watchdog_s
        self._lease_timeout_s = lease_timeout_s
        self._desc = backend.describe()
        self._names = self._desc.joint_names
        self._lower = np.array([j.lower for j in self._desc.joints])
        self._upper = np.array([j.upper for j in self._desc.joints])
        self._period = 1.0 / self._desc.control_hz
        self._max_step = np.array([j.max_speed for j in self._desc.joints]) * self._period
        self._lock = threading.RLock()  # guards the backend (MuJoCo is not thread-safe) and all state below
        self._ticked = threading.Condition(self._lock)
        self._target = backend.state()
        self._queue: collections.deque[np.ndarray] = collections.deque()
        self._generation = 0  # bumped whenever the queue is replaced, so a superseded call returns
        self._executed = 0  # steps taken from the queue, ever
        self._last_command = time.monotonic()
        self._holding = False
        self._estop: str | None = None
        self._lease: _Lease | None = None
        self._closed = threading.Event()
        self._ticker: threading.Thread | None = None
        if clock == "realtime":
            self._ticker = threading.Thread(target=self._run_clock, name="robot-clock", daemon=True)
            self._ticker.start()

    # --- queries -----------------------------------------------------------------------------------------

    def describe(self) -> RobotDescription:
        with self._lock:
            lease = self._live_lease()
            return replace(self._backend.describe(), clock=self._clock, estopped=self._estop is not None,
                           estop_reason=self._estop or "", controller=lease.client_name if lease else "",
                           holding=self._holding)

    def observe(self, include_images: bool = True, include_robot_mask: bool = False) -> Observation:
        with self._lock:
            obs = self._backend.observe(include_images, include_robot_mask)
        if self._clock == "realtime":
            obs.capture_time = time.time()
        return obs

    def stream_observations(self, rate_hz: float = 0.0, include_images: bool = True,
                            max_count: int = 0, include_robot_mask: bool = False) -> Iterator[Observation]:
        if rate_hz < 0 or rate_hz > 1000:
            raise InvalidArgument(f"rate_hz {rate_hz} outside 0..1000 (0 means the control rate)")
        period = 1.0 / rate_hz if rate_hz else self._period
        count, next_t = 0, time.monotonic()
        while not self._closed.is_set() and (max_count == 0 or count < max_count):
            yield self.observe(include_images, include_robot_mask)
            count += 1
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))

    def ground_truth(self, include_masks: bool = False) -> GroundTruth:
        with self._lock:
            return self._backend.ground_truth(include_masks)

    # --- control lease -----------------------------------------------------------------------------------

    def acquire_control(self, client_name: str, watchdog_s: float = 0.0) -> ControlLease:
        if not client_name:
            raise InvalidArgument("client_name: required, so that others can see who holds control")
        if watchdog_s < 0 or watchdog_s > 60:
            raise InvalidArgument(f"watchdog_s {watchdog_s} outside 0..60 (0: the driver default)")
        with self._lock:
            holder = self._live_lease()
            if holder is not None:
                idle = time.monotonic() - holder.last_activity
                raise FailedPrecondition(f"control is held by {holder.client_name!r} (last command {idle:.1f}s ago; "
                                         f"released on ReleaseControl or after {self._lease_timeout_s:g}s idle)")
            self._lease = _Lease(uuid.uuid4().hex, client_name, watchdog_s or self._default_watchdog_s,
                                 time.monotonic())
            log.info(f"control acquired by {client_name!r}")
            return ControlLease(self._lease.lease_id, client_name, self._lease.watchdog_s)

    def release_control(self, lease_id: str) -> None:
        with self._lock:
            if self._lease is not None and self._lease.lease_id == lease_id:
                log.info(f"control released by {self._lease.client_name!r}")
                self._lease = None

    def _live_lease(self) -> _Lease | None:
        if self._lease is not None and time.monotonic() - self._lease.last_activity > self._lease_timeout_s:
            log.warning(f"lease of {self._lease.client_name!r} expired after {self._lease_timeout_s:g}s idle")
            self._lease = None
        return self._lease

    def _check_lease(self, lease_id: str, *, required: bool) -> None:
        lease = self._live_lease()
        if lease is None:
            if required:
                raise FailedPrecondition("no control lease: call AcquireControl first")
            return
        if lease.lease_id != lease_id:
            raise FailedPrecondition(f"control is held by {lease.client_name!r}; this call's lease is not valid")
        lease.last_activity = time.monotonic()

    def _check_estop(self) -> None:
        if self._estop is not None:
            raise FailedPrecondition(f"e-stop latched ({self._estop}); call Reset with clear_estop=true")

    # --- motion ------------------------------------------------------------------------------------------

    def clamp(self, actions: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """Targets clamped to limits and per-step speed from `start`; names what was clamped."""
        out = np.empty_like(actions)
        prev = start
        limited, fast = np.zeros(len(self._names), bool), np.zeros(len(self._names), bool)
        for i, target in enumerate(actions):
            bounded = np.clip(target, self._lower, self._upper)
            limited |= bounded != target
            step = np.clip(bounded - prev, -self._max_step, self._max_step)
            fast |= step != bounded - prev
            prev = out[i] = prev + step
        reasons = [f"{n}: joint limit" for n in np.array(self._names)[limited]]
        reasons += [f"{n}: max speed" for n in np.array(self._names)[fast]]
        return out, reasons

    def _validate(self, actions: np.ndarray) -> np.ndarray:
        actions = np.asarray(actions, dtype=np.float64)
        if actions.ndim == 1:
            actions = actions[None]
        dof = len(self._names)
        if actions.ndim != 2 or actions.shape[1] != dof or not 1 <= actions.shape[0] <= MAX_CHUNK_STEPS:
            raise InvalidArgument(f"actions: expected shape [n, {dof}] with 1 ≤ n ≤ {MAX_CHUNK_STEPS}, "
                                  f"got {list(actions.shape)}")
        bad = ~np.isfinite(actions)
        if bad.any():
            step, joint = np.argwhere(bad)[0]
            raise InvalidArgument(f"actions: NaN or Inf at step {step}, joint {self._names[joint]}")
        return actions

    def execute_chunk(self, lease_id: str, actions: np.ndarray, max_steps: int = 0,
                      return_observation: bool = False) -> ExecuteResult:
        actions = self._validate(actions)
        if max_steps < 0:
            raise InvalidArgument(f"max_steps {max_steps} must be ≥ 0 (0: all)")
        if max_steps:
            actions = actions[:max_steps]
        with self._lock:
            self._check_lease(lease_id, required=True)
            self._check_estop()
            targets, reasons = self.clamp(actions, self._target)
            steps = self._run(targets)
            obs = self._backend.observe(True) if return_observation else None
            return ExecuteResult(steps, bool(reasons), reasons, self._backend.time(), obs)

    def _run(self, targets: np.ndarray) -> int:
        """Executes targets at the clock's pace (lock held); returns how many ran before being superseded."""
        self._last_command = time.monotonic()
        self._holding = False
        if self._clock == "lockstep":
            for target in targets:
                self._backend.step(target)
                self._target = target
            return len(targets)
        self._generation += 1
        generation, start = self._generation, self._executed
        self._queue.clear()
        self._queue.extend(targets)
        while self._queue and self._generation == generation and not self._closed.is_set():
            self._ticked.wait(timeout=1.0)
        return min(self._executed - start, len(targets))

    def _run_clock(self) -> None:
        next_t = time.monotonic()
        while not self._closed.is_set():
            with self._lock:
                lease = self._lease
                watchdog = lease.watchdog_s if lease else self._default_watchdog_s
                if self._queue:
                    self._target = self._queue.popleft()
                    self._executed += 1
                    self._last_command = time.monotonic()
                elif not self._holding and time.monotonic() - self._last_command > watchdog:
                    # Commands stopped: hold where the robot is rather than where it was last told to go.
                    self._target = np.clip(self._backend.state(), self._lower, self._upper)
                    self._holding = True
                self._backend.step(self._target)
                self._ticked.notify_all()
            next_t += self._period
            delay = next_t - time.monotonic()
            if delay < -self._period:  # overran (slow CPU): re-anchor instead of bursting to catch up
                next_t = time.monotonic()
            time.sleep(max(0.0, delay))

    def place(self, lease_id: str) -> Observation:
        with self._lock:
            self._check_lease(lease_id, required=True)
            self._check_estop()
            targets = np.array(list(self._backend.place_motion()))
            clamped, _ = self.clamp(targets, self._target)
            self._run(clamped)
            return self._backend.observe(True)

    def estop(self, reason: str = "") -> bool:
        with self._lock:
            self._estop = reason or "e-stop requested"
            self._queue.clear()
            self._generation += 1
            self._target = np.clip(self._backend.state(), self._lower, self._upper)
            log.warning(f"E-STOP latched: {self._estop}")
            return True

    def reset(self, seed: int = 0, clear_estop: bool = False, reload_scene: bool = False,
              lease_id: str = "") -> Observation:
        with self._lock:
            self._check_lease(lease_id, required=False)
            if clear_estop:
                if self._estop is not None:
                    log.info(f"e-stop cleared (was: {self._estop})")
                self._estop = None
            self._check_estop()
            self._reset_backend(seed, reload_scene)
            return self._backend.observe(True)

    def _reset_backend(self, seed: int, reload_scene: bool) -> None:
        self._queue.clear()
        self._generation += 1
        self._backend.reset(seed, reload_scene)
        self._target = self._backend.state()
        self._last_command = time.monotonic()
        self._holding = False

    def load_scene(self, scene_json: str, seed: int = 0, lease_id: str = "") -> LoadSceneResult:
        with self._lock:
            self._check_lease(lease_id, required=False)
            self._check_estop()
            scene_id, names = self._backend.load_scene(scene_json, seed)
            self._reset_backend(seed, reload_scene=True)
            return LoadSceneResult(scene_id, names, self._backend.observe(True))

    def disturb(self, move: Move | None = None, drop_from_hand: bool = False) -> GroundTruth:
        if (move is None) == (not drop_from_hand):
            raise InvalidArgument("disturb: give exactly one of move or drop_from_hand")
        with self._lock:
            if move is not None:
                if not all(np.isfinite([move.dx, move.dy, move.dyaw])):
                    raise InvalidArgument("move: dx, dy and dyaw must be finite")
                self._backend.move_object(move)
            else:
                self._backend.drop_from_hand()
            return self._backend.ground_truth(False)

    def close(self) -> None:
        self._closed.set()
        if self._ticker is not None:
            self._ticker.join(timeout=2.0)
        with self._lock:
            self._backend.close()
