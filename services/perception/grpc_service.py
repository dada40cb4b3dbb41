"""gRPC adapter of perception: protobuf in, `Perception` call, protobuf out — nothing else."""

from __future__ import annotations

import grpc

from dexgrasp_client import codec
from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.v1 import perception_pb2 as pb
from dexgrasp_client.v1 import perception_pb2_grpc

from .core import Perception

SERVICE_NAMES = (pb.DESCRIPTOR.services_by_name["PerceptionService"].full_name,)


class PerceptionServicer(perception_pb2_grpc.PerceptionServiceServicer):
    def __init__(self, perception: Perception) -> None:
        self.perception = perception

    def Segment(self, request, context):
        image = codec.decode_image(request.image, "image")
        if not request.HasField("box"):
            raise InvalidArgument("box: missing")
        box = codec.decode_box(request.box, "box")
        return self.perception.segment(image, box).to_proto(request.mask_encoding)

    def StartTracking(self, request, context):
        image = codec.decode_image(request.image, "image")
        init = request.WhichOneof("init")
        mask = codec.decode_mask(request.mask, "mask") if init == "mask" else None
        box = codec.decode_box(request.box, "box") if init == "box" else None
        return self.perception.start(image, mask=mask, box=box).to_proto(request.mask_encoding)

    def StepTracking(self, request, context):
        image = codec.decode_image(request.image, "image")
        robot = codec.decode_mask(request.robot_mask, "robot_mask") if request.HasField("robot_mask") else None
        return self.perception.step(request.session_id, image, robot).to_proto(request.mask_encoding)

    def StopTracking(self, request, context):
        self.perception.stop(request.session_id)
        return pb.StopTrackingReply()


def add_to_server(server: grpc.Server, perception: Perception) -> None:
    perception_pb2_grpc.add_PerceptionServiceServicer_to_server(PerceptionServicer(perception), server)
