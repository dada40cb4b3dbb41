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


def _evaluate(factory: ControllerPolicyFactory, resolution=SIZE) -> dict:
    return evaluate_grasp(factory, split="single-seen", episodes=1, seed=2, attempts=1, max_steps=STEPS,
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


def test_a_resolution_mismatch_is_explained(checkpoint):
    with pytest.raises(InvalidArgument, match=r"expects .*--resolution"):
        _evaluate(ControllerPolicyFactory(checkpoint=str(checkpoint), torch_threads=1), resolution=(320, 240))


def test_factory_arguments_are_checked():
    with pytest.raises(InvalidArgument, match="grpc://HOST:PORT"):
        ControllerPolicyFactory(controller="http://x:1")
    with pytest.raises(InvalidArgument, match="local controller"):
        ControllerPolicyFactory(controller="grpc://x:1", checkpoint="/tmp/c")
