"""The controller as a grasp-evaluation policy: receding horizon in lockstep, local or over gRPC."""

from __future__ import annotations

import pytest

from dexgrasp_client.errors import InvalidArgument
from services.common.process import RunningService
from services.controller import service as controller_service
from services.controller.eval_policy import POLICY_NAME, ControllerPolicyFactory
from services.controller.random_init import TINY_OVERRIDES, save_random_checkpoint
from sim_robot.evaluation import POLICIES, evaluate_grasp

SIZE = (160, 120)
STEPS = 14  # three chunks at k = 6: 6 + 6 + 2


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    return save_random_checkpoint(tmp_path_factory.mktemp("ckpt") / "tiny", camera_sizes={"head": SIZE, "wrist": SIZE},
                                  **TINY_OVERRIDES)


def _evaluate(factory: ControllerPolicyFactory, resolution=SIZE, attempts=1) -> dict:
    return evaluate_grasp(factory, split="single-seen", episodes=1, seed=2, attempts=attempts, max_steps=STEPS,
                          hold_seconds=0.05, resolution=resolution)


def test_the_policy_is_registered_for_the_cli():
    assert isinstance(POLICIES[POLICY_NAME], ControllerPolicyFactory)


def test_local_controller_runs_an_episode_chunk_by_chunk(checkpoint):
    factory = ControllerPolicyFactory(checkpoint=str(checkpoint), torch_threads=1)
    assert factory.resolution() == SIZE
    results = _evaluate(factory)
    row = results["per_episode"][0]
    assert row["attempts"] == 1 and isinstance(row["success"], bool) and row["reasons"]
    assert factory.api().stats().requests == 3  # one observation sent per 6 executed actions


def test_the_receding_horizon_can_be_chosen_for_an_evaluation(checkpoint):
    factory = ControllerPolicyFactory(checkpoint=str(checkpoint), torch_threads=1, execute_steps=4)
    before = factory.api().stats().requests  # the controller is shared with the other tests' factories
    _evaluate(factory)
    assert factory.api().stats().requests - before == 4  # 4 + 4 + 4 + 2 of the 14 steps
    with pytest.raises(InvalidArgument, match="execute_steps 99 outside"):
        _evaluate(ControllerPolicyFactory(checkpoint=str(checkpoint), torch_threads=1, execute_steps=99))


def test_served_controller_gives_the_same_episode(checkpoint):
    settings = controller_service.Settings(grpc_port=0, http_port=0, checkpoint=checkpoint, torch_threads=1)
    running = RunningService(settings, controller_service.build(settings))
    try:
        remote = _evaluate(ControllerPolicyFactory(controller=running.grpc_target))
    finally:
        running.stop()
    local = _evaluate(ControllerPolicyFactory(checkpoint=str(checkpoint), torch_threads=1))
    strip = ("wall_time_s",)
    same = [{k: v for k, v in r.items() if k not in strip} for r in (remote["per_episode"][0],
                                                                    local["per_episode"][0])]
    assert same[0] == same[1], "seeded chunks make an episode reproducible, local or remote"


@pytest.mark.parametrize("masks", ["perception", "perception+robot"])
def test_perception_masks_are_tracked_every_step_and_scored(checkpoint, monkeypatch, masks):
    factory = ControllerPolicyFactory(checkpoint=str(checkpoint), torch_threads=1, masks=masks)
    api = factory.perception_api()
    calls = {"start": 0, "step": 0, "stop": 0}
    robot_masks = []
    for name in calls:
        def counted(*a, _name=name, _real=getattr(api, name), **k):
            calls[_name] += 1
            if _name == "step":
                robot_masks.append(a[2])
            return _real(*a, **k)
        monkeypatch.setattr(api, name, counted)
    results = _evaluate(factory, attempts=2)
    row = results["per_episode"][0]
    attempts = row["attempts"]
    # One session per attempt, stepped on every control step after the first, each stopped.
    assert calls["start"] == attempts and calls["step"] == attempts * (STEPS - 1)
    assert calls["stop"] == attempts
    # With "+robot" every step is told where the emulator sees the arm; without, never.
    told = [m is not None and m.any() for m in robot_masks]
    assert all(told) if masks == "perception+robot" else not any(told)
    assert 0.0 <= row["policy"]["mask_iou"] <= 1.0
    assert results["aggregated"]["policy_mean"]["mask_iou"] == row["policy"]["mask_iou"]
    assert "policy" not in _evaluate(ControllerPolicyFactory(checkpoint=str(checkpoint), torch_threads=1))[
        "per_episode"][0], "ground-truth masks report nothing"


def test_a_resolution_mismatch_is_explained(checkpoint):
    with pytest.raises(InvalidArgument, match=r"expects .*--resolution"):
        _evaluate(ControllerPolicyFactory(checkpoint=str(checkpoint), torch_threads=1), resolution=(320, 240))


def test_factory_arguments_are_checked():
    with pytest.raises(InvalidArgument, match="grpc://HOST:PORT"):
        ControllerPolicyFactory(controller="http://x:1")
    with pytest.raises(InvalidArgument, match="local controller"):
        ControllerPolicyFactory(controller="grpc://x:1", checkpoint="/tmp/c")
    with pytest.raises(InvalidArgument, match="masks 'tracked'"):
        ControllerPolicyFactory(masks="tracked")
    with pytest.raises(InvalidArgument, match="perception 'x:1'"):
        ControllerPolicyFactory(masks="perception", perception="x:1")
