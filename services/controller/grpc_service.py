"""gRPC adapter of the controller: protobuf in, `ControllerCore` call, protobuf out — nothing else.

Requests are decoded against the model's handshake (image and mask sizes, state length), so a malformed
frame is refused with INVALID_ARGUMENT before it reaches the core; the interceptor maps errors to status
codes, and an error inside a Control stream ends that stream only.
"""

from __future__ import annotations

import grpc

from dexgrasp_client.controller import ControlRequest
from dexgrasp_client.v1 import controller_pb2 as pb
from dexgrasp_client.v1 import controller_pb2_grpc

from .core import ControllerCore

SERVICE_NAMES = (pb.DESCRIPTOR.services_by_name["ControllerService"].full_name,)


class ControllerServicer(controller_pb2_grpc.ControllerServiceServicer):
    def __init__(self, core: ControllerCore) -> None:
        self.core = core
        self.description = core.describe()

    def Describe(self, request, context):
        return self.description.to_proto()

    def Predict(self, request, context):
        req = ControlRequest.from_proto(request, self.description)
        return self.core.predict(req.observation, req.mask, req.seed).to_proto()

    def Control(self, request_iterator, context):
        requests = (ControlRequest.from_proto(msg, self.description) for msg in request_iterator)
        for chunk in self.core.control_session(requests):
            yield chunk.to_proto()


def add_to_server(server: grpc.Server, core: ControllerCore) -> None:
    controller_pb2_grpc.add_ControllerServiceServicer_to_server(ControllerServicer(core), server)
