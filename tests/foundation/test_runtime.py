"""The service runtime on a real gRPC server: limits, auth, error mapping, health, reflection, metrics.

The servicer here is a test double for the runtime only (each real service has its own tests); it decodes
its input with the real codecs so that validation errors travel the same path they do in a service.
"""

import threading

import grpc
import httpx
import numpy as np
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection_pb2, reflection_pb2_grpc

from dexgrasp_client import codec
from dexgrasp_client.channel import Caller, open_channel
from dexgrasp_client.errors import InvalidArgument, Unavailable, Unauthenticated
from dexgrasp_client.v1 import common_pb2
from dexgrasp_client.v1 import features_pb2 as pb
from dexgrasp_client.v1 import features_pb2_grpc
from services.common.process import RunningService, ServiceParts
from services.common.settings import ServiceSettings

TOKEN = "s3cret-token"
SERVICE = pb.DESCRIPTOR.services_by_name["FeaturesService"].full_name


class _Settings(ServiceSettings):
    service_name = "runtimetest"


class _Servicer(features_pb2_grpc.FeaturesServiceServicer):
    def __init__(self):
        self.dependency_up = True

    def Describe(self, request, context):
        if not self.dependency_up:
            raise Unavailable("encoder backend is down; retry later")
        return pb.FeaturesDescription()

    def Encode(self, request, context):
        images = [codec.decode_image(img, f"images[{i}]") for i, img in enumerate(request.images)]
        if request.encoder == "crash":
            raise RuntimeError("secret internal detail")
        means = np.array([[im.mean()] for im in images], dtype=np.float32)
        return pb.EncodeReply(tokens=codec.encode_tensor(means[:, None, :]))


def _start(**overrides):
    servicer = _Servicer()
    settings = _Settings(grpc_port=0, http_port=0, max_message_mb=4, **overrides)
    parts = ServiceParts("runtime test", (SERVICE,),
                         lambda server: features_pb2_grpc.add_FeaturesServiceServicer_to_server(servicer, server))
    service = RunningService(settings, parts)
    return service, servicer


@pytest.fixture(scope="module")
def open_service():
    service, servicer = _start()
    yield service, servicer
    service.stop()


@pytest.fixture(scope="module")
def locked_service():
    service, _ = _start(auth_token=TOKEN)
    yield service
    service.stop()


def _stub(service, token=None):
    caller = Caller(open_channel(service.grpc_target, max_message_mb=64), "Features", token=token, timeout_s=10)
    return caller, features_pb2_grpc.FeaturesServiceStub(caller.channel)


def _image(h=48, w=64):
    return codec.encode_image(np.full((h, w, 3), 7, np.uint8))


def test_valid_call_round_trips(open_service):
    call, stub = _stub(open_service[0])
    reply = call(stub.Encode, pb.EncodeRequest(images=[_image(), _image()]))
    np.testing.assert_allclose(codec.decode_tensor(reply.tokens)[:, 0, 0], [7, 7])


def test_malformed_input_is_invalid_argument_with_reason_and_server_keeps_serving(open_service):
    call, stub = _stub(open_service[0])
    bad = common_pb2.Image(encoding=1, width=64, height=48, data=b"\0" * 100)
    with pytest.raises(InvalidArgument, match=r"images\[1\]: RGB8 64×48 needs 9216 bytes, got 100"):
        call(stub.Encode, pb.EncodeRequest(images=[_image(), bad]))
    assert call(stub.Encode, pb.EncodeRequest(images=[_image()])).tokens.shape == [1, 1, 1]


def test_oversize_message_is_resource_exhausted_and_server_keeps_serving(open_service):
    channel = open_channel(open_service[0].grpc_target, max_message_mb=64)
    stub = features_pb2_grpc.FeaturesServiceStub(channel)
    big = codec.encode_image(np.zeros((1500, 1500, 3), np.uint8))  # 6.75 MB > the 4 MB limit set above
    with pytest.raises(grpc.RpcError) as err:
        stub.Encode(pb.EncodeRequest(images=[big]), timeout=10)
    assert err.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert "larger than max" in err.value.details()
    assert stub.Encode(pb.EncodeRequest(images=[_image()]), timeout=10).tokens.shape == [1, 1, 1]


def test_default_grpc_limit_would_reject_a_camera_pair_but_ours_does_not(open_service):
    # 640×480 RGB pair + mask ≈ 2 MB; at the 64 MB client limit and the server's explicit limit it passes.
    call, stub = _stub(open_service[0])
    pair = [codec.encode_image(np.zeros((480, 640, 3), np.uint8)) for _ in range(2)]
    assert call(stub.Encode, pb.EncodeRequest(images=pair)).tokens.shape == [2, 1, 1]


def test_internal_errors_hide_details_and_carry_the_request_id(open_service):
    channel = open_channel(open_service[0].grpc_target)
    stub = features_pb2_grpc.FeaturesServiceStub(channel)
    with pytest.raises(grpc.RpcError) as err:
        stub.Encode(pb.EncodeRequest(encoder="crash", images=[_image()]), timeout=10,
                    metadata=(("x-request-id", "req-42"),))
    assert err.value.code() == grpc.StatusCode.INTERNAL
    assert "req-42" in err.value.details() and "secret" not in err.value.details()
    assert ("x-request-id", "req-42") in tuple(err.value.trailing_metadata())


def test_dependency_down_is_unavailable(open_service):
    service, servicer = open_service
    call, stub = _stub(service)
    servicer.dependency_up = False
    try:
        with pytest.raises(Unavailable, match="encoder backend is down"):
            call(stub.Describe, pb.DescribeFeaturesRequest())
    finally:
        servicer.dependency_up = True


def test_auth_rejects_missing_and_wrong_tokens_and_accepts_the_right_one(locked_service):
    for token, needle in ((None, "missing bearer token"), ("wrong", "invalid bearer token")):
        call, stub = _stub(locked_service, token)
        with pytest.raises(Unauthenticated, match=needle):
            call(stub.Encode, pb.EncodeRequest(images=[_image()]))
    call, stub = _stub(locked_service, TOKEN)
    assert call(stub.Encode, pb.EncodeRequest(images=[_image()])).tokens.shape == [1, 1, 1]


def test_health_answers_without_a_token(locked_service):
    channel = grpc.insecure_channel(locked_service.grpc_target.removeprefix("grpc://"))
    stub = health_pb2_grpc.HealthStub(channel)
    for name in ("", SERVICE):
        reply = stub.Check(health_pb2.HealthCheckRequest(service=name), timeout=5)
        assert reply.status == health_pb2.HealthCheckResponse.SERVING


def test_reflection_lists_the_service_health_and_reflection(open_service):
    channel = grpc.insecure_channel(open_service[0].grpc_target.removeprefix("grpc://"))
    stub = reflection_pb2_grpc.ServerReflectionStub(channel)
    replies = stub.ServerReflectionInfo(iter([reflection_pb2.ServerReflectionRequest(list_services="")]), timeout=5)
    names = {s.name for r in replies for s in r.list_services_response.service}
    assert {SERVICE, "grpc.health.v1.Health", "grpc.reflection.v1alpha.ServerReflection"} <= names


def test_settings_refuse_a_public_address_without_a_token():
    with pytest.raises(ValueError, match="not a loopback address: set an auth token"):
        _Settings(host="0.0.0.0")
    assert _Settings(host="0.0.0.0", auth_token="x").host == "0.0.0.0"


def test_settings_from_file_are_overridden_by_env(tmp_path, monkeypatch):
    config = tmp_path / "dexgrasp.yaml"
    config.write_text("runtimetest:\n  grpc_port: 6000\n  workers: 3\n")
    monkeypatch.setenv("DEXGRASP_CONFIG", str(config))
    monkeypatch.setenv("DEXGRASP_RUNTIMETEST_GRPC_PORT", "6001")
    settings = _Settings()
    assert (settings.grpc_port, settings.workers) == (6001, 3)
    monkeypatch.setenv("DEXGRASP_RUNTIMETEST_WORKERS", "many")
    with pytest.raises(ValueError, match="workers"):
        _Settings()


def test_http_side_serves_health_metrics_and_openapi_with_auth(free_port):
    service, _ = _start(auth_token=TOKEN)
    try:
        assert service.http is None  # no port asked and no routes: gRPC only
    finally:
        service.stop()
    settings = _Settings(grpc_port=0, http_port=free_port(), auth_token=TOKEN)
    parts = ServiceParts("runtime test", (SERVICE,),
                         lambda server: features_pb2_grpc.add_FeaturesServiceServicer_to_server(_Servicer(), server))
    service = RunningService(settings, parts)
    try:
        base = f"http://127.0.0.1:{service.http.port}"
        call, stub = _stub(service, TOKEN)
        call(stub.Encode, pb.EncodeRequest(images=[_image()]))
        with pytest.raises(InvalidArgument):
            call(stub.Encode, pb.EncodeRequest(images=[common_pb2.Image()]))
        assert httpx.get(f"{base}/healthz").json()["status"] == "ok"
        lines = httpx.get(f"{base}/metrics").text.splitlines()
        encode = [line for line in lines if 'method="/dexgrasp.v1.FeaturesService/Encode"' in line]
        assert any(line.startswith("dexgrasp_requests_total") and 'code="OK"' in line for line in encode)
        assert any(line.startswith("dexgrasp_requests_total") and 'code="INVALID_ARGUMENT"' in line for line in encode)
        assert any(line.startswith("dexgrasp_request_latency_seconds_bucket") for line in encode)
        assert httpx.get(f"{base}/openapi.json").status_code == 401
        reply = httpx.get(f"{base}/openapi.json", headers={"authorization": f"Bearer {TOKEN}"})
        assert reply.status_code == 200 and "/healthz" in reply.json()["paths"]
        assert reply.headers["x-request-id"]
    finally:
        service.stop()


def test_concurrent_clients_are_served_in_parallel(open_service):
    call, stub = _stub(open_service[0])
    errors = []

    def worker():
        try:
            for _ in range(20):
                call(stub.Encode, pb.EncodeRequest(images=[_image()]))
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    threads = [threading.Thread(target=worker) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors

