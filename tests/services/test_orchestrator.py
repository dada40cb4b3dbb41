"""The orchestrator's loop, queue, store and adapters: scripted planner, perception and controller beside the
real emulated robot (lockstep), so each decision the loop makes is forced and checked."""

from __future__ import annotations

import dataclasses
import json
import shutil
import socket
import subprocess
import time

import httpx
import numpy as np
import pytest

from dexgrasp_client.errors import FailedPrecondition, InvalidArgument, NotFound
from dexgrasp_client.orchestrator import OrchestratorClient, Task, TaskEvent, TaskStatus
from services.common.process import RunningService, ServiceParts
from services.orchestrator import service as orchestrator_service
from services.orchestrator.core import Orchestrator
from services.orchestrator.grpc_service import SERVICE_NAMES, add_to_server
from services.orchestrator.http_api import add_routes
from services.orchestrator.loop import LoopSettings, Services
from services.orchestrator.store import MemoryTaskStore, RedisTaskStore
from services.registry import resolve

from orchestrator_fakes import BOX, BoxPerception, ClosingController, ScriptedPlanner  # tests/services is on sys.path

ROBOT_SIZE = dict(head_width=64, head_height=48, wrist_width=64, wrist_height=48)
# The scripted planner's verdicts decide (the emulated hand closes on nothing): the hand's own joints are left
# out here and tested with FEEL.
FAST = LoopSettings(max_steps_per_attempt=40, lift_steps=3, retry_backoff_s=0.01, held_shortfall=0.0)
FEEL = dataclasses.replace(FAST, held_shortfall=LoopSettings.held_shortfall, lift_steps=LoopSettings.lift_steps)


@pytest.fixture(scope="module")
def robot():
    api = resolve("robot", "local", grpc_port=0, http_port=0, clock="lockstep", scene_split="single-seen",
                  scene_seed=3, **ROBOT_SIZE)
    yield api
    api.close()


def _orchestrator(robot, planner=None, controller=None, store=None, loop=FAST, perception=None, **options):
    robot.reset(reload_scene=True, clear_estop=True)
    services = Services(planner or ScriptedPlanner(), perception or BoxPerception(),
                        controller or ClosingController(robot.describe().joints), robot)
    return Orchestrator(services, store or MemoryTaskStore(), loop, **options)


def _run(orch: Orchestrator, prompt: str = "grasp the red cube", **request) -> tuple[Task, list[TaskEvent]]:
    task = orch.submit(prompt, **request)
    events = list(orch.events(task.task_id, poll_s=0.05))
    return orch.get(task.task_id), events


def test_a_task_runs_the_papers_loop_and_succeeds(robot):
    orch = _orchestrator(robot)
    try:
        task, events = _run(orch)
    finally:
        orch.close()
    assert task.status == TaskStatus.SUCCEEDED and task.error == ""
    assert (task.grasps_succeeded, task.attempts) == (1, 1)
    assert [e.kind for e in events] == ["status", "status", "completion", "proposal", "grounding", "segmentation",
                                        "verification", "place", "attempt", "completion", "status"]
    assert [e.sequence for e in events] == list(range(1, len(events) + 1))
    assert [e.status for e in events if e.kind == "status"] == [TaskStatus.PENDING, TaskStatus.RUNNING,
                                                                TaskStatus.SUCCEEDED]
    grounding = next(e for e in events if e.kind == "grounding")
    np.testing.assert_allclose(grounding.box, BOX)
    assert next(e for e in events if e.kind == "segmentation").mask.shape == (48, 64)
    # The controller gets its own image and mask sizes (the robot renders 64×48) and a fresh seed per chunk.
    controller, perception = orch.services.controller, orch.services.perception
    assert {s[:3] for s in controller.seen} == {((24, 32, 3), (24, 32, 3), (24, 32))}
    assert len({s[3] for s in controller.seen}) == len(controller.seen)
    # The tracker is stepped on every control step and told where the robot is.
    assert perception.robot_masks and all(m is not None and m.shape == (48, 64) for m in perception.robot_masks)
    assert perception.stopped == ["s1"]
    lease = robot.acquire_control("after-the-task")  # the orchestrator let go of the robot
    robot.release_control(lease.lease_id)


def test_an_unverified_grasp_is_verified_again_while_the_hand_stays_closed(robot):
    orch = _orchestrator(robot, ScriptedPlanner(verdicts=[False, True]))
    try:
        task, events = _run(orch)
    finally:
        orch.close()
    assert task.status == TaskStatus.SUCCEEDED and task.attempts == 1
    checks = [e.payload["step"] for e in events if e.kind == "verification"]
    assert len(checks) == 2 and checks[1] - checks[0] == FAST.lift_steps


class _FingersStopped:
    """The emulated robot, but its hand joints are measured no further than 60 % closed: as if an object the
    fingers hold stopped them."""

    def __init__(self, robot) -> None:
        self._robot = robot
        joints = robot.describe().joints
        self._hand = np.array([j.group == "hand" for j in joints])
        lower, upper = (np.array([getattr(j, side) for j in joints]) for side in ("lower", "upper"))
        self._limit = lower + 0.6 * (upper - lower)

    def observe(self, **kwargs):
        obs = self._robot.observe(**kwargs)
        obs.state = np.where(self._hand, np.minimum(obs.state, self._limit), obs.state)
        return obs

    def __getattr__(self, name):
        return getattr(self._robot, name)


def test_fingers_stopped_short_of_their_targets_verify_a_grasp_the_wrist_view_misses(robot):
    """Under a dim or coloured light a held object shows no hue to the wrist camera; the hand's own joints still
    tell that something stopped the fingers."""
    orch = _orchestrator(_FingersStopped(robot), ScriptedPlanner(verdicts=[], vanish_at=2), loop=FEEL)
    try:
        task, events = _run(orch)
    finally:
        orch.close()
    assert task.status == TaskStatus.SUCCEEDED and (task.grasps_succeeded, task.attempts) == (1, 1)
    assert "place" in [e.kind for e in events]
    check = next(e for e in events if e.kind == "verification")
    assert check.payload["grasped"] and not check.payload["planner_verdict"]
    assert "the fingers stopped" in check.payload["reasoning"]


def test_fingers_closed_fully_are_an_empty_hand_whatever_the_wrist_view_says(robot):
    """An object fallen just below the wrist camera reads as held; the emulated hand closed on nothing."""
    orch = _orchestrator(robot, ScriptedPlanner(verdicts=[True] * 50), loop=FEEL)
    try:
        task, events = _run(orch, max_attempts_per_grasp=1, max_grasps=1)
    finally:
        orch.close()
    checks = [e.payload for e in events if e.kind == "verification"]
    assert task.status == TaskStatus.FAILED and "place" not in [e.kind for e in events]
    assert checks and all(c["planner_verdict"] for c in checks)
    # lift_steps after closing the fingers have stopped: the hand decides.
    assert not any(c["grasped"] for c in checks) and "nothing is in the hand" in checks[-1]["reasoning"]


def test_an_attempt_never_verified_ends_at_its_step_limit_then_the_robot_resets_and_grounds_again(robot):
    orch = _orchestrator(robot, ScriptedPlanner(verdicts=[]))
    try:
        task, events = _run(orch, max_attempts_per_grasp=2, max_grasps=1)
    finally:
        orch.close()
    kinds = [e.kind for e in events]
    assert task.status == TaskStatus.FAILED and task.attempts == 2
    assert kinds.count("grounding") == 2 and kinds.count("reset") == 2 and "place" not in kinds
    attempts = [e.payload for e in events if e.kind == "attempt"]
    assert [a["steps"] for a in attempts] == [FAST.max_steps_per_attempt] * 2
    assert {a["reason"] for a in attempts} == {"nothing in the hand"} and not any(a["grasped"] for a in attempts)
    assert kinds.index("reset") < kinds.index("grounding", kinds.index("attempt"))


def test_another_object_carried_away_is_a_failed_attempt_and_the_target_is_grasped_again(robot):
    # The hand closed beside the target and lifted its neighbour: the fingers read as held and the object is
    # placed, but the head camera still shows the target, so the attempt failed and the next one grounds again.
    planner = ScriptedPlanner(verdicts=[True, True], others=(True,))
    orch = _orchestrator(robot, planner)
    try:
        task, events = _run(orch, max_attempts_per_grasp=2, max_grasps=1)
    finally:
        orch.close()
    assert task.status == TaskStatus.SUCCEEDED and (task.attempts, task.grasps_succeeded) == (2, 1)
    attempts = [e.payload for e in events if e.kind == "attempt"]
    assert [(a["grasped"], a["carried_other"]) for a in attempts] == [(False, True), (True, False)]
    assert "still on the table" in attempts[0]["reason"]
    kinds = [e.kind for e in events]
    assert kinds.count("place") == 2 and kinds.count("grounding") == 2
    assert kinds.index("reset") < kinds.index("grounding", kinds.index("attempt"))
    assert planner.calls.count("check_target") == 2


def test_an_instruction_the_planner_no_longer_grounds_is_left_for_a_new_proposal(robot):
    # Attempt 1 fails; for attempt 2 the planner sees nothing the instruction names (the object was knocked
    # away): no attempt at whatever resembles it — the next round proposes anew.
    planner = ScriptedPlanner(verdicts=[], not_found=(2,))
    orch = _orchestrator(robot, planner)
    try:
        task, events = _run(orch, max_attempts_per_grasp=3, max_grasps=2)
    finally:
        orch.close()
    kinds = [e.kind for e in events]
    assert task.status == TaskStatus.FAILED and planner.calls.count("propose") == 2
    lost = [i for i, e in enumerate(events) if e.kind == "grounding" and "error" in e.payload]
    assert len(lost) == 1 and "nothing red is seen" in events[lost[0]].payload["error"]
    assert kinds.count("attempt") == 1 + 3  # one before the object was lost, three at the new proposal
    assert kinds.index("proposal", lost[0]) < kinds.index("attempt", lost[0])


def test_nothing_left_to_grasp_after_failed_attempts_is_a_failed_task_not_a_done_one(robot):
    orch = _orchestrator(robot, ScriptedPlanner(verdicts=[], vanish_at=2))
    try:
        task, events = _run(orch, max_attempts_per_grasp=1, max_grasps=2)
    finally:
        orch.close()
    assert task.status == TaskStatus.FAILED and task.attempts == 1
    assert "no grasp was verified" in task.error
    assert [e.payload["done"] for e in events if e.kind == "completion"] == [False, True]


def test_a_box_with_nothing_in_it_fails_the_attempt_without_moving_the_arm(robot):
    orch = _orchestrator(robot, perception=BoxPerception(empty_boxes=1))
    try:
        task, events = _run(orch)
    finally:
        orch.close()
    assert task.status == TaskStatus.SUCCEEDED and task.attempts == 2
    first = next(e for e in events if e.kind == "attempt")
    assert first.payload["steps"] == 0 and "found no object" in first.payload["reason"]
    assert [e.kind for e in events].count("reset") == 0  # the arm never moved, so nothing to reset


def test_a_hand_that_never_closes_fails_each_attempt_at_the_step_limit(robot):
    controller = ClosingController(robot.describe().joints, close_after=0)
    orch = _orchestrator(robot, controller=controller, loop=LoopSettings(max_steps_per_attempt=12))
    try:
        task, events = _run(orch, max_attempts_per_grasp=2, max_grasps=1)
    finally:
        orch.close()
    assert task.status == TaskStatus.FAILED and task.attempts == 2
    assert task.error == "the prompt was not completed within 1 grasps"
    attempts = [e for e in events if e.kind == "attempt"]
    assert [a.payload["steps"] for a in attempts] == [12, 12]
    assert all("did not close within 12 control steps" in a.payload["reason"] for a in attempts)
    assert "verify" not in orch.services.planner.calls


def test_an_unavailable_planner_is_retried_and_then_fails_the_task_saying_why(robot):
    orch = _orchestrator(robot, ScriptedPlanner(ground_failures=2))
    try:
        task, events = _run(orch)
        assert task.status == TaskStatus.SUCCEEDED
        assert [e.payload["attempt"] for e in events if e.kind == "retry"] == [1, 2]
        orch.services.planner.ground_failures, orch.services.planner.needed = 100, 2
        task, events = _run(orch)
    finally:
        orch.close()
    assert task.status == TaskStatus.FAILED
    assert task.error.startswith("Unavailable: planner.ground failed 4 times: planner backend is restarting")
    assert events[-1].kind == "status" and events[-1].status == TaskStatus.FAILED


def test_cancel_ends_a_running_task_and_a_queued_one_and_frees_the_robot(robot):
    slow = ClosingController(robot.describe().joints, close_after=0, delay_s=0.05)
    orch = _orchestrator(robot, controller=slow, loop=LoopSettings(max_steps_per_attempt=10_000))
    try:
        running, queued = orch.submit("grasp the red cube"), orch.submit("grasp the blue ball")
        assert orch.cancel(queued.task_id).status == TaskStatus.CANCELLED
        deadline = time.monotonic() + 30
        while slow.chunks < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        orch.cancel(running.task_id)
        events = list(orch.events(running.task_id, poll_s=0.05))
        assert orch.get(running.task_id).status == TaskStatus.CANCELLED
        assert events[-1].message == "cancelled: cancelled while running"
        assert [e.kind for e in orch.events(queued.task_id)] == ["status", "status"]
        assert orch.cancel(running.task_id).status == TaskStatus.CANCELLED  # cancelling again changes nothing
    finally:
        orch.close()
    lease = robot.acquire_control("after-cancel")
    robot.release_control(lease.lease_id)


def test_the_empty_table_is_pictured_for_the_planner_between_tasks_never_during_one(robot):
    planner = ScriptedPlanner()
    slow = ClosingController(robot.describe().joints, close_after=0, delay_s=0.05)
    orch = _orchestrator(robot, planner=planner, controller=slow, loop=LoopSettings(max_steps_per_attempt=10_000))
    try:
        state = orch.capture_background()
        assert (state.held, state.used, state.width, state.height) == (True, True, 64, 48)
        np.testing.assert_array_equal(planner.backgrounds[0], robot.observe().head)  # lockstep: the same view
        running = orch.submit("grasp the red cube")
        deadline = time.monotonic() + 30
        while slow.chunks < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        with pytest.raises(FailedPrecondition, match="a task is running: the table is not empty"):
            orch.capture_background()
        orch.cancel(running.task_id)
        list(orch.events(running.task_id, poll_s=0.05))
        assert orch.capture_background().held and len(planner.backgrounds) == 2
    finally:
        orch.close()


def test_bad_requests_are_refused_and_the_queue_keeps_serving(robot):
    orch = _orchestrator(robot)
    try:
        for bad, words in ((dict(prompt="  "), "prompt: empty"), (dict(prompt="x" * 3000), "over the limit"),
                           (dict(prompt="grasp", max_grasps=1000), "max_grasps 1000"),
                           (dict(prompt="grasp", max_attempts_per_grasp=-1), "max_attempts_per_grasp -1")):
            with pytest.raises(InvalidArgument, match=words):
                orch.submit(**bad)
        with pytest.raises(NotFound, match="no task 'nope'"):
            orch.get("nope")
        with pytest.raises(NotFound):
            orch.events("nope")
        with pytest.raises(InvalidArgument, match="after_sequence"):
            orch.events("nope", after_sequence=-1)
        task, _ = _run(orch)
        assert task.status == TaskStatus.SUCCEEDED
    finally:
        orch.close()


def test_an_idempotency_key_returns_the_first_task(robot):
    orch = _orchestrator(robot)
    try:
        first = orch.submit("grasp the red cube", idempotency_key="k1")
        again = orch.submit("grasp the red cube", idempotency_key="k1")
        assert again.task_id == first.task_id
        with pytest.raises(InvalidArgument, match="another prompt"):
            orch.submit("grasp the blue ball", idempotency_key="k1")
        events = list(orch.events(first.task_id, poll_s=0.05))
        assert len(orch.list()) == 1
        # A watcher that reconnects after event 5 gets the rest, nothing twice.
        assert [e.sequence for e in orch.events(first.task_id, after_sequence=5)] == \
            [e.sequence for e in events[5:]]
        assert orch.list(status=TaskStatus.RUNNING) == []
    finally:
        orch.close()


# ------------------------------------------------------------------------------------------------ stores
@pytest.fixture(scope="module")
def redis_url():
    server = shutil.which("redis-server")
    if server is None:
        pytest.skip("redis-server is not installed (scripts/bootstrap.sh installs it)")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([server, "--port", str(port), "--save", "", "--appendonly", "no"],
                            stdout=subprocess.DEVNULL)
    url = f"redis://127.0.0.1:{port}/0"
    deadline = time.monotonic() + 10
    while True:
        try:
            RedisTaskStore(url).close()
            break
        except Exception:
            if time.monotonic() > deadline:
                proc.kill()
                raise
            time.sleep(0.05)
    yield url
    proc.terminate()
    proc.wait()


@pytest.fixture(params=["memory", "redis"])
def store(request):
    if request.param == "memory":
        yield MemoryTaskStore()
        return
    import redis

    url = request.getfixturevalue("redis_url")
    redis.Redis.from_url(url).flushdb()
    store = RedisTaskStore(url)
    yield store
    store.close()


def _task(task_id: str, created: float, status=TaskStatus.PENDING, key: str = "") -> Task:
    return Task(task_id, "grasp", status, created, created, idempotency_key=key)


def test_a_store_keeps_tasks_and_numbers_events_in_order(store):
    store.save(_task("a", 1.0, key="k"))
    store.save(_task("b", 2.0, TaskStatus.RUNNING))
    assert [t.task_id for t in store.list(10)] == ["b", "a"]
    assert [t.task_id for t in store.list(10, TaskStatus.PENDING)] == ["a"]
    assert store.by_idempotency_key("k").task_id == "a" and store.by_idempotency_key("x") is None
    mask = np.zeros((4, 6), bool)
    mask[1:3, 2:5] = True
    for kind in ("status", "grounding", "segmentation"):
        store.append(TaskEvent("a", 0, 5.0, kind, kind, {"n": 1}, BOX if kind == "grounding" else None,
                               mask if kind == "segmentation" else None))
    events = store.events("a", 0)
    assert [(e.sequence, e.kind) for e in events] == [(1, "status"), (2, "grounding"), (3, "segmentation")]
    np.testing.assert_allclose(events[1].box, BOX)
    assert np.array_equal(events[2].mask, mask) and events[0].payload == {"n": 1}
    assert [e.sequence for e in store.events("a", 2)] == [3]
    t0 = time.monotonic()
    assert store.events("a", 3, wait_s=0.2) == [] and time.monotonic() - t0 >= 0.15
    with pytest.raises(NotFound):
        store.events("zzz", 0)


def test_a_restarted_orchestrator_runs_queued_tasks_and_fails_interrupted_ones(robot, redis_url):
    import redis

    redis.Redis.from_url(redis_url).flushdb()
    earlier = RedisTaskStore(redis_url)
    earlier.save(Task("interrupted", "grasp the red cube", TaskStatus.RUNNING, 1.0, 1.0, max_attempts_per_grasp=1,
                      max_grasps=1))
    earlier.save(Task("queued", "grasp the red cube", TaskStatus.PENDING, 2.0, 2.0, max_attempts_per_grasp=1,
                      max_grasps=1))
    earlier.close()
    orch = _orchestrator(robot, store=RedisTaskStore(redis_url))
    try:
        list(orch.events("queued", poll_s=0.05))
        assert orch.get("queued").status == TaskStatus.SUCCEEDED
        lost = orch.get("interrupted")
        assert lost.status == TaskStatus.FAILED and lost.error.startswith("interrupted")
    finally:
        orch.close()


# ------------------------------------------------------------------------------------------------ adapters
@pytest.fixture
def served(robot):
    orch = _orchestrator(robot)
    parts = ServiceParts(title="orchestrator", grpc_names=SERVICE_NAMES,
                         add_servicers=lambda server: add_to_server(server, orch),
                         http_routes=lambda app: add_routes(app, orch))
    running = RunningService(orchestrator_service.Settings(grpc_port=0, http_port=0), parts)
    yield running, orch
    running.stop()
    orch.close()


def test_the_grpc_client_and_the_core_answer_alike(served):
    running, _ = served
    client = OrchestratorClient(running.grpc_target)
    try:
        task = client.submit("grasp the red cube", idempotency_key="same")
        kinds = [e.kind for e in client.events(task.task_id)]
        assert kinds[-1] == "status" and "verification" in kinds
        done = client.get(task.task_id)
        assert done.status == TaskStatus.SUCCEEDED and (done.max_attempts_per_grasp, done.max_grasps) == (3, 10)
        assert client.submit("grasp the red cube", idempotency_key="same").task_id == task.task_id
        assert [t.task_id for t in client.list(status=TaskStatus.SUCCEEDED)] == [task.task_id]
        with pytest.raises(InvalidArgument, match="prompt: empty"):
            client.submit("")
        with pytest.raises(NotFound, match="no task"):
            list(client.events("missing"))
        state = client.capture_background()
        assert (state.held, state.backend, state.width, state.height) == (True, "scripted", 64, 48)
    finally:
        client.close()


def test_the_http_api_takes_tasks_and_streams_their_events(served):
    running, _ = served
    base = f"http://127.0.0.1:{running.http.port}"
    with httpx.Client(base_url=base, timeout=60) as http:
        reply = http.post("/v1/tasks", json={"prompt": "grasp the red cube"})
        assert reply.status_code == 202, reply.text
        task_id = reply.json()["task_id"]
        messages = []
        with http.stream("GET", f"/v1/tasks/{task_id}/events") as stream:
            assert stream.headers["content-type"].startswith("text/event-stream")
            for block in stream.iter_text():
                messages.append(block)
        events = [json.loads(line[len("data: "):]) for line in "".join(messages).splitlines()
                  if line.startswith("data: ")]
        assert events[-1]["status"] == "succeeded" and events[0]["sequence"] == 1
        assert any(e["kind"] == "segmentation" and e["mask"]["width"] == 64 for e in events)
        assert http.get(f"/v1/tasks/{task_id}").json()["status"] == "succeeded"
        resumed = http.get(f"/v1/tasks/{task_id}/events", headers={"Last-Event-ID": str(len(events) - 1)})
        assert resumed.text.count("data: ") == 1
        assert http.get("/v1/tasks", params={"status": "succeeded"}).json()["tasks"][0]["task_id"] == task_id
        bad = http.post("/v1/tasks", json={"prompt": ""})
        assert bad.status_code == 422 and "prompt: empty" in bad.json()["error"]
        assert http.get("/v1/tasks", params={"status": "sleeping"}).status_code == 422
        assert http.get("/v1/tasks/nope").status_code == 404
        assert http.get("/v1/tasks/nope/events").status_code == 404
        pictured = http.post("/v1/background")
        assert pictured.status_code == 200 and pictured.json() == {"held": True, "used": True, "backend": "scripted",
                                                                  "width": 64, "height": 48}
