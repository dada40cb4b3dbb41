"""The controller service on a tiny random-weight checkpoint, through its core in-process and over gRPC.

Every behaviour case runs twice — on `ControllerCore` directly and on `ControllerClient` against a served
instance — so the two paths cannot differ. Batching, back-pressure and shutdown are checked on the core.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from pydantic import ValidationError

from dexgrasp_client.controller import ControllerClient, ControlRequest
from dexgrasp_client.errors import FailedPrecondition, InvalidArgument, ResourceExhausted, Unavailable
from dexgrasp_client.types import Observation
from services.common.process import RunningService
from services.controller import service as controller_service
from services.controller.core import ControllerCore
from services.controller.presets import PRESETS
from services.controller.random_init import TINY_OVERRIDES, save_random_checkpoint
from sim_robot.spec import ROBOT

W, H = 160, 120
SIZES = {"head": (W, H), "wrist": (W, H)}
HORIZON = TINY_OVERRIDES["horizon"]


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    return save_random_checkpoint(tmp_path_factory.mktemp("ckpt") / "tiny", camera_sizes=SIZES, **TINY_OVERRIDES)


def _settings(checkpoint, **overrides):
    fields = dict(grpc_port=0, http_port=0, checkpoint=checkpoint, max_batch=4, max_wait_ms=20.0, torch_threads=1)
    return controller_service.Settings(**{**fields, **overrides})


@pytest.fixture(scope="module")
def served(checkpoint):
    running = RunningService(_settings(checkpoint), controller_service.build(_settings(checkpoint)))
    yield running
    running.stop()


@pytest.fixture(scope="module")
def local_core(checkpoint):
    core = controller_service.build_core(_settings(checkpoint))
    yield core
    core.close()


@pytest.fixture(params=["local", "grpc"])
def controller(request):
    if request.param == "local":
        yield request.getfixturevalue("local_core")
    else:
        client = ControllerClient(request.getfixturevalue("served").grpc_target)
        yield client
        client.close()


def _observation(seed: int = 0, capture_time: float = 12.5, **changes) -> Observation:
    rng = np.random.default_rng(seed)
    fields = dict(state=np.asarray(ROBOT.home), capture_time=capture_time,
                  head=rng.integers(0, 256, (H, W, 3), dtype=np.uint8),
                  wrist=rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
    return Observation(**{**fields, **changes})


def _mask(w: int = W, h: int = H) -> np.ndarray:
    mask = np.zeros((h, w), bool)
    mask[h // 3: h // 2, w // 3: w // 2] = True
    return mask


def test_describe_is_the_handshake(controller):
    desc = controller.describe()
    assert (desc.horizon, desc.action_dim, desc.state_dim) == (HORIZON, ROBOT.dof, ROBOT.dof)
    assert desc.control_hz == ROBOT.control_hz and desc.execute_steps == 6
    assert desc.inference_steps == PRESETS["cpu"].inference_steps  # the checkpoint's
    assert desc.image_sizes == SIZES and desc.mask_size == (W, H)
    assert desc.joint_names == list(ROBOT.joint_names)
    assert desc.preset == "cpu" and desc.model_id
    assert desc.noise_scale == PRESETS["cpu"].noise_scale  # the checkpoint's
    assert all(image.encodings for image in desc.images)


def test_predict_answers_the_observation_with_a_timed_chunk(controller):
    obs = _observation()
    chunk = controller.predict(obs, _mask(), seed=7)
    assert chunk.actions.shape == (HORIZON, ROBOT.dof) and chunk.actions.dtype == np.float32
    assert np.isfinite(chunk.actions).all()
    assert chunk.observation_id == obs.observation_id
    assert chunk.reference_time == pytest.approx(obs.capture_time)
    assert chunk.step_period_s == pytest.approx(1 / ROBOT.control_hz)
    assert chunk.model_id == controller.describe().model_id
    t = chunk.timing
    assert t.features_ms > 0 and t.inference_ms > 0 and t.queue_ms >= 0
    assert t.total_ms >= t.preprocess_ms + t.features_ms + t.inference_ms


def test_seeds_make_chunks_reproducible(controller):
    obs = _observation()
    a = controller.predict(obs, _mask(), seed=3).actions
    b = controller.predict(obs, _mask(), seed=3).actions
    c = controller.predict(obs, _mask(), seed=4).actions
    np.testing.assert_allclose(a, b, atol=1e-5)
    assert np.abs(a - c).max() > 1e-3


@pytest.mark.parametrize("change, message", [
    (dict(head=np.zeros((H, W + 2, 3), np.uint8)), rf"head.*expected {W}×{H}"),
    (dict(wrist=np.zeros((H // 2, W // 2, 3), np.uint8)), rf"wrist.*expected {W}×{H}"),
    (dict(state=np.zeros(7)), "expected 13 values"),
    (dict(state=np.full(13, np.nan)), "NaN or Inf"),
    (dict(wrist=None), "wrist: missing image"),
])
def test_bad_observations_are_refused_and_serving_continues(controller, change, message):
    with pytest.raises(InvalidArgument, match=message):
        controller.predict(_observation(**change), _mask())
    assert controller.predict(_observation(), _mask(), seed=1).actions.shape == (HORIZON, ROBOT.dof)


def test_a_mask_of_another_size_is_refused(controller):
    with pytest.raises(InvalidArgument, match=rf"mask: expected .*{W}×{H}"):
        controller.predict(_observation(), _mask(W // 2, H // 2))


def test_float_images_are_refused_by_the_core(local_core):
    head = np.zeros((H, W, 3), np.float32)
    with pytest.raises(InvalidArgument, match="head: expected dtype uint8"):
        local_core.predict(_observation(head=head), _mask())


def test_control_session_answers_each_request_in_order(controller):
    observations = [_observation(seed=i, capture_time=20.0 + i * 0.3) for i in range(3)]
    chunks = list(controller.control_session(ControlRequest(o, _mask(), seed=i + 1)
                                             for i, o in enumerate(observations)))
    assert [c.observation_id for c in chunks] == [o.observation_id for o in observations]
    assert [c.reference_time for c in chunks] == pytest.approx([o.capture_time for o in observations])


def test_a_bad_request_ends_only_its_own_stream(controller):
    good = _observation()
    requests = [ControlRequest(good, _mask()), ControlRequest(_observation(state=np.zeros(5)), _mask()),
                ControlRequest(good, _mask())]
    received = []
    with pytest.raises(InvalidArgument, match="expected 13 values"):
        for chunk in controller.control_session(iter(requests)):
            received.append(chunk)
    assert [c.observation_id for c in received] == [good.observation_id]
    assert controller.predict(good, _mask()).observation_id == good.observation_id  # others unaffected


def _concurrently(controller, count: int, seeds: list[int]) -> list:
    results: list = [None] * count
    start = threading.Barrier(count)

    def robot(i: int) -> None:
        start.wait()
        results[i] = controller.predict(_observation(seed=i), _mask(), seed=seeds[i])

    threads = [threading.Thread(target=robot, args=(i,)) for i in range(count)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return results


def test_concurrent_robots_are_denoised_together_with_the_answers_they_would_get_alone(controller, served,
                                                                                        local_core):
    core = local_core if controller is local_core else served.parts.extra["core"]
    before = core.stats()
    together = _concurrently(controller, 4, seeds=[11, 12, 13, 14])
    after = core.stats()
    assert after.requests - before.requests == 4
    assert after.batches - before.batches < 4, "four simultaneous requests should share a policy call"
    for i, chunk in enumerate(together):
        alone = controller.predict(_observation(seed=i), _mask(), seed=11 + i)
        np.testing.assert_allclose(chunk.actions, alone.actions, atol=1e-4)


class _GatedPolicy:
    """The real policy, held at a gate before each call so that requests pile up deterministically."""

    def __init__(self, policy) -> None:
        self.policy = policy
        self.gate = threading.Event()
        self.entered = threading.Event()
        self.batch_sizes: list[int] = []

    def info(self):
        return self.policy.info()

    def validate(self, *args):
        self.policy.validate(*args)

    def predict(self, batch):
        self.entered.set()
        self.gate.wait(timeout=30)
        self.batch_sizes.append(len(batch.seeds))
        return self.policy.predict(batch)


@pytest.fixture
def gated(checkpoint):
    policy = _GatedPolicy(controller_service.load_policy(_settings(checkpoint)))
    core = ControllerCore(policy, max_batch=3, max_wait_ms=0.0, queue_size=2)
    yield core, policy
    policy.gate.set()
    core.close()


def _submit(core, results: list, seed: int) -> threading.Thread:
    def call():
        try:
            results.append(core.predict(_observation(seed=seed), _mask(), seed=seed + 1))
        except Exception as exc:  # noqa: BLE001 - collected for the assertions
            results.append(exc)

    thread = threading.Thread(target=call)
    thread.start()
    return thread


def _wait_until(condition, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "condition not reached"
        time.sleep(0.005)


def test_a_full_queue_refuses_with_resource_exhausted_and_queued_requests_batch(gated):
    core, policy = gated
    results: list = []
    threads = [_submit(core, results, 0)]
    assert policy.entered.wait(10)  # the worker holds request 0 at the gate; the queue is empty again
    threads += [_submit(core, results, 1), _submit(core, results, 2)]
    _wait_until(lambda: core._queue.qsize() == 2)
    with pytest.raises(ResourceExhausted, match="queue is full"):
        core.predict(_observation(), _mask())
    policy.gate.set()
    for t in threads:
        t.join(10)
    assert len(results) == 3 and all(r.actions.shape == (HORIZON, ROBOT.dof) for r in results)
    assert policy.batch_sizes == [1, 2]  # the two that waited were denoised together
    assert core.stats().rejected_full == 1


def test_close_fails_what_is_queued_and_refuses_new_requests(gated):
    core, policy = gated
    results: list = []
    threads = [_submit(core, results, 0)]
    assert policy.entered.wait(10)
    threads.append(_submit(core, results, 1))
    _wait_until(lambda: core._queue.qsize() == 1)
    closer = threading.Thread(target=core.close)
    closer.start()
    policy.gate.set()  # the batch in flight finishes; the queued request is failed
    closer.join(30)
    for t in threads:
        t.join(10)
    assert sorted(type(r).__name__ for r in results) == ["ActionChunk", "Unavailable"]
    with pytest.raises(Unavailable, match="shutting down"):
        core.predict(_observation(), _mask())


def test_a_missing_checkpoint_fails_at_start_with_directions(tmp_path):
    with pytest.raises(FailedPrecondition, match=r"does not exist; train one with `dexgrasp train"):
        controller_service.build_core(_settings(tmp_path / "nowhere"))


def test_the_noise_scale_of_a_checkpoint_can_be_overridden_when_served(checkpoint):
    core = controller_service.build_core(_settings(checkpoint, noise_scale=0.0))
    try:
        assert core.describe().noise_scale == 0.0
        chunks = [core.predict(_observation(), _mask(), seed=s).actions for s in (1, 2)]
        assert np.array_equal(*chunks), "no starting noise: the seed does not matter"
    finally:
        core.close()
    with pytest.raises(InvalidArgument, match="noise_scale 2.0 must be in 0..1"):
        controller_service.build_core(_settings(checkpoint, noise_scale=2.0))


def test_the_denoising_steps_of_a_checkpoint_can_be_overridden_when_served(checkpoint):
    default = controller_service.build_core(_settings(checkpoint))
    fewer = controller_service.build_core(_settings(checkpoint, inference_steps=2))
    try:
        assert fewer.describe().inference_steps == 2 != default.describe().inference_steps
        a, b = (core.predict(_observation(), _mask(), seed=1).actions for core in (default, fewer))
        assert a.shape == b.shape and not np.allclose(a, b), "another DDIM schedule samples another chunk"
    finally:
        default.close()
        fewer.close()
    with pytest.raises(InvalidArgument, match="inference_steps 500 must be in 1..train_steps"):
        controller_service.build_core(_settings(checkpoint, inference_steps=500))


def test_settings_are_validated(checkpoint):
    with pytest.raises(ValidationError, match="features"):
        _settings(checkpoint, features="http://features:8054")
    with pytest.raises(ValidationError, match="max_batch"):
        _settings(checkpoint, max_batch=0)
    settings = controller_service.Settings()
    assert (settings.grpc_port, settings.http_port) == (50055, 8055)
    assert settings.checkpoint.name == "sim-default"
