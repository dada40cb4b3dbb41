"""The receding-horizon executor: its timing rule on an injected clock (deterministic), then a real-time robot
served on the emulator driven by a real (tiny, randomly initialised) controller."""

from __future__ import annotations

from concurrent.futures import Future

import numpy as np
import pytest

from dexgrasp_client.controller import ControllerDescription, ImageInput
from dexgrasp_client.errors import InvalidArgument, Unavailable
from dexgrasp_client.executor import ChunkSchedule, RecedingHorizonExecutor
from dexgrasp_client.types import ActionChunk, Observation

PERIOD = 0.05
HORIZON = 64
DOF = 13


def _chunk(number: int, reference_time: float, horizon: int = HORIZON) -> ActionChunk:
    """Action i of chunk n holds the value 1000·n + i in every joint, so a commanded setpoint names its source."""
    values = 1000.0 * number + np.arange(horizon, dtype=np.float32)
    return ActionChunk(np.repeat(values[:, None], DOF, axis=1), PERIOD, f"obs-{number}", reference_time)


def _source(action: np.ndarray) -> tuple[int, int]:
    value = int(round(float(action[0])))
    return value // 1000, value % 1000


# --- ChunkSchedule: the timing rule --------------------------------------------------------------------------

def test_an_on_time_chunk_runs_its_first_k_actions_then_holds():
    schedule = ChunkSchedule(execute_steps=6)
    schedule.install(_chunk(1, reference_time=10.0))
    points = [schedule.next_setpoint(10.0 + i * PERIOD) for i in range(8)]
    assert [p.index for p in points] == [0, 1, 2, 3, 4, 5, -1, -1]
    assert all(p.dropped == 0 for p in points)
    assert points[-1].action is None and schedule.remaining() == 0


def test_actions_whose_time_has_passed_are_dropped():
    schedule = ChunkSchedule(execute_steps=6)
    schedule.install(_chunk(1, reference_time=10.0))
    first = schedule.next_setpoint(10.0 + 0.152)  # the chunk took ~150 ms: actions 0..2 are in the past
    assert (first.index, first.dropped) == (3, 3)
    rest = [schedule.next_setpoint(10.152 + i * PERIOD).index for i in range(1, 7)]
    assert rest == [4, 5, 6, 7, 8, -1]  # still k actions, counted from the first one on time


def test_a_late_tick_skips_what_it_missed_but_keeps_the_window():
    schedule = ChunkSchedule(execute_steps=6)
    schedule.install(_chunk(1, reference_time=0.0))
    assert schedule.next_setpoint(0.0).index == 0
    stalled = schedule.next_setpoint(3 * PERIOD)  # the loop stalled for two periods
    assert (stalled.index, stalled.dropped) == (3, 2)
    assert [schedule.next_setpoint(t * PERIOD).index for t in (4, 5, 6)] == [4, 5, -1]


def test_a_newer_chunk_replaces_the_current_one_mid_window():
    schedule = ChunkSchedule(execute_steps=6)
    schedule.install(_chunk(1, reference_time=0.0))
    assert schedule.next_setpoint(0.0).index == 0
    assert schedule.next_setpoint(PERIOD).index == 1
    schedule.install(_chunk(2, reference_time=PERIOD))
    point = schedule.next_setpoint(2 * PERIOD)
    assert _source(point.action) == (2, 1) and point.dropped == 1


def test_a_chunk_older_than_its_horizon_is_dropped_whole():
    schedule = ChunkSchedule(execute_steps=6)
    schedule.install(_chunk(1, reference_time=0.0, horizon=8))
    point = schedule.next_setpoint(1.0)
    assert point.action is None and point.dropped == 8


def test_invalid_execute_steps_is_refused():
    with pytest.raises(InvalidArgument, match="execute_steps 0"):
        ChunkSchedule(0)


# --- the executor loop on a simulated clock -----------------------------------------------------------------

class FakeClock:
    """Time advances only in sleep(); requests submitted through `submit` complete `latency` seconds later."""

    def __init__(self, latency: float) -> None:
        self.now = 1000.0
        self.latency = latency
        self._due: list[tuple[float, Future, object, BaseException | None]] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds
        for item in [d for d in self._due if d[0] <= self.now + 1e-9]:
            self._due.remove(item)
            _, future, result, error = item
            future.set_exception(error) if error is not None else future.set_result(result)

    def submit(self, fn) -> Future:
        future: Future = Future()
        try:  # observe + predict happen at request time; only their answer is delayed
            self._due.append((self.now + self.latency, future, fn(), None))
        except Exception as exc:  # noqa: BLE001 - delivered through the future, as a thread pool would
            self._due.append((self.now + self.latency, future, None, exc))
        return future


class FakeRobot:
    def __init__(self, clock: FakeClock) -> None:
        self.clock = clock
        self.commands: list[tuple[float, np.ndarray]] = []

    def observe(self, include_images: bool = True) -> Observation:
        image = np.zeros((4, 4, 3), np.uint8) if include_images else None
        return Observation(state=np.full(DOF, -1.0), capture_time=self.clock(), head=image, wrist=image)

    def execute_chunk(self, lease_id, actions, max_steps=0, return_observation=False):
        assert lease_id == "lease" and actions.shape == (1, DOF)
        self.commands.append((self.clock(), actions[0].copy()))


class FakeController:
    def __init__(self, failures: list[BaseException] | None = None) -> None:
        self.requests = 0
        self.failures = list(failures or [])
        self.reference_times: dict[int, float] = {}

    def describe(self) -> ControllerDescription:
        return ControllerDescription("fake", "test", HORIZON, DOF, DOF, 1 / PERIOD, 6, 16,
                                     [ImageInput("head", 4, 4), ImageInput("wrist", 4, 4)], 4, 4)

    def predict(self, observation, mask, seed=None) -> ActionChunk:
        assert mask.shape == (4, 4)
        if self.failures:
            raise self.failures.pop(0)
        self.requests += 1
        self.reference_times[self.requests] = observation.capture_time
        return _chunk(self.requests, observation.capture_time)


def _executor(latency: float, controller: FakeController | None = None, **kwargs):
    clock = FakeClock(latency)
    robot = FakeRobot(clock)
    executor = RecedingHorizonExecutor(robot, controller or FakeController(), "lease",
                                       lambda obs: np.zeros((4, 4), bool), clock=clock, sleep=clock.sleep,
                                       submit=clock.submit, **kwargs)
    return executor, robot, clock


def test_commands_one_setpoint_per_control_period():
    executor, robot, _ = _executor(latency=0.01)
    executor.run(max_ticks=40)
    times = np.array([t for t, _ in robot.commands])
    np.testing.assert_allclose(np.diff(times), PERIOD)


def test_pipelined_requests_keep_the_robot_moving_despite_latency():
    controller = FakeController()
    executor, robot, _ = _executor(latency=0.12, controller=controller)  # 2.4 control periods per round trip
    report = executor.run(max_ticks=200)
    assert all(index >= 0 for _, _, index in report.commanded[20:]), "once warm, no tick should hold"
    assert executor.lead_steps() == 4  # ceil(0.15 s seen / 0.05 s) + 1
    # 0.12 s of latency: actions 0..2 of every chunk are in the past when it arrives.
    assert all(_source(action)[1] >= 3 for _, action in robot.commands[20:])
    assert report.dropped_late >= 3 * report.chunks


def test_each_action_is_commanded_at_its_own_time():
    controller = FakeController()
    executor, robot, _ = _executor(latency=0.12, controller=controller)
    executor.run(max_ticks=100)
    chunk_actions = [(t, a) for t, a in robot.commands if a[0] >= 0]  # not the initial hold at the state (-1)
    assert len(chunk_actions) > 80
    for t, action in chunk_actions:
        number, index = _source(action)
        due = controller.reference_times[number] + index * PERIOD
        assert abs(due - t) <= PERIOD / 2 + 1e-9


def test_without_lead_the_last_setpoint_is_held_until_the_next_chunk():
    executor, robot, _ = _executor(latency=0.12, lead_steps=0)
    report = executor.run(max_ticks=120)
    assert report.held > 2 * (report.chunks - 1)
    # A held tick re-commands exactly the previous setpoint.
    held = [(a, prev) for (_, _, i), (_, a), (_, prev) in zip(report.commanded[1:], robot.commands[1:],
                                                             robot.commands) if i == -1]
    assert held
    for action, previous in held:
        np.testing.assert_array_equal(action, previous)


def test_before_the_first_chunk_the_robot_holds_its_measured_state():
    executor, robot, _ = _executor(latency=0.3)
    executor.run(max_ticks=3)
    assert all(np.all(action == -1.0) for _, action in robot.commands)


def test_transient_controller_failures_are_retried_and_fatal_ones_raise():
    executor, _, _ = _executor(0.01, FakeController([Unavailable("controller restarting")]))
    report = executor.run(max_ticks=30)
    assert report.request_failures == 1 and report.chunks > 1
    executor, _, _ = _executor(0.01, FakeController([Unavailable("down")] * 3))
    with pytest.raises(Unavailable, match="down"):
        executor.run(max_ticks=30)
    executor, _, _ = _executor(0.01, FakeController([InvalidArgument("target_mask: expected 4×4")]))
    with pytest.raises(InvalidArgument, match="target_mask"):
        executor.run(max_ticks=30)


def test_run_needs_an_end_condition_and_valid_steps():
    executor, _, _ = _executor(0.01)
    with pytest.raises(InvalidArgument, match="never ends"):
        executor.run()
    with pytest.raises(InvalidArgument, match="execute_steps 65"):
        _executor(0.01, execute_steps=65)
    with pytest.raises(InvalidArgument, match="lead_steps 7"):
        _executor(0.01, lead_steps=7)


# --- a real-time robot served on the emulator, driven by a real controller over gRPC ---------------------------

def test_executor_drives_a_realtime_emulated_robot_from_a_served_controller(tmp_path):
    import time as wall

    from dexgrasp_client.controller import ControllerClient
    from dexgrasp_client.robot import RobotClient
    from services.common.process import RunningService
    from services.controller import service as controller_service
    from services.controller.random_init import TINY_OVERRIDES, save_random_checkpoint
    from services.robot import service as robot_service
    from sim_robot.spec import ROBOT

    size = (160, 120)
    checkpoint = save_random_checkpoint(tmp_path / "tiny", camera_sizes={"head": size, "wrist": size},
                                        **TINY_OVERRIDES)
    controller_settings = controller_service.Settings(grpc_port=0, http_port=0, checkpoint=checkpoint,
                                                      torch_threads=1)
    robot_settings = robot_service.Settings(grpc_port=0, http_port=0, clock="realtime", scene_split="single-seen",
                                            scene_seed=3, head_width=size[0], head_height=size[1],
                                            wrist_width=size[0], wrist_height=size[1])
    served_controller = RunningService(controller_settings, controller_service.build(controller_settings))
    served_robot = RunningService(robot_settings, robot_service.build(robot_settings))
    robot = RobotClient(served_robot.grpc_target)
    controller = ControllerClient(served_controller.grpc_target)
    try:
        target = robot.ground_truth().target

        def target_mask(observation):
            return robot.ground_truth(include_masks=True).object(target).head_mask

        lease = robot.acquire_control("executor-test", watchdog_s=1.0)
        before = robot.observe(include_images=False).state
        executor = RecedingHorizonExecutor(robot, controller, lease.lease_id, target_mask, seed=5)
        ticks = 40
        start = wall.monotonic()
        report = executor.run(max_ticks=ticks)
        elapsed = wall.monotonic() - start
        after = robot.observe(include_images=False).state
        robot.release_control(lease.lease_id)
    finally:
        robot.close()
        controller.close()
        served_robot.stop()
        served_controller.stop()
    assert report.ticks == ticks and report.executed + report.held == ticks
    assert report.chunks >= 2 and report.executed > 0 and report.request_failures == 0
    assert all(rt > 0 for rt in report.round_trips_s)
    assert elapsed >= (ticks - 1) * ROBOT.control_period * 0.95, "setpoints must go out at the control rate"
    assert np.abs(after - before).max() > 1e-3, "the robot should have followed the chunks' setpoints"
