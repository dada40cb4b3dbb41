"""The planner service over the `openai` backend against a real chat-completions server started here.

Every sub-task case runs twice — on the `Planner` core in-process and on `PlannerClient` against a served
planner — so the two paths cannot differ; the HTTP API is tried as a person would with curl.
"""

import io
import time

import httpx
import numpy as np
import pytest
from PIL import Image

from dexgrasp_client.errors import InvalidArgument, Unavailable
from dexgrasp_client.planner import MAX_PROMPT_CHARS, PlannerAnswerError, PlannerClient
from services.common.process import RunningService
from services.planner import service as planner_service
from services.planner.prompts import PROMPT_VERSION

from fake_vlm import FakeVLM  # tests/services is on sys.path (rootdir-relative test modules)
from test_planner_answers import PAPER_BOX, PAPER_COMPLETION

HEAD = np.full((480, 640, 3), 200, np.uint8)
HEAD[200:260, 400:450] = (200, 30, 30)
WRIST = np.full((240, 320, 3), 90, np.uint8)


@pytest.fixture(scope="module")
def vlm():
    server = FakeVLM()
    yield server
    server.stop()


def _settings(vlm, **overrides):
    fields = dict(grpc_port=0, http_port=0, backend="openai", openai_base_url=vlm.base_url, openai_model="qwen-test",
                  coordinates="pixels", retries=2, backoff_s=0.01, read_timeout_s=0.5, connect_timeout_s=0.5)
    return planner_service.Settings(**{**fields, **overrides})


@pytest.fixture(scope="module")
def served(vlm):
    running = RunningService(_settings(vlm, http_port=0), planner_service.build(_settings(vlm)))
    yield running
    running.stop()


@pytest.fixture(params=["local", "grpc"])
def planner(request, vlm):
    if request.param == "local":
        core = planner_service.build_core(_settings(vlm))
        yield core
        core.close()
    else:
        client = PlannerClient(request.getfixturevalue("served").grpc_target)
        client._call.retries = 0  # the server retries the VLM itself; one gRPC try keeps the script in step
        yield client
        client.close()


def test_propose_sends_the_papers_prompt_with_both_images(planner, vlm):
    vlm.reply(("text", "The green and orange snack bag on the right side of the table."))
    out = planner.propose("Grasp all edible objects, including food and drinks", HEAD, HEAD)
    assert out.instruction == "The green and orange snack bag on the right side of the table."
    assert out.trace.backend == "openai" and out.trace.model == "qwen-test"
    assert out.trace.prompt_version == PROMPT_VERSION and out.trace.latency_ms > 0
    body = vlm.requests[0]["body"]
    assert body["max_tokens"] == 512 and body["temperature"] == 0.0 and "max_completion_tokens" not in body
    content = body["messages"][0]["content"]
    urls = [c["image_url"]["url"] for c in content if c["type"] == "image_url"]
    assert len(urls) == 2 and all(u.startswith("data:image/png;base64,") for u in urls)
    assert "Grasp all edible objects, including food and drinks." in content[0]["text"]


def test_ground_reads_a_fenced_answer_and_asks_for_json_schema(planner, vlm):
    vlm.reply(("text", PAPER_BOX))
    out = planner.ground("The green and orange snack bag on the right side of the table.", HEAD)
    np.testing.assert_allclose(out.box, [357, 104, 486, 249])
    assert out.label == "green orange snack" and out.trace.raw_text == PAPER_BOX
    assert vlm.requests[0]["body"]["response_format"]["type"] == "json_schema"


def test_verify_and_completion_read_real_answers(planner, vlm):
    vlm.reply(("text", "The target object is no longer visible on the table and appears to be securely held.\n\nTrue"),
              ("text", PAPER_COMPLETION))
    assert planner.verify("grasp the red can", HEAD, WRIST).success is True
    done = planner.check_completion("Grasp all edible objects", HEAD, HEAD)
    assert done.done is False and "remain" in done.reasoning


def test_429_then_success_is_retried(planner, vlm):
    vlm.reply((429, {"error": "slow down"}), ("text", "True"))
    assert planner.verify("grasp the red can", HEAD, WRIST).success is True
    assert len(vlm.requests) == 2


def test_500s_run_out_of_retries_with_a_clear_error(planner, vlm):
    vlm.reply((500, {"error": "boom"}), (502, {"error": "boom"}), (503, {"error": "boom"}))
    with pytest.raises(Unavailable, match="unavailable after 3 tries; last: HTTP 503"):
        planner.verify("grasp the red can", HEAD, WRIST)


def test_a_hang_past_the_timeout_is_unavailable(planner, vlm):
    vlm.reply(("hang", 1.5), ("hang", 1.5), ("hang", 1.5))
    start = time.perf_counter()
    with pytest.raises(Unavailable, match="ReadTimeout"):
        planner.verify("grasp the red can", HEAD, WRIST)
    assert time.perf_counter() - start < 5


@pytest.mark.parametrize("reply, why", [
    (("empty_choices", None), "no choices"),
    (("raw", b"<html>gateway</html>"), "non-JSON"),
    (("text", '{"bbox_2d": [1, 2, 3,'), "no JSON"),
    (("text", '{"bbox_2d": [700, 500, 900, 600]}'), "empty inside the 640×480 image"),
])
def test_garbage_answers_are_unavailable_and_the_service_keeps_serving(planner, vlm, reply, why):
    vlm.reply(reply)
    with pytest.raises(Unavailable, match=why) as err:
        planner.ground("grasp the red can", HEAD)
    if isinstance(err.value, PlannerAnswerError):
        assert err.value.raw_text  # the raw answer travels with the local error
    vlm.reply(("text", '{"bbox_2d": [400, 200, 450, 260], "label": "red can"}'))
    np.testing.assert_allclose(planner.ground("grasp the red can", HEAD).box, [400, 200, 450, 260])


def test_bad_input_is_invalid_argument(planner, vlm):
    with pytest.raises(InvalidArgument, match="prompt: empty"):
        planner.propose("   ", HEAD, HEAD)
    with pytest.raises(InvalidArgument, match=f"over the limit of {MAX_PROMPT_CHARS}"):
        planner.check_completion("x" * (MAX_PROMPT_CHARS + 1), HEAD, HEAD)
    with pytest.raises(InvalidArgument, match="H×W×3"):
        planner.ground("grasp the cup", HEAD[..., 0])


def test_a_vlm_holds_the_empty_table_picture_but_leaves_it_unused(planner, vlm):
    vlm.reply()
    state = planner.set_background(HEAD)
    assert (state.held, state.used, state.backend, state.width, state.height) == (True, False, "openai", 640, 480)
    assert planner.set_background(None) == type(state)(False, False, "openai", 0, 0)
    with pytest.raises(InvalidArgument, match="expected shape H×W×3"):
        planner.set_background(HEAD[..., 0])
    assert vlm.requests == []  # the VLM is shown each scene alone


def test_missing_image_over_grpc_is_invalid_argument(served):
    from dexgrasp_client.v1 import planner_pb2 as pb

    client = PlannerClient(served.grpc_target)
    try:
        with pytest.raises(InvalidArgument, match="head: missing"):
            client._call(client._stub.Ground, pb.GroundRequest(instruction="grasp the cup"))
        with pytest.raises(InvalidArgument, match="exactly one of head .* or clear"):
            client._call(client._stub.SetBackground, pb.SetBackgroundRequest())
    finally:
        client.close()


def test_structured_output_refusal_falls_back_to_plain_text(vlm):
    core = planner_service.build_core(_settings(vlm))
    try:
        vlm.reply((400, {"error": "response_format json_schema is not supported"}),
                  ("text", '{"bbox_2d": [400, 200, 450, 260]}'), ("text", '{"bbox_2d": [400, 200, 450, 260]}'))
        core.ground("grasp the red can", HEAD)
        assert "response_format" in vlm.requests[0]["body"] and "response_format" not in vlm.requests[1]["body"]
        core.ground("grasp the red can", HEAD)
        assert "response_format" not in vlm.requests[2]["body"]  # remembered
    finally:
        core.close()


def _png(image: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, "PNG")
    return buf.getvalue()


def test_http_api_takes_image_files_like_curl(served, vlm):
    url = f"http://127.0.0.1:{served.http.port}"
    vlm.reply(("text", '{"bbox_2d": [400, 200, 450, 260], "label": "red can", "description": "a red can"}'))
    r = httpx.post(f"{url}/v1/ground", data={"instruction": "grasp the red can"},
                   files={"head": ("head.png", _png(HEAD), "image/png")})
    assert r.status_code == 200, r.text
    assert r.json()["box"] == [400, 200, 450, 260] and r.json()["trace"]["backend"] == "openai"
    r = httpx.post(f"{url}/v1/ground", data={"instruction": "grasp the red can"},
                   files={"head": ("head.png", b"not an image", "image/png")})
    assert r.status_code == 422 and "not a readable" in r.json()["error"]
    r = httpx.post(f"{url}/v1/propose", data={"prompt": ""}, files={
        "initial_head": ("a.png", _png(HEAD), "image/png"), "current_head": ("b.png", _png(HEAD), "image/png")})
    assert r.status_code == 422
    vlm.reply((500, {"error": "down"}), (500, {"error": "down"}), (500, {"error": "down"}))
    r = httpx.post(f"{url}/v1/verify", data={"instruction": "grasp the red can"}, files={
        "head": ("h.png", _png(HEAD), "image/png"), "wrist": ("w.png", _png(WRIST), "image/png")})
    assert r.status_code == 503 and r.json()["code"] == "UNAVAILABLE"
    r = httpx.put(f"{url}/v1/background", files={"head": ("empty.png", _png(HEAD), "image/png")})
    assert r.status_code == 200 and r.json() == {"held": True, "used": False, "backend": "openai", "width": 640,
                                                 "height": 480}
    r = httpx.put(f"{url}/v1/background", files={"head": ("empty.png", b"GIF89a", "image/gif")})
    assert r.status_code == 422 and "not a readable" in r.json()["error"]
    assert httpx.delete(f"{url}/v1/background").json()["held"] is False
    paths = httpx.get(f"{url}/openapi.json").json()["paths"]
    assert {"/v1/propose", "/v1/ground", "/v1/verify", "/v1/check_completion", "/v1/background"} <= set(paths)
