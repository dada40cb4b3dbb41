"""Receding-horizon execution of a controller's action chunks on a robot, at the control rate.

The robot side of DESIGN.md §2: a chunk answers one observation, and its action i is meant for
`reference_time + i * step_period_s`. The executor

- commands one setpoint per control period on its own clock, taking `execute_steps` (k) actions of each chunk;
- starts the next request in the background while `lead_steps` actions of the current window remain, so the
  next chunk is there when the current one runs out (pipelining; by default the lead follows the measured
  round-trip time of observe + predict);
- drops actions whose time has already passed (a chunk arriving after 150 ms starts at its action 3, not 0);
- holds the last setpoint when no chunk has arrived in time.

The timing rule lives in `ChunkSchedule` (pure, no threads and no I/O) and the loop in
`RecedingHorizonExecutor`, with the clock, the sleep and the background submission injectable so that the
timing can be tested deterministically. Times are seconds on the robot's clock: for a real-time robot (and the
emulator's `realtime` clock) that is the wall clock `time.time`, the default.
"""

from __future__ import annotations

import math
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .controller import ControllerAPI
from .errors import FailedPrecondition, InvalidArgument
from .robot import RobotAPI
from .types import ActionChunk, Observation

MaskSource = Callable[[Observation], np.ndarray]  # observation → target mask (tracker, ground truth, ...)
Submit = Callable[[Callable[[], ActionChunk]], Future]

# Errors that will not go away by asking again: the request or the robot is wrong, not the network.
_FATAL = (InvalidArgument, FailedPrecondition)


@dataclass(frozen=True)
class Setpoint:
    """What to command at one tick: `action` is None when holding (no chunk, or its window is used up)."""

    action: np.ndarray | None
    index: int  # the chunk's action index commanded, -1 when holding
    dropped: int  # actions skipped at this tick because their time had passed


class ChunkSchedule:
    """Which action of the newest chunk to command at a given time.

    A chunk's window is the `execute_steps` actions from the first one still on time when it is first
    consulted; an action counts as late once its time is more than half a period past. A newer chunk
    replaces the current one at the next tick, even mid-window: it answers a fresher observation.
    """

    def __init__(self, execute_steps: int) -> None:
        if execute_steps < 1:
            raise InvalidArgument(f"execute_steps {execute_steps} must be ≥ 1")
        self.execute_steps = execute_steps
        self._chunk: ActionChunk | None = None
        self._fresh = False
        self._cursor = 0  # next index to command
        self._end = 0  # window end (exclusive)

    @property
    def chunk(self) -> ActionChunk | None:
        return self._chunk

    def install(self, chunk: ActionChunk) -> None:
        if chunk.step_period_s <= 0:
            raise InvalidArgument(f"chunk {chunk.observation_id}: step_period_s {chunk.step_period_s} must be > 0")
        self._chunk, self._fresh = chunk, True

    def _due(self, now: float) -> int:
        """The index whose time is nearest `now` (the one to command at a tick at `now`)."""
        chunk = self._chunk
        return math.floor((now - chunk.reference_time) / chunk.step_period_s + 0.5)

    def next_setpoint(self, now: float) -> Setpoint:
        if self._chunk is None:
            return Setpoint(None, -1, 0)
        horizon = len(self._chunk.actions)
        due = self._due(now)
        dropped = 0
        if self._fresh:
            self._fresh = False
            self._cursor = min(max(due, 0), horizon)
            self._end = min(self._cursor + self.execute_steps, horizon)
            dropped = self._cursor
        elif due > self._cursor and self._cursor < self._end:  # this tick itself came late: skip what it missed
            skip_to = min(due, self._end)
            dropped, self._cursor = skip_to - self._cursor, skip_to
        if self._cursor >= self._end:
            return Setpoint(None, -1, dropped)
        index = self._cursor
        self._cursor += 1
        return Setpoint(np.asarray(self._chunk.actions[index]), index, dropped)

    def remaining(self) -> int:
        """Actions of the current window still to command; 0 before the first chunk."""
        if self._chunk is None:
            return 0
        if self._fresh:
            return self.execute_steps
        return max(0, self._end - self._cursor)


@dataclass
class ExecutionReport:
    ticks: int = 0
    executed: int = 0  # ticks that commanded a chunk's action
    held: int = 0  # ticks that re-commanded the last setpoint
    dropped_late: int = 0
    chunks: int = 0  # chunks received
    request_failures: int = 0
    round_trips_s: list[float] = field(default_factory=list)  # observe + predict, as the executor saw it
    commanded: list[tuple[float, int, int]] = field(default_factory=list)  # (time, chunk number, index | -1)


class RecedingHorizonExecutor:
    """Runs a robot from a controller's chunks at the control rate; see the module docstring.

    `target_mask` gives the mask to send with each observation (a perception tracker, or ground truth in the
    emulator). The caller holds the robot's control lease and passes its id.
    """

    def __init__(self, robot: RobotAPI, controller: ControllerAPI, lease_id: str, target_mask: MaskSource, *,
                 execute_steps: int = 0, lead_steps: int | None = None, seed: int | None = None,
                 max_request_failures: int = 3, clock: Callable[[], float] = time.time,
                 sleep: Callable[[float], None] = time.sleep, submit: Submit | None = None) -> None:
        description = controller.describe()
        self._robot, self._controller = robot, controller
        self._lease_id, self._target_mask, self._seed = lease_id, target_mask, seed
        self.period_s = description.step_period_s
        k = execute_steps or description.execute_steps
        if not 1 <= k <= description.horizon:
            raise InvalidArgument(f"execute_steps {k} outside 1..{description.horizon} (the chunk horizon)")
        if lead_steps is not None and not 0 <= lead_steps <= k:
            raise InvalidArgument(f"lead_steps {lead_steps} outside 0..{k} (None: follow the measured latency)")
        self.execute_steps = k
        self._lead_steps = lead_steps
        self._max_failures = max_request_failures
        self._clock, self._sleep = clock, sleep
        self._submit = submit  # None: one background thread per run
        self._stop = threading.Event()
        self._round_trip_s: float | None = None

    def lead_steps(self) -> int:
        """Actions left in the window when the next request starts: enough to cover one round trip, plus the
        tick on which its arrival is noticed."""
        if self._lead_steps is not None:
            return self._lead_steps
        if self._round_trip_s is None:
            return self.execute_steps  # nothing measured yet: ask again as soon as a chunk is in
        return min(self.execute_steps, math.ceil(self._round_trip_s / self.period_s) + 1)

    def stop(self) -> None:
        """Ends `run` at its next tick (from another thread, e.g. a grasp verifier)."""
        self._stop.set()

    def _request(self) -> ActionChunk:
        observation = self._robot.observe(include_images=True)
        return self._controller.predict(observation, self._target_mask(observation), self._seed)

    def run(self, max_ticks: int = 0, until: Callable[[], bool] | None = None) -> ExecutionReport:
        """Executes until `max_ticks` ticks (0: no limit), `until()` is true, or `stop()`."""
        if max_ticks == 0 and until is None:
            raise InvalidArgument("run: give max_ticks or until, or it never ends (stop() also ends it)")
        pool = ThreadPoolExecutor(1, thread_name_prefix="executor-request") if self._submit is None else None
        submit = self._submit or pool.submit
        report = ExecutionReport()
        schedule = ChunkSchedule(self.execute_steps)
        last = np.asarray(self._robot.observe(include_images=False).state, dtype=np.float64)
        pending: Future | None = None
        requested_at = 0.0
        failures = 0
        next_tick = self._clock()
        try:
            while not self._stop.is_set() and (max_ticks == 0 or report.ticks < max_ticks):
                if until is not None and until():
                    break
                now = self._clock()
                if pending is not None and pending.done():
                    error = pending.exception()
                    if error is None:
                        schedule.install(pending.result())
                        report.chunks += 1
                        self._round_trip_s = now - requested_at
                        report.round_trips_s.append(self._round_trip_s)
                        failures = 0
                    else:
                        report.request_failures += 1
                        failures += 1
                        if isinstance(error, _FATAL) or failures >= self._max_failures:
                            raise error
                    pending = None
                setpoint = schedule.next_setpoint(now)
                report.dropped_late += setpoint.dropped
                if setpoint.action is not None:
                    last = np.asarray(setpoint.action, dtype=np.float64)
                    report.executed += 1
                else:
                    report.held += 1
                report.commanded.append((now, report.chunks, setpoint.index))
                self._robot.execute_chunk(self._lease_id, last[None])
                report.ticks += 1
                if pending is None and (schedule.chunk is None or schedule.remaining() <= self.lead_steps()):
                    requested_at = self._clock()
                    pending = submit(self._request)
                next_tick += self.period_s
                delay = next_tick - self._clock()
                if delay < -self.period_s:  # overran by a whole period: re-anchor rather than burst to catch up
                    next_tick = self._clock()
                self._sleep(max(0.0, delay))
        finally:
            if pending is not None and not pending.done():
                pending.cancel()
            if pool is not None:
                pool.shutdown(wait=True)
            self._stop.clear()
        return report
