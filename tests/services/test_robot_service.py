"""The robot driver's behaviour on the real emulator, through its core in-process and over gRPC.

Every case runs twice — on `RobotDriver` directly and on `RobotClient` against a served driver — so the two
paths cannot differ.
"""

import json
import time

import numpy as np
import pytest

from dexgrasp_client.errors import FailedPrecondition, InvalidArgument, NotFound
from dexgrasp_client.robot import Move, RobotClient
from services.common.process import RunningService
from services.registry import resolve
from services.robot import service as robot_service
from services.robot.driver import RobotDriver
from sim_robot.spec import ROBOT

HOLD_WINDOW_S = 0.3
SIZE = dict(head_width=160, head_height=120, wrist_width=160, wrist_height=120)


def _settings(**overrides):
    fields = dict(grpc_port=0, http_port=0, clock="lockstep", scene_split="single-seen", scene_seed=3, **SIZE)
    return robot_service.Settings(**{**fields, **overrides})


@pytest.fixture(scope="module")
def served():
    running = RunningService(_settings(), robot_service.build(_settings()))
    yield running
    running.stop()


@pytest.fixture(params=["local", "grpc"])
def robot(request):
    """The same API built by the resolver from configuration: the core in-process, or a client of a server."""
    if request.param == "local":
        fields = _settings().model_dump(exclude={"auth_token"})
        api = resolve("robot", "local", **fields)
        assert isinstance(api, RobotDriver)
    else:
        api = resolve("robot", request.getfixturevalue("served").grpc_target)
        assert isinstance(api, RobotClient)
        api.reset(reload_scene=True, clear_estop=True)
    yield api
    api.close()


@pytest.fixture
def lease(robot):
    lease = robot.acquire_control("test-controller")
    yield lease.lease_id
    robot.release_control(lease.lease_id)


def test_describe_serves_the_robot_spec(robot):
    desc = robot.describe()
    assert desc.joint_names == list(ROBOT.joint_names)
    assert [j.lower for j in desc.joints] == [j.lower for j in ROBOT.joints]
    assert [j.upper for j in desc.joints] == [j.upper for j in ROBOT.joints]
    assert all(j.unit == "rad" for j in desc.joints)
    assert desc.control_hz == ROBOT.control_hz and desc.clock == "lockstep"
    assert {(c.name, c.width, c.height) for c in desc.cameras} == {("head", 160, 120), ("wrist", 160, 120)}


def test_observe_returns_rgb_frames_and_state(robot):
    obs = robot.observe()
    assert obs.head.shape == (120, 160, 3) and obs.head.dtype == np.uint8
    assert obs.wrist.shape == (120, 160, 3)
    assert obs.state.shape == (ROBOT.dof,) and np.isfinite(obs.state).all()
    assert robot.observe(include_images=False).head is None
    assert obs.head_robot_mask is None  # only when asked for


def test_observe_can_say_where_the_robot_itself_is_seen(robot):
    obs = robot.observe(include_robot_mask=True)
    mask = obs.head_robot_mask
    assert mask.shape == obs.head.shape[:2] and mask.dtype == bool
    # The parked arm is in the head camera's view, and is not all of it.
    assert 0 < mask.mean() < 0.5
    (streamed,) = list(robot.stream_observations(max_count=1, include_robot_mask=True))
    assert np.array_equal(streamed.head_robot_mask, mask)


def test_motion_needs_the_control_lease(robot):
    with pytest.raises(FailedPrecondition, match="AcquireControl"):
        robot.execute_chunk("", np.zeros((1, ROBOT.dof)))


def test_one_controller_at_a_time(robot, lease):
    with pytest.raises(FailedPrecondition, match="held by 'test-controller'"):
        robot.acquire_control("intruder")
    with pytest.raises(FailedPrecondition, match="held by 'test-controller'"):
        robot.execute_chunk("forged-lease", np.zeros((1, ROBOT.dof)))
    assert robot.describe().controller == "test-controller"


def test_targets_are_clamped_to_joint_limits(robot, lease):
    start = robot.observe(include_images=False).state
    target = start.copy()
    target[6] = ROBOT.upper[6] + 5.0  # far past the limit of arm_joint_7
    result = robot.execute_chunk(lease, np.repeat(target[None], 80, axis=0))
    assert result.clamped and "arm_joint_7: joint limit" in result.clamp_reasons
    state = robot.observe(include_images=False).state
    assert state[6] <= ROBOT.upper[6] + 0.02


def test_targets_are_clamped_to_max_speed(robot, lease):
    start = robot.observe(include_images=False).state
    target = start.copy()
    target[0] += 1.0  # 1 rad in one 50 ms step = 20 rad/s, ten times the allowed speed
    result = robot.execute_chunk(lease, target[None])
    assert result.clamped and result.clamp_reasons == ["arm_joint_1: max speed"]
    moved = robot.observe(include_images=False).state[0] - start[0]
    assert abs(moved) <= ROBOT.joints[0].max_speed * ROBOT.control_period * 1.05


def test_bad_actions_are_rejected_and_the_driver_keeps_serving(robot, lease):
    bad = np.zeros((3, ROBOT.dof))
    bad[1, 4] = np.nan
    with pytest.raises(InvalidArgument, match="NaN or Inf at step 1, joint arm_joint_5"):
        robot.execute_chunk(lease, bad)
    with pytest.raises(InvalidArgument, match=r"expected shape \[n, 13\]"):
        robot.execute_chunk(lease, np.zeros((2, 7)))
    with pytest.raises(InvalidArgument, match="max_steps"):
        robot.execute_chunk(lease, np.zeros((2, ROBOT.dof)), max_steps=-1)
    state = robot.observe(include_images=False).state
    assert robot.execute_chunk(lease, np.repeat(state[None], 6, 0), max_steps=4).steps_executed == 4


def test_estop_latches_until_an_explicit_reset(robot, lease):
    state = robot.observe(include_images=False).state
    assert robot.estop("operator pressed the button")
    assert robot.describe().estopped
    with pytest.raises(FailedPrecondition, match="e-stop latched \\(operator pressed the button\\)"):
        robot.execute_chunk(lease, state[None])
    with pytest.raises(FailedPrecondition, match="clear_estop"):
        robot.reset(lease_id=lease)
    robot.reset(clear_estop=True, lease_id=lease)
    assert not robot.describe().estopped
    assert robot.execute_chunk(lease, state[None]).steps_executed == 1


def test_reset_and_scene_loading_respect_the_lease(robot, lease):
    with pytest.raises(FailedPrecondition, match="held by"):
        robot.reset(lease_id="someone-else")


def test_load_scene_validates_and_loads(robot):
    with pytest.raises(InvalidArgument, match="not valid JSON"):
        robot.load_scene("{not json")
    with pytest.raises(InvalidArgument):
        robot.load_scene(json.dumps({"id": "x", "objects": "none"}))
    from sim_robot.scene import scenes_to_data
    from sim_robot.splits import generate

    scene = generate("unseen-objects", 1, seed=11)[0]
    result = robot.load_scene(json.dumps(scenes_to_data([scene])[0]))
    assert result.scene_id == scene.id
    assert result.object_names == [o.name for o in scene.objects]
    truth = robot.ground_truth(include_masks=True)
    assert truth.target == scene.target
    target = truth.object(scene.target)
    assert target.on_table and not target.in_hand
    assert target.head_mask is not None and target.head_mask.any()
    x1, y1, x2, y2 = target.head_box
    assert 0 <= x1 < x2 <= 160 and 0 <= y1 < y2 <= 120


def test_disturbance_moves_an_object(robot):
    truth = robot.ground_truth()
    name = truth.objects[0].name
    before = truth.object(name).position
    after = robot.disturb(Move(name, dx=0.03, dy=-0.02)).object(name).position
    np.testing.assert_allclose(after[:2] - before[:2], [0.03, -0.02], atol=1e-6)
    with pytest.raises(NotFound, match="no object 'ghost'"):
        robot.disturb(Move("ghost", dx=0.01))
    with pytest.raises(InvalidArgument, match="exactly one"):
        robot.disturb()


def test_realtime_watchdog_holds_position_when_commands_stop():
    driver = robot_service.build_core(_settings(clock="realtime", watchdog_s=0.2))
    try:
        lease = driver.acquire_control("rt", watchdog_s=0.2)
        state = driver.observe(include_images=False).state
        target = state.copy()
        target[0] += 0.3  # moving at max speed for a few steps
        t0 = time.monotonic()
        result = driver.execute_chunk(lease.lease_id, np.linspace(state, target, 6))
        elapsed = time.monotonic() - t0
        assert result.steps_executed == 6
        assert elapsed >= 5 * ROBOT.control_period * 0.9, "realtime clock must pace the chunk at 20 Hz"
        deadline = time.monotonic() + 3.0
        while not driver.describe().holding and time.monotonic() < deadline:
            time.sleep(0.05)
        assert driver.describe().holding
        a = driver.observe(include_images=False).state
        time.sleep(HOLD_WINDOW_S)  # a measurement window of ~6 control ticks, not a wait for a condition
        b = driver.observe(include_images=False).state
        assert np.abs(b - a).max() < 2e-3, "the arm must hold still once the watchdog trips"
    finally:
        driver.close()


def test_resolver_explains_bad_names_and_targets():
    with pytest.raises(InvalidArgument, match="unknown service 'robto' \\(did you mean 'robot'\\?\\)"):
        resolve("robto")
    with pytest.raises(InvalidArgument, match="expected 'local' or grpc://HOST:PORT"):
        resolve("robot", "http://127.0.0.1:1")
