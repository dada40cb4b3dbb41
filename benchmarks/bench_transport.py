"""gRPC round trip of a controller-sized request against the same call in-process.

The request is what a robot sends the controller every chunk: a 640×480 head + wrist RGB pair, the 13-value
state and a target mask; the reply a 64×13 float32 action chunk. The handler is identical on both paths and
does almost nothing, so the figure is the transport's cost: encode, loopback gRPC, decode and validation.

    python benchmarks/bench_transport.py [--calls 300] [--encoding rgb8|png|jpeg]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from dexgrasp_client import codec
from dexgrasp_client.channel import Caller, open_channel
from dexgrasp_client.types import ActionChunk, Observation
from dexgrasp_client.v1 import common_pb2, controller_pb2, controller_pb2_grpc
from services.common.process import RunningService, ServiceParts
from services.common.settings import ServiceSettings

ENCODINGS = {"rgb8": common_pb2.IMAGE_ENCODING_RGB8, "png": common_pb2.IMAGE_ENCODING_PNG,
             "jpeg": common_pb2.IMAGE_ENCODING_JPEG}


class BenchSettings(ServiceSettings):
    service_name = "bench"


def handler(obs: Observation, mask: np.ndarray) -> ActionChunk:
    actions = np.repeat(obs.state[None].astype(np.float32), 64, axis=0)
    actions[:, 0] += float(mask.mean())
    return ActionChunk(actions, 0.05, obs.observation_id, obs.capture_time)


class Servicer(controller_pb2_grpc.ControllerServiceServicer):
    def Predict(self, request, context):
        obs = Observation.from_proto(request.observation, state_dim=13, require_images=True)
        mask = codec.decode_mask(request.target_mask, expect_size=(obs.head.shape[1], obs.head.shape[0]))
        return handler(obs, mask).to_proto()


def median_ms(fn, calls: int) -> float:
    for _ in range(10):
        fn()
    samples = []
    for _ in range(calls):
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(samples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=300)
    parser.add_argument("--encoding", choices=list(ENCODINGS), default="rgb8")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    head = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    wrist = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    mask = np.zeros((480, 640), bool)
    mask[200:280, 300:380] = True
    obs = Observation(state=rng.standard_normal(13), capture_time=time.time(), head=head, wrist=wrist)

    service = RunningService(BenchSettings(grpc_port=0), ServiceParts(
        "bench", ("dexgrasp.v1.ControllerService",),
        lambda server: controller_pb2_grpc.add_ControllerServiceServicer_to_server(Servicer(), server)))
    call = Caller(open_channel(service.grpc_target), "Controller")
    stub = controller_pb2_grpc.ControllerServiceStub(call.channel)
    encoding = ENCODINGS[args.encoding]
    mask_msg = codec.encode_mask(mask, common_pb2.MASK_ENCODING_RLE)

    def remote():
        request = controller_pb2.PredictRequest(observation=obs.to_proto(encoding), target_mask=mask_msg)
        return ActionChunk.from_proto(call(stub.Predict, request))

    def local():
        return handler(obs, mask)

    assert np.allclose(remote().actions, local().actions)
    size = controller_pb2.PredictRequest(observation=obs.to_proto(encoding), target_mask=mask_msg).ByteSize()
    try:
        local_ms = median_ms(local, args.calls)
        remote_ms = median_ms(remote, args.calls)
    finally:
        call.close()
        service.stop()
    print(f"request: 640x480 head+wrist ({args.encoding}) + RLE mask + state = {size / 1e6:.2f} MB; "
          f"reply 64x13 float32; median of {args.calls} calls")
    print(f"in-process call   {local_ms:8.3f} ms")
    print(f"gRPC loopback     {remote_ms:8.3f} ms")
    print(f"ratio             {remote_ms / local_ms:8.1f}x  (transport overhead {remote_ms - local_ms:.2f} ms "
          f"per chunk, {100 * (remote_ms - local_ms) / 300:.1f}% of the 300 ms real-time budget)")


if __name__ == "__main__":
    main()
