"""gRPC adapter of the planner: protobuf in, `Planner` call, protobuf out — nothing else."""

from __future__ import annotations

import grpc

from dexgrasp_client import codec
from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.v1 import planner_pb2 as pb
from dexgrasp_client.v1 import planner_pb2_grpc

from .core import Planner

SERVICE_NAMES = (pb.DESCRIPTOR.services_by_name["PlannerService"].full_name,)


def _image(request, field: str):
    if not request.HasField(field):
        return None
    return codec.decode_image(getattr(request, field), field)


class PlannerServicer(planner_pb2_grpc.PlannerServiceServicer):
    def __init__(self, planner: Planner) -> None:
        self.planner = planner

    def Propose(self, request, context):
        return self.planner.propose(request.prompt, _image(request, "initial_head"),
                                    _image(request, "current_head")).to_proto()

    def Ground(self, request, context):
        return self.planner.ground(request.instruction, _image(request, "head")).to_proto()

    def Verify(self, request, context):
        return self.planner.verify(request.instruction, _image(request, "head"), _image(request, "wrist")).to_proto()

    def CheckCompletion(self, request, context):
        return self.planner.check_completion(request.prompt, _image(request, "initial_head"),
                                             _image(request, "current_head")).to_proto()


    def SetBackground(self, request, context):
        if request.HasField("head") == request.clear:
            raise InvalidArgument("SetBackground: give exactly one of head (the empty table's picture) or clear")
        return self.planner.set_background(_image(request, "head")).to_proto()


def add_to_server(server: grpc.Server, planner: Planner) -> None:
    planner_pb2_grpc.add_PlannerServiceServicer_to_server(PlannerServicer(planner), server)
