"""Perception on emulator frames, through its core in-process and over gRPC (and the HTTP endpoint).

Every case runs twice — on `Perception` directly and on `PerceptionClient` against a served instance — so
the two paths cannot differ.
"""

import io
import threading
import time

import httpx
import numpy as np
import pytest
from PIL import Image

from dexgrasp_client.errors import InvalidArgument, NotFound, ResourceExhausted
from dexgrasp_client.perception import PerceptionClient
from services.common.process import RunningService
from services.perception import service as perception_service
from services.perception.masks import iou, mask_box
from services.perception.sessions import SessionStore
from sim_robot.emulator import Emulator
from sim_robot.splits import generate

SIZE = (320, 240)


def _settings(**overrides):
    return perception_service.Settings(**{**dict(grpc_port=0, http_port=0), **overrides})


@pytest.fixture(scope="module")
def scene_frames():
    """Head frames of a cluttered scene before and after the target is moved 4 cm, with truth masks."""
    scene = generate("train", 1, seed=4)[0]
    with Emulator(scene, camera_sizes={"head": SIZE}) as emu:
        first, first_mask = emu.render("head"), emu.object_mask(scene.target)
        pos, quat = emu.object_pose(scene.target)
        frames, masks = [], []
        for k in range(1, 4):  # the object slides 1 cm per frame
            emu.set_object_pose(scene.target, pos + np.array([0.0, 0.01 * k, 0.0]), quat)
            frames.append(emu.render("head"))
            masks.append(emu.object_mask(scene.target))
    return first, first_mask, frames, masks


@pytest.fixture(scope="module")
def served():
    running = RunningService(_settings(http_port=0), perception_service.build(_settings()))
    yield running
    running.stop()


@pytest.fixture(params=["local", "grpc"])
def perception(request):
    if request.param == "local":
        core = perception_service.build_core(_settings())
        yield core
        core.close()
    else:
        client = PerceptionClient(request.getfixturevalue("served").grpc_target)
        yield client
        client.close()


def test_segment_from_a_box_finds_the_object(perception, scene_frames):
    image, truth, _, _ = scene_frames
    result = perception.segment(image, mask_box(truth))
    assert result.mask.shape == truth.shape and result.mask.dtype == bool
    assert iou(result.mask, truth) > 0.8
    assert 0.0 <= result.score <= 1.0 and result.backend == "classical"


def test_a_box_partly_outside_the_image_is_clipped(perception, scene_frames):
    image, truth, _, _ = scene_frames
    x1, y1, x2, y2 = mask_box(truth)
    result = perception.segment(image, [x1 - 1000, y1, x2, y2])
    assert not result.mask[:, : int(x1) - 40].any() if x1 > 40 else True
    assert iou(result.mask, truth) > 0.5


@pytest.mark.parametrize("box, message", [
    ([10, 10, 10, 50], "zero or negative area"),
    ([50, 10, 20, 40], "zero or negative area"),
    ([400, 300, 500, 400], "outside the 320×240 image"),
    ([-50, -50, -10, -10], "outside the 320×240 image"),
    ([0, 0, float("nan"), 10], "NaN or Inf"),
])
def test_bad_boxes_are_refused_and_serving_goes_on(perception, scene_frames, box, message):
    image, truth, _, _ = scene_frames
    with pytest.raises(InvalidArgument, match=message):
        perception.segment(image, box)
    assert perception.segment(image, mask_box(truth)).mask.any()


def test_images_that_are_not_rgb_uint8_are_refused(scene_frames):
    image, truth, _, _ = scene_frames
    core = perception_service.build_core(_settings())
    box = mask_box(truth)
    with pytest.raises(InvalidArgument, match="dtype uint8"):
        core.segment(image.astype(np.float32), box)
    with pytest.raises(InvalidArgument, match=r"H×W×3"):
        core.segment(image[..., 0], box)
    with pytest.raises(InvalidArgument, match="numpy array"):
        core.segment("not an image", box)


def test_bytes_that_are_not_an_image_are_refused_over_grpc(served, scene_frames):
    from dexgrasp_client import codec
    from dexgrasp_client.channel import Caller, open_channel
    from dexgrasp_client.v1 import common_pb2, perception_pb2, perception_pb2_grpc

    _, truth, _, _ = scene_frames
    call = Caller(open_channel(served.grpc_target), "Perception")
    stub = perception_pb2_grpc.PerceptionServiceStub(call.channel)
    junk = common_pb2.Image(encoding=common_pb2.IMAGE_ENCODING_PNG, width=320, height=240, data=b"not a png")
    with pytest.raises(InvalidArgument, match="not a readable JPEG/PNG"):
        call(stub.Segment, perception_pb2.SegmentRequest(image=junk, box=codec.encode_box(mask_box(truth))))
    call.close()


def test_tracking_follows_a_moving_object(perception, scene_frames):
    image, truth, frames, masks = scene_frames
    session = perception.start(image, box=mask_box(truth))
    assert session.frame_index == 0 and iou(session.mask, truth) > 0.8
    for k, (frame, mask) in enumerate(zip(frames, masks), 1):
        result = perception.step(session.session_id, frame)
        assert result.frame_index == k
        assert iou(result.mask, mask) > 0.6, f"frame {k}"
        assert 0.0 <= result.confidence <= 1.0
    perception.stop(session.session_id)


def test_tracking_starts_from_a_mask(perception, scene_frames):
    image, truth, frames, masks = scene_frames
    session = perception.start(image, mask=truth)
    assert np.array_equal(session.mask, truth)
    assert iou(perception.step(session.session_id, frames[0]).mask, masks[0]) > 0.6
    perception.stop(session.session_id)


def test_start_needs_exactly_one_of_mask_and_box(perception, scene_frames):
    image, truth, _, _ = scene_frames
    with pytest.raises(InvalidArgument, match="exactly one of mask or box"):
        perception.start(image)
    with pytest.raises(InvalidArgument, match="exactly one of mask or box"):
        perception.start(image, mask=truth, box=mask_box(truth))


def test_a_mask_of_another_size_or_empty_is_refused(perception, scene_frames):
    image, truth, _, _ = scene_frames
    with pytest.raises(InvalidArgument, match="does not match"):
        perception.start(image, mask=truth[:100])
    with pytest.raises(InvalidArgument, match="empty"):
        perception.start(image, mask=np.zeros_like(truth))


def test_a_frame_of_another_size_is_refused(perception, scene_frames):
    image, truth, frames, _ = scene_frames
    session = perception.start(image, mask=truth)
    with pytest.raises(InvalidArgument, match="differs from the session's 320×240"):
        perception.step(session.session_id, np.zeros((120, 160, 3), np.uint8))
    assert perception.step(session.session_id, frames[0]).frame_index == 1  # the session survived
    perception.stop(session.session_id)


def test_a_step_takes_a_robot_mask_of_the_frame_size_only(perception, scene_frames):
    image, truth, frames, masks = scene_frames
    session = perception.start(image, mask=truth)
    robot = np.zeros_like(truth)
    robot[: SIZE[1] // 3] = True  # the arm, over the top third of the view (not over the object)
    result = perception.step(session.session_id, frames[0], robot_mask=robot)
    assert iou(result.mask, masks[0]) > 0.6 and not (result.mask & robot).any()
    with pytest.raises(InvalidArgument, match="robot_mask"):
        perception.step(session.session_id, frames[1], robot_mask=robot[:100])
    assert perception.step(session.session_id, frames[1]).frame_index == 2  # the session survived
    perception.stop(session.session_id)


def test_unknown_and_stopped_sessions_are_not_found(perception, scene_frames):
    image, truth, frames, _ = scene_frames
    with pytest.raises(NotFound, match="'nope' is unknown"):
        perception.step("nope", frames[0])
    session = perception.start(image, mask=truth)
    perception.stop(session.session_id)
    perception.stop(session.session_id)  # idempotent
    with pytest.raises(NotFound, match="StartTracking"):
        perception.step(session.session_id, frames[0])


class _FakeTrack:
    closed = False

    def step(self, image, robot=None):
        return np.zeros(image.shape[:2], bool), 0.0

    def close(self):
        self.closed = True


def test_sessions_expire_after_the_idle_timeout():
    now = [0.0]
    store = SessionStore(max_sessions=4, idle_s=10.0, clock=lambda: now[0])
    track = _FakeTrack()
    session = store.add(track, (4, 4))
    now[0] = 9.0
    with store.use(session.session_id):
        pass
    now[0] = 18.0  # 9 s after the last use: still alive
    with store.use(session.session_id):
        pass
    now[0] = 28.5
    with pytest.raises(NotFound, match="is expired"):
        with store.use(session.session_id):
            pass
    assert track.closed and len(store) == 0


def test_the_number_of_sessions_is_bounded():
    store = SessionStore(max_sessions=2, idle_s=60.0)
    first = store.add(_FakeTrack(), (4, 4))
    store.add(_FakeTrack(), (4, 4))
    refused = _FakeTrack()
    with pytest.raises(ResourceExhausted, match="max_sessions=2"):
        store.add(refused, (4, 4))
    assert refused.closed
    store.remove(first.session_id)
    store.add(_FakeTrack(), (4, 4))
    assert len(store) == 2


def test_sessions_are_safe_across_threads(scene_frames):
    image, truth, frames, masks = scene_frames
    core = perception_service.build_core(_settings())
    errors, indices = [], []

    def run():
        try:
            session = core.start(image, mask=truth)
            for frame in frames:
                result = core.step(session.session_id, frame)
            indices.append(result.frame_index)
            core.stop(session.session_id)
        except Exception as exc:  # collected and asserted on below
            errors.append(exc)

    threads = [threading.Thread(target=run) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and indices == [len(frames)] * 6 and len(core.sessions) == 0


def test_http_segment_returns_a_png_mask(served, scene_frames):
    image, truth, _, _ = scene_frames
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, "PNG")
    url = f"http://127.0.0.1:{served.http.port}/v1/segment"
    box = ",".join(str(int(v)) for v in mask_box(truth))
    reply = httpx.post(url, files={"image": ("head.png", buf.getvalue(), "image/png")}, data={"box": box})
    assert reply.status_code == 200 and reply.headers["content-type"] == "image/png"
    mask = np.asarray(Image.open(io.BytesIO(reply.content))) > 0
    assert iou(mask, truth) > 0.8 and reply.headers["x-backend"] == "classical"
    bad = httpx.post(url, files={"image": ("head.png", buf.getvalue(), "image/png")}, data={"box": "1,2,3"})
    assert bad.status_code == 422 and "4 comma-separated" in bad.json()["error"]
    junk = httpx.post(url, files={"image": ("x.png", b"garbage", "image/png")}, data={"box": box})
    assert junk.status_code == 422 and "not a readable" in junk.json()["error"]


def test_settings_refuse_sam_without_a_model_dir():
    with pytest.raises(ValueError, match="sam_model_dir"):
        _settings(segmenter="sam")


def test_cutie_without_its_package_names_the_extra():
    from dexgrasp_client.errors import FailedPrecondition

    try:  # Cutie is an optional install; this checks the message a user gets without it
        import cutie  # noqa: F401
        pytest.skip("Cutie is installed here")
    except ImportError:
        pass
    with pytest.raises(FailedPrecondition, match="pip install git\\+https://github.com/hkchengrex/Cutie"):
        perception_service.build_core(_settings(tracker="cutie"))
