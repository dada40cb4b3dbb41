"""gRPC adapter of the orchestrator: protobuf in, `Orchestrator` call, protobuf out — nothing else."""

from __future__ import annotations

import grpc

from dexgrasp_client.orchestrator import TaskStatus
from dexgrasp_client.v1 import orchestrator_pb2 as pb
from dexgrasp_client.v1 import orchestrator_pb2_grpc

from .core import Orchestrator

SERVICE_NAMES = (pb.DESCRIPTOR.services_by_name["OrchestratorService"].full_name,)


class OrchestratorServicer(orchestrator_pb2_grpc.OrchestratorServiceServicer):
    def __init__(self, orchestrator: Orchestrator) -> None:
        self.orchestrator = orchestrator

    def SubmitTask(self, request, context):
        return self.orchestrator.submit(request.prompt, request.max_attempts_per_grasp, request.max_grasps,
                                        request.idempotency_key).to_proto()

    def GetTask(self, request, context):
        return self.orchestrator.get(request.task_id).to_proto()

    def ListTasks(self, request, context):
        status = TaskStatus(request.status) if request.status else None
        return pb.ListTasksReply(tasks=[t.to_proto() for t in self.orchestrator.list(request.limit, status)])

    def CancelTask(self, request, context):
        return self.orchestrator.cancel(request.task_id).to_proto()

    def StreamEvents(self, request, context):
        for event in self.orchestrator.events(request.task_id, request.after_sequence):
            if not context.is_active():  # the watcher went away
                return
            yield event.to_proto()

    def CaptureBackground(self, request, context):
        return self.orchestrator.capture_background().to_proto()


def add_to_server(server: grpc.Server, orchestrator: Orchestrator) -> None:
    orchestrator_pb2_grpc.add_OrchestratorServiceServicer_to_server(OrchestratorServicer(orchestrator), server)
